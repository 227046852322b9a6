// Shared machinery of the Python module: the exception types, JSON <-> Python, keyword arguments onto an
// options table (core/options.h: the same registration that makes the CLI flags), and the call wrapper that
// releases the GIL, reports progress to an optional Python callback and turns Ctrl-C into KeyboardInterrupt.
#pragma once

#include <exception>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <pybind11/pybind11.h>

#include "core/config.h"
#include "core/error.h"
#include "core/log.h"
#include "core/options.h"

namespace rivermetry::python {

namespace py = pybind11;

void BindErrors(py::module_& m);
void BindOptions(py::module_& m);
void BindTypes(py::module_& m);
void BindStages(py::module_& m);

py::object JsonToPython(const Json& j);
Json PythonToJson(const py::handle& h, const std::string& what);

// The Python keyword of an option field: its CLI flag with '-' -> '_' (`--min-score` <-> `min_score=`).
std::string KeywordOf(const OptionField& f);

// Sets the fields of `table` named by `kwargs` (keywords as KeywordOf, or `options=` a dict of dotted or
// nested keys as in the project file). Keywords listed in `inputs` are skipped (the stage's input files).
// InputError naming `function`, the keyword and the value for an unknown keyword, a wrong type or a value
// outside a field's choices.
void ApplyKeywords(OptionTable& table, const py::kwargs& kwargs, const std::string& function,
                   const std::vector<std::string>& inputs = {});

// A flag of a CLI subcommand as its parser (CLI11, apps/cmd_*.cc) defines it.
struct CliFlag {
  std::string name;                // e.g. "--gcp-pixels" (a positional: its name)
  std::vector<std::string> longs;  // long names without dashes ("gcp-pixels", and "no-x" twins)
  std::string description;
  bool required = false;
  std::string default_str;         // the default the parser shows in --help ("" for flags without a value)
};
// The flags of `rivermetry <command>` (InputError for an unknown command).
std::vector<CliFlag> CliFlagsOf(const std::string& command);

// One line per option for a docstring: "min_score: float = 0.6  -- help [key]".
std::string OptionsDoc(const OptionTable& table);

// Reports progress to a Python callable(label, done, total) and stops the work on Ctrl-C (or when the
// callback raises): installed for the calling thread while a stage runs without the GIL.
class PyProgressObserver : public ProgressObserver {
 public:
  explicit PyProgressObserver(py::object callback) : callback_(std::move(callback)) {}
  ~PyProgressObserver() override;
  void OnProgress(const std::string& label, int64_t done, int64_t total) override;
  void CheckInterrupt() override;
  // With the GIL held: makes the Python error that stopped the work current again. False when there was none.
  bool RestoreError();

 private:
  void Stop();  // fetches the current Python error and throws Interrupted
  py::object callback_;
  PyObject* type_ = nullptr;
  PyObject* value_ = nullptr;
  PyObject* traceback_ = nullptr;
};

// Runs `f()` without the GIL, with a PyProgressObserver on this thread. Exceptions come back with the GIL held:
// InputError / ProcessingError are translated by the module's translators, Interrupted re-raises the Python
// exception that caused it (KeyboardInterrupt, or the callback's own).
template <typename F>
auto CallWithProgress(const py::object& progress, F&& f) -> decltype(f()) {
  using R = decltype(f());
  auto observer = std::make_shared<PyProgressObserver>(progress);
  std::exception_ptr error;
  std::optional<std::conditional_t<std::is_void_v<R>, bool, R>> result;
  {
    py::gil_scoped_release release;
    auto previous = SetThreadProgressObserver(observer);
    try {
      if constexpr (std::is_void_v<R>) {
        f();
        result = true;
      } else {
        result.emplace(f());
      }
    } catch (...) {
      error = std::current_exception();
    }
    SetThreadProgressObserver(previous);
  }
  if (error) {
    try {
      std::rethrow_exception(error);
    } catch (const Interrupted&) {
      if (observer->RestoreError()) throw py::error_already_set();
      throw;
    }
  }
  if constexpr (!std::is_void_v<R>) return std::move(*result);
}

}  // namespace rivermetry::python
