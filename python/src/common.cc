#include "python/src/common.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include <CLI/CLI.hpp>
#include <pybind11/stl.h>

#include "apps/command.h"
#include "apps/stage_options.h"
#include "core/overloaded.h"

namespace rivermetry::python {

void BindErrors(py::module_& m) {
  // Registered base first: pybind11 tries the translators of later registrations first, so InternalError
  // (derived from ProcessingError in C++) maps to its own class.
  static py::exception<InputError> input(m, "InputError", PyExc_ValueError);
  static py::exception<ProcessingError> processing(m, "ProcessingError", PyExc_RuntimeError);
  static py::exception<InternalError> internal(m, "InternalError", processing.ptr());
  input.doc() = "The input is wrong: the message names the file, the line, the field or keyword and the value.";
  processing.doc() = "The input was valid but a stage could not produce a result (the message says why).";
  internal.doc() = "An internal check failed: a bug in rivermetry, not in the input (please report it).";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InternalError& e) {
      PyErr_SetString(internal.ptr(), e.what());
    } catch (const ProcessingError& e) {
      PyErr_SetString(processing.ptr(), e.what());
    } catch (const InputError& e) {
      PyErr_SetString(input.ptr(), e.what());
    }
  });
}

py::object JsonToPython(const Json& j) {
  switch (j.type()) {
    case Json::value_t::null: return py::none();
    case Json::value_t::boolean: return py::bool_(j.get<bool>());
    case Json::value_t::number_integer: return py::int_(j.get<int64_t>());
    case Json::value_t::number_unsigned: return py::int_(j.get<uint64_t>());
    case Json::value_t::number_float: return py::float_(j.get<double>());
    case Json::value_t::string: return py::str(j.get<std::string>());
    case Json::value_t::array: {
      py::list l;
      for (const auto& v : j) l.append(JsonToPython(v));
      return std::move(l);
    }
    case Json::value_t::object: {
      py::dict d;
      for (const auto& [k, v] : j.items()) d[py::str(k)] = JsonToPython(v);
      return std::move(d);
    }
    default: return py::none();
  }
}

Json PythonToJson(const py::handle& h, const std::string& what) {
  if (h.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(h)) return h.cast<bool>();
  if (py::isinstance<py::int_>(h)) return h.cast<int64_t>();
  if (py::isinstance<py::float_>(h)) {
    const double v = h.cast<double>();
    return std::isfinite(v) ? Json(v) : Json(nullptr);  // NaN = unset, as in options.json
  }
  if (py::isinstance<py::str>(h)) return h.cast<std::string>();
  if (py::hasattr(h, "__fspath__")) return py::str(h.attr("__fspath__")()).cast<std::string>();  // pathlib
  if (py::isinstance<py::dict>(h)) {
    Json o = Json::object();
    for (const auto& [k, v] : h.cast<py::dict>()) o[py::str(k).cast<std::string>()] = PythonToJson(v, what);
    return o;
  }
  if (py::isinstance<py::list>(h) || py::isinstance<py::tuple>(h) || py::hasattr(h, "tolist")) {
    const py::object seq = py::hasattr(h, "tolist") ? h.attr("tolist")() : py::reinterpret_borrow<py::object>(h);
    if (!py::isinstance<py::list>(seq) && !py::isinstance<py::tuple>(seq)) return PythonToJson(seq, what);  // numpy scalar
    Json a = Json::array();
    for (const auto& v : seq) a.push_back(PythonToJson(v, what));
    return a;
  }
  ThrowInput("{}: cannot use a value of Python type '{}' (give a bool, number, string, list or dict)", what,
             py::str(py::type::of(h).attr("__name__")).cast<std::string>());
}

std::string KeywordOf(const OptionField& f) {
  std::string k = f.flag;
  std::replace(k.begin(), k.end(), '-', '_');
  return k;
}

namespace {

// Levenshtein distance, for "did you mean" in unknown-keyword errors.
size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

}  // namespace

