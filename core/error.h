// Errors and checks shared by every module.
//
// Three kinds of failure, mapped to the CLI's exit codes:
//   InputError      (exit 1) - the user's input is wrong: a file, a field, a value. The message names it.
//   ProcessingError (exit 2) - the input was valid but a stage could not produce a result
//                              (a solver diverged, COLMAP registered no image, ...).
//   InternalError   (exit 3) - an internal invariant failed (RM_CHECK): a bug in rivermetry, not in the input.
//                              Derived from ProcessingError, so code that catches processing failures to
//                              carry on still does; only the CLI's exit code and message tell it apart.
// Messages are one line and name the file/line/field and the offending value.
#pragma once

#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace rivermetry {

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

class ProcessingError : public std::runtime_error {
 public:
  explicit ProcessingError(const std::string& what) : std::runtime_error(what) {}
};

class InternalError : public ProcessingError {
 public:
  explicit InternalError(const std::string& what) : ProcessingError(what) {}
};

// Long work stopped on request (a progress observer's CheckInterrupt, core/log.h: Ctrl-C in Python).
class Interrupted : public ProcessingError {
 public:
  explicit Interrupted(const std::string& what) : ProcessingError(what) {}
};

template <typename... Args>
[[noreturn]] void ThrowInput(fmt::format_string<Args...> f, Args&&... args) {
  throw InputError(fmt::format(f, std::forward<Args>(args)...));
}

template <typename... Args>
[[noreturn]] void ThrowProcessing(fmt::format_string<Args...> f, Args&&... args) {
  throw ProcessingError(fmt::format(f, std::forward<Args>(args)...));
}

// Option checks: `RM_CHECK_OPTION(x > 0, "template_size_px", x)` throws InputError
// "invalid option template_size_px = -3 (requires x > 0)".
#define RM_CHECK_OPTION(cond, field, value)                                                     \
  do {                                                                                          \
    if (!(cond))                                                                                \
      ::rivermetry::ThrowInput("invalid option {} = {} (requires {})", field, value, #cond);    \
  } while (0)

// Internal invariant: a bug if it fires, reported as an InternalError (exit 3) with the location.
#define RM_CHECK(cond)                                                                                  \
  do {                                                                                                  \
    if (!(cond))                                                                                        \
      throw ::rivermetry::InternalError(                                                                \
          ::fmt::format("internal check failed: {} ({}:{})", #cond, __FILE__, __LINE__));               \
  } while (0)

}  // namespace rivermetry
