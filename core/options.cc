#include "core/options.h"
#include "core/overloaded.h"

#include <cmath>
#include <set>
#include <stdexcept>

#include <limits>

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace rivermetry {
namespace {

std::string JoinNames(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

std::string FlagOf(const std::string& key) {
  std::string last = key.substr(key.rfind('.') == std::string::npos ? 0 : key.rfind('.') + 1);
  for (char& c : last)
    if (c == '_') c = '-';
  return last;
}

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> parts;
  std::string cur;
  for (char ch : text) {
    if (ch == ',' || ch == ' ') {
      if (!cur.empty()) parts.push_back(cur);
      cur.clear();
    } else {
      cur += ch;
    }
  }
  if (!cur.empty()) parts.push_back(cur);
  return parts;
}

uint8_t ToCode(int64_t v, const std::string& what) {
  if (v < 0 || v > 255) ThrowInput("{}: {} is not a code 0..255", what, v);
  return static_cast<uint8_t>(v);
}

void SetChoice(const OptionChoice& c, const std::string& s, const std::string& what) {
  for (const auto& n : c.names)
    if (n == s) return c.set(s);
  ThrowInput("{}: '{}' is not one of {}", what, s, JoinNames(c.names));
}

}  // namespace

std::string OptionField::TypeName() const {
  return std::visit(Overloaded{[](bool*) { return std::string("true/false"); },
                               [](int*) { return std::string("an integer"); },
                               [](int64_t*) { return std::string("an integer"); },
                               [](uint64_t*) { return std::string("a non-negative integer"); },
                               [](double*) { return std::string("a number"); },
                               [](std::string*) { return std::string("a string"); },
                               [](std::vector<double>*) { return std::string("a list of numbers"); },
                               [](std::vector<uint8_t>*) { return std::string("a list of codes 0..255"); },
                               [](const OptionChoice& c) { return "one of " + JoinNames(c.names); }},
                    value);
}

Json OptionField::Get() const {
  return std::visit(Overloaded{[](const OptionChoice& c) { return Json(c.get()); },
                               [](double* d) { return std::isfinite(*d) ? Json(*d) : Json(nullptr); },  // NaN: unset
                               [](std::vector<uint8_t>* v) {
                                 Json a = Json::array();
                                 for (uint8_t c : *v) a.push_back(static_cast<int>(c));
                                 return a;
                               },
                               [](auto* p) { return Json(*p); }},
                    value);
}

std::string OptionField::ValueString() const {
  return std::visit(Overloaded{[](bool* b) { return std::string(*b ? "true" : "false"); },
                               [](double* d) { return fmt::format("{}", *d); },
                               [](std::string* s) { return *s; },
                               [](std::vector<double>* v) { return fmt::format("{}", fmt::join(*v, ",")); },
                               [](std::vector<uint8_t>* v) {
                                 std::string s;
                                 for (uint8_t c : *v) s += (s.empty() ? "" : ",") + std::to_string(c);
                                 return s;
                               },
                               [](const OptionChoice& c) { return c.get(); },
                               [](auto* p) { return std::to_string(*p); }},
                    value);
}

void OptionField::SetFromJson(const Json& v, const std::string& what) {
  auto wrong = [&]() { ThrowInput("{} has the wrong type (value {}, expected {})", what, v.dump(), TypeName()); };
  std::visit(Overloaded{[&](bool* b) {
                          if (!v.is_boolean()) wrong();
                          *b = v.get<bool>();
                        },
                        [&](int* i) {
                          if (!v.is_number_integer()) wrong();
                          const int64_t x = v.get<int64_t>();
                          if (x < INT32_MIN || x > INT32_MAX) ThrowInput("{} = {} is out of range", what, x);
                          *i = static_cast<int>(x);
                        },
                        [&](int64_t* i) {
                          if (!v.is_number_integer()) wrong();
                          *i = v.get<int64_t>();
                        },
                        [&](uint64_t* i) {
                          if (!v.is_number_unsigned()) wrong();
                          *i = v.get<uint64_t>();
                        },
                        [&](double* d) {
                          if (v.is_null()) {  // written for an unset (NaN) value
                            *d = std::numeric_limits<double>::quiet_NaN();
                            return;
                          }
                          if (!v.is_number()) wrong();
                          *d = v.get<double>();
                          if (!std::isfinite(*d)) ThrowInput("{} = {} is not finite", what, *d);
                        },
                        [&](std::vector<double>* l) {
                          if (!v.is_array()) wrong();
                          std::vector<double> out;
                          for (const auto& e : v) {
                            if (!e.is_number()) wrong();
                            out.push_back(e.get<double>());
                          }
                          *l = out;
                        },
                        [&](std::vector<uint8_t>* l) {
                          if (!v.is_array()) wrong();
                          std::vector<uint8_t> out;
                          for (const auto& e : v) {
                            if (!e.is_number_integer()) wrong();
                            out.push_back(ToCode(e.get<int64_t>(), what));
                          }
                          *l = out;
                        },
                        [&](std::string* s) {
                          if (!v.is_string()) wrong();
                          *s = v.get<std::string>();
                        },
                        [&](const OptionChoice& c) {
                          if (!v.is_string()) wrong();
                          SetChoice(c, v.get<std::string>(), what);
                        }},
             value);
}

void OptionField::SetFromString(const std::string& text, const std::string& what) {
  std::visit(Overloaded{[&](bool* b) {
                          if (text == "true" || text == "1" || text == "yes" || text == "on") *b = true;
                          else if (text == "false" || text == "0" || text == "no" || text == "off") *b = false;
                          else ThrowInput("{}: '{}' is not true or false", what, text);
                        },
                        [&](int* i) {
                          const int64_t x = ParseInt(text, what);
                          if (x < INT32_MIN || x > INT32_MAX) ThrowInput("{}: {} is out of range", what, x);
                          *i = static_cast<int>(x);
                        },
                        [&](int64_t* i) { *i = ParseInt(text, what); },
                        [&](uint64_t* i) {
                          const int64_t x = ParseInt(text, what);
                          if (x < 0) ThrowInput("{}: {} is negative", what, x);
                          *i = static_cast<uint64_t>(x);
                        },
                        [&](double* d) { *d = ParseDouble(text, what); },
                        [&](std::string* s) { *s = text; },
                        [&](std::vector<double>* l) {
                          l->clear();
                          for (const auto& part : SplitList(text)) l->push_back(ParseDouble(part, what));
                        },
                        [&](std::vector<uint8_t>* l) {
                          l->clear();
                          for (const auto& part : SplitList(text)) l->push_back(ToCode(ParseInt(part, what), what));
                        },
                        [&](const OptionChoice& c) { SetChoice(c, text, what); }},
             value);
}

void OptionField::SetFromYaml(const YAML::Node& v, const std::string& file, const std::string& key) {
  // Scalars go through YamlReader's typed access (same messages as every other reader of the project).
  YAML::Node holder(YAML::NodeType::Map);
  const std::string last = key.substr(key.rfind('.') == std::string::npos ? 0 : key.rfind('.') + 1);
  holder[last] = v;
  const std::string parent = key.size() > last.size() ? key.substr(0, key.size() - last.size() - 1) : "";
  const YamlReader r(holder, file, parent);
  std::visit(Overloaded{[&](const OptionChoice& c) {
                          SetChoice(c, r.Required<std::string>(last),
                                    fmt::format("{}:{}: key '{}'", file, v.Mark().line + 1, key));
                        },
                        [&](std::vector<uint8_t>* l) {
                          l->clear();
                          for (int c : r.Required<std::vector<int>>(last))
                            l->push_back(ToCode(c, fmt::format("{}: key '{}'", file, key)));
                        },
                        [&](auto* p) { *p = r.Required<std::remove_pointer_t<decltype(p)>>(last); }},
             value);
}

OptionField& OptionGroup::AddChoice(const std::string& name, std::string* v, std::vector<std::string> names,
                                    std::string help) {
  OptionChoice c;
  c.names = std::move(names);
  c.get = [v]() { return *v; };
  c.set = [v](const std::string& s) { *v = s; };
  return Push(name, std::move(c), std::move(help));
}

OptionField& OptionGroup::Push(const std::string& name, OptionField::Value v, std::string help) {
  OptionField f;
  f.key = Key(name);
  f.flag = flag_prefix_ + FlagOf(f.key);
  f.help = std::move(help);
  f.value = std::move(v);
  table_->fields_.push_back(std::move(f));
  return table_->fields_.back();
}

OptionField* OptionTable::Find(const std::string& key) {
  for (auto& f : fields_)
    if (f.key == key) return &f;
  return nullptr;
}

const OptionField* OptionTable::Find(const std::string& key) const {
  for (const auto& f : fields_)
    if (f.key == key) return &f;
  return nullptr;
}

Json OptionTable::ToJson() const {
  Json j = Json::object();
  for (const auto& f : fields_) {
    Json* node = &j;
    size_t start = 0;
    for (size_t dot = f.key.find('.'); dot != std::string::npos; dot = f.key.find('.', start)) {
      node = &(*node)[f.key.substr(start, dot - start)];
      start = dot + 1;
    }
    (*node)[f.key.substr(start)] = f.Get();
  }
  return j;
}

std::vector<std::string> OptionTable::ChildNames(const std::string& prefix) const {
  std::vector<std::string> names;
  std::set<std::string> seen;
  for (const auto& f : fields_) {
    if (f.key.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string rest = f.key.substr(prefix.size());
    const std::string child = rest.substr(0, rest.find('.'));
    if (seen.insert(child).second) names.push_back(child);
  }
  return names;
}

void OptionTable::ReadYaml(const YAML::Node& node, const std::string& file, const std::string& shown_prefix) {
  ReadYamlNode(node, "", shown_prefix, file);
}

// `prefix`: the key path inside the table; `shown`: the same path as the user sees it (the reader's prefix
// in front, e.g. "ptv.tracker").
void OptionTable::ReadYamlNode(const YAML::Node& node, const std::string& prefix, const std::string& shown,
                               const std::string& file) {
  if (!node || node.IsNull()) return;
  if (!node.IsMap())
    ThrowInput("{}:{}: {} must be a mapping", file, node.Mark().line + 1,
               shown.empty() ? std::string("the document") : "'" + shown + "'");
  for (const auto& kv : node) {
    if (!kv.first.IsScalar())
      ThrowInput("{}:{}: a key of {} is not a plain name (a YAML complex key?)", file, kv.first.Mark().line + 1,
                 shown.empty() ? std::string("the document") : "'" + shown + "'");
    const std::string name = kv.first.Scalar();
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    const std::string full = shown.empty() ? name : shown + "." + name;
    if (OptionField* f = Find(key)) {
      f->SetFromYaml(kv.second, file, full);
      continue;
    }
    if (ChildNames(key + ".").empty())
      ThrowInput("{}:{}: unknown key '{}' (known: {})", file, kv.first.Mark().line + 1, full,
                 JoinNames(ChildNames(prefix.empty() ? "" : prefix + ".")));
    ReadYamlNode(kv.second, key, full, file);
  }
}

void OptionTable::ReadJson(const Json& j, const std::string& what) { ReadJsonNode(j, "", what); }

void OptionTable::ReadJsonNode(const Json& j, const std::string& prefix, const std::string& what) {
  if (!j.is_object())
    ThrowInput("{}: {} must be an object", what, prefix.empty() ? std::string("the options") : "'" + prefix + "'");
  for (const auto& [name, v] : j.items()) {
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    if (OptionField* f = Find(key)) {
      f->SetFromJson(v, fmt::format("{}: key '{}'", what, key));
      continue;
    }
    const std::vector<std::string> children = ChildNames(key + ".");
    if (children.empty())
      ThrowInput("{}: unknown key '{}' (known: {})", what, key, JoinNames(ChildNames(prefix.empty() ? "" : prefix + ".")));
    ReadJsonNode(v, key, what);
  }
}

void OptionTable::CopyFrom(const OptionTable& other) {
  if (other.fields_.size() != fields_.size()) throw std::logic_error("OptionTable::CopyFrom: different tables");
  for (size_t i = 0; i < fields_.size(); ++i) {
    if (fields_[i].key != other.fields_[i].key) throw std::logic_error("OptionTable::CopyFrom: different tables");
    fields_[i].SetFromJson(other.fields_[i].Get(), "copy of " + fields_[i].key);
  }
}

void OptionTable::CheckUnique() const {
  std::set<std::string> keys, flags;
  for (const auto& f : fields_) {
    if (!keys.insert(f.key).second) throw std::logic_error("duplicate option key " + f.key);
    if (!flags.insert(f.flag).second) throw std::logic_error("duplicate option flag --" + f.flag + " (" + f.key + ")");
  }
}

}  // namespace rivermetry
