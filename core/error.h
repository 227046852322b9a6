// Errors and checks shared by every module.
//
// Two kinds of failure, mapped to the CLI's exit codes:
//   InputError      (exit 1) - the user's input is wrong: a file, a field, a value. The message names it.
//   ProcessingError (exit 2) - the input was valid but a stage could not produce a result
//                              (a solver diverged, COLMAP registered no image, ...).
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

// Internal invariant: a bug if it fires, reported as a processing error with the location.
#define RM_CHECK(cond)                                                                          \
  do {                                                                                          \
    if (!(cond))                                                                                \
      ::rivermetry::ThrowProcessing("internal check failed: {} ({}:{})", #cond, __FILE__, __LINE__); \
  } while (0)

}  // namespace rivermetry
