// Running external programs (COLMAP, ffmpeg) as child processes: the argument vector is logged, stdout
// and stderr go to files, the exit code is checked, a timeout is enforced (the whole process group is
// terminated), and the tail of stderr is attached to errors.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace rivermetry {

struct ProcessOptions {
  double timeout_s = 3600.0;        // wall-clock limit; the process group is killed when it is exceeded
  std::string stdout_path;          // file receiving stdout ("" -> /dev/null)
  std::string stderr_path;          // file receiving stderr ("" -> /dev/null)
  std::vector<std::pair<std::string, std::string>> extra_env;  // added to (or replacing in) the environment
  int nice_increment = 0;           // added niceness of the child (0..19)
  // Called about every `poll_interval_s` while the child runs, with the elapsed seconds.
  std::function<void(double elapsed_s)> on_poll;
  double poll_interval_s = 1.0;
  void Check() const;
};

struct ProcessResult {
  int exit_code = -1;       // exit status, or -1 when killed by a signal
  int signal = 0;           // terminating signal, 0 if none
  bool timed_out = false;
  double seconds = 0.0;
  double peak_memory_mib = 0.0;  // the child's peak resident set (its ru_maxrss)
  bool ok() const { return exit_code == 0 && !timed_out && signal == 0; }
};

// Starts argv[0] (looked up in PATH) with the arguments. Throws ProcessingError when it cannot be started.
ProcessResult RunProcess(const std::vector<std::string>& argv, const ProcessOptions& options);

// The last `max_lines` lines of a text file (for error messages), "" if unreadable.
std::string FileTail(const std::string& path, int max_lines = 15, size_t max_bytes = 4096);

// One printable command line (arguments with spaces quoted), for logs.
std::string FormatCommandLine(const std::vector<std::string>& argv);

// Throws ProcessingError "<stage>: '<cmd>' failed (exit N | timed out after S s); stderr tail: ..." unless ok.
void CheckProcessResult(const std::string& stage, const std::vector<std::string>& argv, const ProcessResult& result,
                        const std::string& stderr_path);

}  // namespace rivermetry