void ApplyKeywords(OptionTable& table, const py::kwargs& kwargs, const std::string& function,
                   const std::vector<std::string>& inputs) {
  for (const auto& [k, v] : kwargs) {
    const std::string name = py::str(k).cast<std::string>();
    if (std::find(inputs.begin(), inputs.end(), name) != inputs.end()) continue;
    const std::string what = fmt::format("{}: keyword '{}'", function, name);
    if (name == "options") {
      if (v.is_none()) continue;
      if (!py::isinstance<py::dict>(v)) ThrowInput("{} must be a dict of option keys (as in the project file)", what);
      // Dotted keys ("tracker.min_score": 0.5) are nested first, so that both spellings work.
      Json nested = Json::object();
      for (const auto& [ok, ov] : v.cast<py::dict>()) {
        const std::string key = py::str(ok).cast<std::string>();
        Json* node = &nested;
        size_t start = 0;
        for (size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.', start)) {
          node = &(*node)[key.substr(start, dot - start)];
          start = dot + 1;
        }
        (*node)[key.substr(start)] = PythonToJson(ov, what);
      }
      table.ReadJson(nested, function + ": options");
      continue;
    }
    OptionField* field = nullptr;
    for (OptionField& f : table.fields())
      if (KeywordOf(f) == name) field = &f;
    if (!field) {
      std::vector<std::pair<size_t, std::string>> near;
      for (const OptionField& f : table.fields()) near.emplace_back(EditDistance(name, KeywordOf(f)), KeywordOf(f));
      for (const std::string& in : inputs) near.emplace_back(EditDistance(name, in), in);
      std::sort(near.begin(), near.end());
      std::string hint;
      for (size_t i = 0; i < near.size() && i < 3 && near[i].first <= 3; ++i)
        hint += (hint.empty() ? "" : ", ") + near[i].second;
      ThrowInput("{}: unknown keyword argument '{}'{}", function, name,
                 hint.empty() ? std::string(" (rivermetry.options('...') lists the options)")
                              : " (did you mean " + hint + "?)");
    }
    Json value = PythonToJson(v, what);
    if (field->flag_sets_false) {  // `no_budget=True` is the CLI's `--no-budget`: the field set to false
      if (!value.is_boolean()) ThrowInput("{} must be True or False", what);
      value = !value.get<bool>();
    }
    field->SetFromJson(value, what);
  }
}

namespace {

std::string PythonTypeName(const OptionField& f) {
  return std::visit(Overloaded{[](bool*) { return std::string("bool"); }, [](int*) { return std::string("int"); },
                               [](int64_t*) { return std::string("int"); }, [](uint64_t*) { return std::string("int"); },
                               [](double*) { return std::string("float"); },
                               [](std::string*) { return std::string("str"); },
                               [](std::vector<double>*) { return std::string("list[float]"); },
                               [](std::vector<uint8_t>*) { return std::string("list[int]"); },
                               [](const OptionChoice&) { return std::string("str"); }},
                    f.value);
}

// The Python value of a field as a keyword default (flag_sets_false: the keyword's, i.e. inverted).
py::object KeywordDefault(const OptionField& f) {
  Json v = f.Get();
  if (f.flag_sets_false && v.is_boolean()) v = !v.get<bool>();
  if (v.is_null() && std::holds_alternative<double*>(f.value)) return py::float_(std::numeric_limits<double>::quiet_NaN());
  return JsonToPython(v);
}

py::list TableRows(const OptionTable& table) {
  py::list rows;
  for (const OptionField& f : table.fields()) {
    py::dict r;
    r["keyword"] = KeywordOf(f);
    r["flag"] = "--" + f.flag;
    r["key"] = f.key;
    r["type"] = PythonTypeName(f);
    r["default"] = KeywordDefault(f);
    r["cli_default"] = f.ValueString();  // as the CLI shows it
    r["help"] = f.help;
    if (const auto* c = std::get_if<OptionChoice>(&f.value)) r["choices"] = c->names;
    r["inverted"] = f.flag_sets_false;
    rows.append(r);
  }
  return rows;
}

}  // namespace

