// The CLI's exit codes: which code and which one-line message an exception escaping a subcommand gets.
//   0 success, 1 InputError (bad input), 2 ProcessingError (valid input that could not be processed; also any
//   other std::exception, out of memory included), 3 InternalError (RM_CHECK failed: a bug in rivermetry).
#pragma once

#include <exception>
#include <string>

namespace rivermetry {

struct ExitStatus {
  int code = 0;
  std::string message;  // for stderr, without the "rivermetry: " prefix and the newline
};

// `error` must not be null. CLI11's parse errors are handled by main() before this.
ExitStatus ExitStatusFor(const std::exception_ptr& error);

}  // namespace rivermetry
