#include "core/log.h"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <mutex>

#include "core/error.h"

namespace rivermetry {
namespace {
std::atomic<int> g_level{static_cast<int>(LogLevel::kInfo)};
std::mutex g_mutex;
thread_local std::shared_ptr<ProgressObserver> t_observer;
}  // namespace

std::shared_ptr<ProgressObserver> SetThreadProgressObserver(std::shared_ptr<ProgressObserver> observer) {
  std::swap(observer, t_observer);
  return observer;
}

void CheckInterrupt() {
  if (t_observer) t_observer->CheckInterrupt();
}

void SetLogLevel(LogLevel level) { g_level = static_cast<int>(level); }
LogLevel GetLogLevel() { return static_cast<LogLevel>(g_level.load()); }

LogLevel ParseLogLevel(const std::string& name) {
  if (name == "debug") return LogLevel::kDebug;
  if (name == "info") return LogLevel::kInfo;
  if (name == "warning") return LogLevel::kWarning;
  if (name == "error") return LogLevel::kError;
  if (name == "quiet") return LogLevel::kQuiet;
  ThrowInput("unknown log level '{}' (use debug, info, warning, error or quiet)", name);
}

void LogMessage(LogLevel level, const std::string& message) {
  static const char kTag[] = {'D', 'I', 'W', 'E'};
  std::time_t now = std::time(nullptr);
  std::tm tm{};
  localtime_r(&now, &tm);
  char stamp[16];
  std::strftime(stamp, sizeof(stamp), "%H:%M:%S", &tm);
  std::lock_guard<std::mutex> lock(g_mutex);
  std::fprintf(stderr, "[rivermetry %c %s] %s\n", kTag[static_cast<int>(level) & 3], stamp, message.c_str());
  std::fflush(stderr);
}

Progress::Progress(std::string label, int64_t total, std::string unit)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total), tty_(isatty(fileno(stderr)) != 0),
      start_(std::chrono::steady_clock::now()), last_print_(start_) {
  observer_ = t_observer;
  last_notify_ = start_;
}

void Progress::Notify(std::chrono::steady_clock::time_point now, bool final_line) {
  if (!observer_) return;
  if (!final_line && std::chrono::duration<double>(now - last_notify_).count() < 0.1) return;
  last_notify_ = now;
  observer_->OnProgress(label_, done_, total_);
}

Progress::~Progress() {
  if (finished_) return;
  finished_ = true;  // no observer here: it may throw, and a destructor must not
  if (GetLogLevel() <= LogLevel::kInfo) Print(true);
}

double Progress::ElapsedSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::Update(int64_t done) {
  done_ = done;
  const auto now = std::chrono::steady_clock::now();
  Notify(now, false);
  if (GetLogLevel() > LogLevel::kInfo) return;
  const int decile = total_ > 0 ? static_cast<int>(10 * done_ / total_) : 0;
  const double since = std::chrono::duration<double>(now - last_print_).count();
  if (tty_ ? since > 0.2 : (decile > last_decile_ || since > 5.0)) {
    last_decile_ = decile;
    last_print_ = now;
    Print(false);
  }
}

void Progress::Finish() {
  if (finished_) return;
  finished_ = true;
  Notify(std::chrono::steady_clock::now(), true);
  if (GetLogLevel() > LogLevel::kInfo) return;
  Print(true);
}

void Progress::Print(bool final_line) {
  const double t = ElapsedSeconds();
  // A rate over less than half a second (the first items) says nothing: shown as "--".
  const std::string rate = t >= 0.5 ? fmt::format("{:.1f}", done_ / t) : std::string("--");
  const double pct = total_ > 0 ? 100.0 * done_ / total_ : 100.0;
  std::lock_guard<std::mutex> lock(g_mutex);
  if (tty_) {
    const int width = 30;
    const int filled = static_cast<int>(width * pct / 100.0);
    std::string bar(std::max(0, std::min(width, filled)), '#');
    bar.resize(width, '.');
    std::fprintf(stderr, "\r%s [%s] %3.0f%% (%lld/%lld) %s %s/s %.1fs%s", label_.c_str(), bar.c_str(), pct,
                 static_cast<long long>(done_), static_cast<long long>(total_), rate.c_str(), unit_.c_str(), t,
                 final_line ? "\n" : "");
  } else {
    std::fprintf(stderr, "%s %3.0f%% (%lld/%lld) %s %s/s %.1fs\n", label_.c_str(), pct,
                 static_cast<long long>(done_), static_cast<long long>(total_), rate.c_str(), unit_.c_str(), t);
  }
  std::fflush(stderr);
}

double PeakMemoryMiB() {
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    if (key == "VmHWM:") {
      double kb = 0;
      in >> kb;
      return kb / 1024.0;
    }
    std::string rest;
    std::getline(in, rest);
  }
  return 0.0;
}

}  // namespace rivermetry