std::vector<CliFlag> CliFlagsOf(const std::string& command) {
  for (const CommandSpec& c : RegisteredCommands())
    if (c.name == command) {
      CLI::App app;
      CLI::App* sub = app.add_subcommand(c.name);
      c.setup(sub);
      std::vector<CliFlag> flags;
      for (const CLI::Option* o : sub->get_options()) {
        if (o->get_name() == "--help") continue;
        flags.push_back({o->get_name(), o->get_lnames(), o->get_description(), o->get_required(), o->get_default_str()});
      }
      return flags;
    }
  ThrowInput("rivermetry: no subcommand '{}'", command);
}

std::string OptionsDoc(const OptionTable& table) {
  std::string doc;
  for (const OptionField& f : table.fields()) {
    const py::object d = KeywordDefault(f);
    doc += fmt::format("    {}: {} = {}\n        {}{} [{}]\n", KeywordOf(f), PythonTypeName(f),
                       py::repr(d).cast<std::string>(), f.help,
                       f.flag_sets_false ? " (True sets " + f.key + " to false)" : std::string(), f.key);
  }
  return doc;
}

PyProgressObserver::~PyProgressObserver() {
  if (!type_ && !value_ && !traceback_) return;
  py::gil_scoped_acquire gil;
  Py_XDECREF(type_);
  Py_XDECREF(value_);
  Py_XDECREF(traceback_);
}

void PyProgressObserver::Stop() {
  PyErr_Fetch(&type_, &value_, &traceback_);
  throw Interrupted("stopped (KeyboardInterrupt or an exception in the progress callback)");
}

void PyProgressObserver::OnProgress(const std::string& label, int64_t done, int64_t total) {
  py::gil_scoped_acquire gil;
  if (type_) throw Interrupted("stopped");
  if (PyErr_CheckSignals() != 0) Stop();
  if (callback_.is_none()) return;
  try {
    callback_(label, done, total);
  } catch (py::error_already_set& e) {
    e.restore();
    Stop();
  }
}

void PyProgressObserver::CheckInterrupt() {
  py::gil_scoped_acquire gil;
  if (type_) throw Interrupted("stopped");
  if (PyErr_CheckSignals() != 0) Stop();
}

bool PyProgressObserver::RestoreError() {
  if (!type_) return false;
  PyErr_Restore(type_, value_, traceback_);
  type_ = value_ = traceback_ = nullptr;
  return true;
}

void BindOptions(py::module_& m) {
  m.def(
      "options",
      [](const std::string& command) {
        for (const StageOptionsSpec& s : StageOptionsSpecs())
          if (s.command == command) {
            auto bound = s.make();
            return TableRows(bound->table());
          }
        std::string names;
        for (const StageOptionsSpec& s : StageOptionsSpecs()) names += (names.empty() ? "" : ", ") + s.command;
        ThrowInput("rivermetry.options: unknown stage '{}' (known: {})", command, names);
      },
      py::arg("stage"),
      "The options of a stage as a list of dicts (keyword, flag, key, type, default, help, choices): the same\n"
      "registration that makes the CLI flags of `rivermetry <stage>` and the keys of its project-file block.");
  m.def(
      "stages", []() {
        py::list l;
        for (const StageOptionsSpec& s : StageOptionsSpecs()) {
          py::dict d;
          d["command"] = s.command;
          d["project_block"] = s.project_block;
          d["type"] = s.type;
          l.append(d);
        }
        return l;
      },
      "The stages with options: CLI subcommand, project-file block and C++ options struct.");
  m.def(
      "cli_flags",
      [](const std::string& command) {
        py::list l;
        for (const CliFlag& f : CliFlagsOf(command)) {
          py::dict d;
          d["name"] = f.name;
          d["long"] = f.longs;
          d["positional"] = f.longs.empty();
          d["description"] = f.description;
          d["required"] = f.required;
          d["default"] = f.default_str;
          l.append(d);
        }
        return l;
      },
      py::arg("command"),
      "The flags of the CLI subcommand `rivermetry <command>` as its parser defines them (name, long names,\n"
      "description, required): what docs/python.md's flag <-> keyword table and the binding tests compare with.");
  m.def(
      "set_log_level", [](const std::string& level) { SetLogLevel(ParseLogLevel(level)); }, py::arg("level"),
      "Log level of the C++ stages' messages on stderr: debug, info (default), warning, error or quiet.");
}

}  // namespace rivermetry::python
