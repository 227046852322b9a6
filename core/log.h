// Logging with levels and a progress display for long loops.
//
// Algorithms return report structs and do not print; stages and the CLI log. Log lines go to stderr as
//   [rivermetry I 12:03:04] message
// Progress shows a bar on a terminal and plain lines ("sfm: matching 40% (12/30) 3.1 it/s") otherwise,
// at most every 10 % or 5 s, so CI logs stay readable.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include <fmt/format.h>

namespace rivermetry {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3, kQuiet = 4 };

void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();
// Parses "debug", "info", "warning", "error", "quiet"; throws InputError otherwise.
LogLevel ParseLogLevel(const std::string& name);
void LogMessage(LogLevel level, const std::string& message);

template <typename... Args>
void LogDebug(fmt::format_string<Args...> f, Args&&... args) {
  if (GetLogLevel() <= LogLevel::kDebug) LogMessage(LogLevel::kDebug, fmt::format(f, std::forward<Args>(args)...));
}
template <typename... Args>
void LogInfo(fmt::format_string<Args...> f, Args&&... args) {
  if (GetLogLevel() <= LogLevel::kInfo) LogMessage(LogLevel::kInfo, fmt::format(f, std::forward<Args>(args)...));
}
template <typename... Args>
void LogWarning(fmt::format_string<Args...> f, Args&&... args) {
  if (GetLogLevel() <= LogLevel::kWarning) LogMessage(LogLevel::kWarning, fmt::format(f, std::forward<Args>(args)...));
}
template <typename... Args>
void LogError(fmt::format_string<Args...> f, Args&&... args) {
  if (GetLogLevel() <= LogLevel::kError) LogMessage(LogLevel::kError, fmt::format(f, std::forward<Args>(args)...));
}

// An observer of long work on one calling thread (the Python bindings: a progress callback and Ctrl-C).
// Progress objects created on that thread report to it (at most every 0.1 s, and when finished, whatever the
// log level), and CheckInterrupt() asks it whether to stop; either may throw `Interrupted` (core/error.h),
// which unwinds the work (child processes such as COLMAP are killed). Without an observer both are no-ops.
class ProgressObserver {
 public:
  virtual ~ProgressObserver() = default;
  virtual void OnProgress(const std::string& label, int64_t done, int64_t total) = 0;
  virtual void CheckInterrupt() = 0;
};
// Installs `observer` for the calling thread (nullptr removes it); returns the previous one.
std::shared_ptr<ProgressObserver> SetThreadProgressObserver(std::shared_ptr<ProgressObserver> observer);
// The calling thread's observer's CheckInterrupt(), if there is one.
void CheckInterrupt();

// Progress of a loop of known length. Thread-compatible (call Update from one thread).
class Progress {
 public:
  // `unit` names what is counted ("frames", "points"); rates are printed as "<rate> <unit>/s".
  Progress(std::string label, int64_t total, std::string unit = "it");
  ~Progress();
  void Update(int64_t done);  // absolute count done so far
  void Increment() { Update(done_ + 1); }
  void Finish();              // prints the final line and tells the observer (the destructor only prints)
  double ElapsedSeconds() const;

 private:
  void Print(bool final_line);
  void Notify(std::chrono::steady_clock::time_point now, bool final_line);
  std::shared_ptr<ProgressObserver> observer_;  // the creating thread's
  std::chrono::steady_clock::time_point last_notify_;
  std::string label_;
  std::string unit_;
  int64_t total_;
  int64_t done_ = 0;
  int last_decile_ = -1;
  bool finished_ = false;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
};

// Wall-clock timer for stage reports.
class Timer {
 public:
  Timer() : start_(std::chrono::steady_clock::now()) {}
  double Seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  void Restart() { start_ = std::chrono::steady_clock::now(); }

 private:
  std::chrono::steady_clock::time_point start_;
};

// Peak resident memory of this process in MiB (from /proc/self/status VmHWM), for benchmarks and reports.
double PeakMemoryMiB();

}  // namespace rivermetry
