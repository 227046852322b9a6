// One registration per options field.
//
// Each options struct lists its fields once, in a `DescribeOptions(OptionGroup, Options&)` function next to
// the struct (nested structs describe themselves and are added under their key, COLMAP's option-manager
// idea). The table that results is bound to one instance and is the single source of
//   - the stage's CLI flags (apps/option_flags.h: name, help, default shown from the instance),
//   - the keys of the stage's block in the project YAML (unknown keys, wrong types and values outside a
//     field's choices are InputErrors naming the file, line and key),
//   - options.json, the effective options written next to a stage's outputs (and its cache key),
//   - the keyword arguments of the Python bindings.
//
//   PtvStageOptions o;
//   OptionTable t;
//   DescribeOptions(t.Root(), o);
//   t.ReadYaml(project_node["ptv"], "project.yaml", "ptv");   // sets o's fields
//   WriteEffectiveOptions(dir, "ptv", t.ToJson());
//
// Keys are dotted paths: "tracker.template_size_px" is `tracker: {template_size_px: 31}` in YAML and
// {"tracker": {"template_size_px": 31}} in JSON. A field's CLI flag is the last part of its key with '_'
// replaced by '-' unless `Flag()` names another (kept where users' scripts rely on a shorter one).
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "core/config.h"

namespace rivermetry {

// A field whose value is one of a set of names (an enum, or a string limited to a few values).
struct OptionChoice {
  std::function<std::string()> get;
  std::function<void(const std::string&)> set;  // called with one of `names` only
  std::vector<std::string> names;
};

struct OptionField {
  using Value = std::variant<bool*, int*, int64_t*, uint64_t*, double*, std::string*, std::vector<double>*,
                             std::vector<uint8_t>*, OptionChoice>;
  std::string key;               // dotted path (YAML keys, options.json members)
  std::string flag;              // CLI flag without the dashes
  std::string help;              // meaning and unit; the default is shown from the bound instance
  Value value;
  bool flag_sets_false = false;  // bool only: the flag sets the field to false (e.g. --no-budget)

  OptionField& Flag(std::string name) {
    flag = std::move(name);
    return *this;
  }
  // bool only: `--name` sets the field to false (a default-on feature turned off).
  OptionField& FlagSetsFalse(std::string name) {
    flag = std::move(name);
    flag_sets_false = true;
    return *this;
  }

  // "true/false", "an integer", "a number", "a string", "a list of numbers" or "one of a, b, c".
  std::string TypeName() const;
  Json Get() const;
  // The value as a user writes it (for help texts and generated command lines).
  std::string ValueString() const;
  // `what` names the source in the error, e.g. "options.json: key 'tracker.min_score'".
  void SetFromJson(const Json& v, const std::string& what);
  void SetFromString(const std::string& text, const std::string& what);
  void SetFromYaml(const YAML::Node& v, const std::string& file, const std::string& key);
};

class OptionTable;

// Adds fields under a key prefix. `Sub("tracker")` is the group of a nested struct.
class OptionGroup {
 public:
  OptionGroup(OptionTable* table, std::string prefix, std::string flag_prefix = "")
      : table_(table), prefix_(std::move(prefix)), flag_prefix_(std::move(flag_prefix)) {}
  OptionField& Add(const std::string& name, bool* v, std::string help) { return Push(name, v, std::move(help)); }
  OptionField& Add(const std::string& name, int* v, std::string help) { return Push(name, v, std::move(help)); }
  OptionField& Add(const std::string& name, int64_t* v, std::string help) { return Push(name, v, std::move(help)); }
  OptionField& Add(const std::string& name, uint64_t* v, std::string help) { return Push(name, v, std::move(help)); }
  OptionField& Add(const std::string& name, double* v, std::string help) { return Push(name, v, std::move(help)); }
  OptionField& Add(const std::string& name, std::string* v, std::string help) { return Push(name, v, std::move(help)); }
  // Lists: YAML/JSON sequences, on the CLI comma-separated ("0.01,0.02").
  OptionField& Add(const std::string& name, std::vector<double>* v, std::string help) {
    return Push(name, v, std::move(help));
  }
  // Codes 0..255 (e.g. point classes).
  OptionField& Add(const std::string& name, std::vector<uint8_t>* v, std::string help) {
    return Push(name, v, std::move(help));
  }
  // A string limited to `names`.
  OptionField& AddChoice(const std::string& name, std::string* v, std::vector<std::string> names, std::string help);
  // An enum with its names.
  template <typename E>
  OptionField& AddChoice(const std::string& name, E* v, std::vector<std::pair<std::string, E>> names, std::string help) {
    OptionChoice c;
    for (const auto& [n, e] : names) c.names.push_back(n);
    c.get = [v, names]() {
      for (const auto& [n, e] : names)
        if (e == *v) return n;
      return std::string("?");
    };
    c.set = [v, names](const std::string& s) {
      for (const auto& [n, e] : names)
        if (n == s) *v = e;
    };
    return Push(name, std::move(c), std::move(help));
  }
  // The group of a nested struct; `flag_prefix` goes in front of its fields' derived flags ("coreg-").
  OptionGroup Sub(const std::string& name, const std::string& flag_prefix = "") const {
    return OptionGroup(table_, Key(name), flag_prefix_ + flag_prefix);
  }
  const std::string& prefix() const { return prefix_; }

 private:
  std::string Key(const std::string& name) const { return prefix_.empty() ? name : prefix_ + "." + name; }
  OptionField& Push(const std::string& name, OptionField::Value v, std::string help);
  OptionTable* table_;
  std::string prefix_;
  std::string flag_prefix_;
};

class OptionTable {
 public:
  OptionGroup Root() { return OptionGroup(this, ""); }
  std::deque<OptionField>& fields() { return fields_; }
  const std::deque<OptionField>& fields() const { return fields_; }
  OptionField* Find(const std::string& key);
  const OptionField* Find(const std::string& key) const;

  // Nested JSON of every field's current value.
  Json ToJson() const;
  // Sets the fields present in a YAML mapping (absent keys keep their value). Unknown keys at any level,
  // wrong types and values outside a field's choices: InputError naming `file`, the line and the full key
  // (`shown_prefix` + key, e.g. "ptv.tracker.min_score" for the project file's `ptv:` block).
  void ReadYaml(const YAML::Node& node, const std::string& file, const std::string& shown_prefix = "");
  // The same for JSON (options.json's "options", the Python keyword arguments). `what` names the source.
  void ReadJson(const Json& j, const std::string& what);
  // Copies every field's value from `other`, a table of the same options struct bound to another instance.
  void CopyFrom(const OptionTable& other);
  // std::logic_error on a duplicate key or CLI flag (a registration bug; tests call it for every stage).
  void CheckUnique() const;

 private:
  friend class OptionGroup;
  void ReadYamlNode(const YAML::Node& node, const std::string& prefix, const std::string& shown,
                    const std::string& file);
  void ReadJsonNode(const Json& j, const std::string& prefix, const std::string& what);
  std::vector<std::string> ChildNames(const std::string& prefix) const;
  std::deque<OptionField> fields_;
};

// Shorthands for an options struct with a DescribeOptions(OptionGroup, T&) (found by argument-dependent
// lookup): its fields as JSON, and its fields read from a YAML mapping (see OptionTable::ReadYaml).
template <typename T>
Json OptionsToJson(T options) {
  OptionTable t;
  DescribeOptions(t.Root(), options);
  return t.ToJson();
}
template <typename T>
void ReadOptionsYaml(const YamlReader& reader, T* options) {
  OptionTable t;
  DescribeOptions(t.Root(), *options);
  t.ReadYaml(reader.node(), reader.file(), reader.prefix());
}

}  // namespace rivermetry
