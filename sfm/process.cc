#include "sfm/process.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <thread>

#include <fmt/format.h>

#include "core/error.h"
#include "core/log.h"

extern char** environ;

namespace rivermetry {

void ProcessOptions::Check() const {
  RM_CHECK_OPTION(timeout_s > 0, "timeout_s", timeout_s);
  RM_CHECK_OPTION(poll_interval_s > 0, "poll_interval_s", poll_interval_s);
  RM_CHECK_OPTION(nice_increment >= 0 && nice_increment <= 19, "nice_increment", nice_increment);
}

std::string FormatCommandLine(const std::vector<std::string>& argv) {
  std::string s;
  for (const auto& a : argv) {
    if (!s.empty()) s += ' ';
    if (a.empty() || a.find_first_of(" \t\"'") != std::string::npos)
      s += "'" + a + "'";
    else
      s += a;
  }
  return s;
}

std::string FileTail(const std::string& path, int max_lines, size_t max_bytes) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) return "";
  const std::streamoff size = f.tellg();
  const std::streamoff start = std::max<std::streamoff>(0, size - static_cast<std::streamoff>(max_bytes));
  f.seekg(start);
  std::string data(static_cast<size_t>(size - start), '\0');
  f.read(data.data(), static_cast<std::streamsize>(data.size()));
  std::vector<std::string> lines;
  size_t b = 0;
  while (b < data.size()) {
    size_t e = data.find('\n', b);
    if (e == std::string::npos) e = data.size();
    std::string l = data.substr(b, e - b);
    if (!l.empty() && l.back() == '\r') l.pop_back();
    if (!l.empty()) lines.push_back(l);
    b = e + 1;
  }
  std::string out;
  const size_t first = lines.size() > static_cast<size_t>(max_lines) ? lines.size() - max_lines : 0;
  for (size_t i = first; i < lines.size(); ++i) out += (out.empty() ? "" : " | ") + lines[i];
  return out;
}

ProcessResult RunProcess(const std::vector<std::string>& argv, const ProcessOptions& options) {
  options.Check();
  if (argv.empty()) ThrowProcessing("RunProcess: empty argument vector");
  LogInfo("run: {}", FormatCommandLine(argv));

  // Environment: the parent's plus extra_env (replacing same-named entries).
  std::vector<std::string> env_strings;
  for (char** e = environ; e && *e; ++e) {
    const std::string kv(*e);
    const std::string key = kv.substr(0, kv.find('='));
    bool replaced = false;
    for (const auto& [k, v] : options.extra_env) replaced |= (k == key);
    if (!replaced) env_strings.push_back(kv);
  }
  for (const auto& [k, v] : options.extra_env) env_strings.push_back(k + "=" + v);
  std::vector<char*> envp;
  for (auto& s : env_strings) envp.push_back(s.data());
  envp.push_back(nullptr);

  std::vector<std::string> args = argv;
  std::vector<std::string> wrapped;
  if (options.nice_increment > 0) {
    wrapped = {"nice", "-n", std::to_string(options.nice_increment)};
    wrapped.insert(wrapped.end(), args.begin(), args.end());
    args = wrapped;
  }
  std::vector<char*> cargv;
  for (auto& a : args) cargv.push_back(a.data());
  cargv.push_back(nullptr);

  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO,
                                   options.stdout_path.empty() ? "/dev/null" : options.stdout_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, STDERR_FILENO,
                                   options.stderr_path.empty() ? "/dev/null" : options.stderr_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attr, 0);  // own process group, so a timeout kills its children too

  pid_t pid = 0;
  const auto start = std::chrono::steady_clock::now();
  const int rc = posix_spawnp(&pid, cargv[0], &fa, &attr, cargv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) ThrowProcessing("cannot start '{}': {}", args[0], std::strerror(rc));

  ProcessResult result;
  auto elapsed = [&]() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  double last_poll = 0.0;
  int status = 0;
  struct rusage usage {};
  for (;;) {
    const pid_t w = wait4(pid, &status, WNOHANG, &usage);
    if (w == pid) break;
    if (w < 0 && errno != EINTR) ThrowProcessing("waitpid for '{}' failed: {}", args[0], std::strerror(errno));
    const double t = elapsed();
    if (t > options.timeout_s) {
      result.timed_out = true;
      kill(-pid, SIGTERM);
      for (int i = 0; i < 50 && wait4(pid, &status, WNOHANG, &usage) == 0; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      kill(-pid, SIGKILL);
      wait4(pid, &status, 0, &usage);
      break;
    }
    try {
      CheckInterrupt();
    } catch (...) {  // stop the child's whole process group before unwinding
      kill(-pid, SIGKILL);
      waitpid(pid, &status, 0);
      throw;
    }
    if (options.on_poll && t - last_poll >= options.poll_interval_s) {
      last_poll = t;
      options.on_poll(t);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  result.seconds = elapsed();
  result.peak_memory_mib = usage.ru_maxrss / 1024.0;  // KiB on Linux
  if (WIFEXITED(status)) {
    result.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    result.signal = WTERMSIG(status);
    result.exit_code = -1;
  }
  return result;
}

void CheckProcessResult(const std::string& stage, const std::vector<std::string>& argv, const ProcessResult& r,
                        const std::string& stderr_path) {
  if (r.ok()) return;
  std::string why;
  if (r.timed_out)
    why = fmt::format("timed out after {:.0f} s", r.seconds);
  else if (r.signal)
    why = fmt::format("was killed by signal {}", r.signal);
  else
    why = fmt::format("exited with code {}", r.exit_code);
  ThrowProcessing("{}: '{}' {}; stderr ({}) tail: {}", stage, FormatCommandLine(argv), why, stderr_path,
                  FileTail(stderr_path));
}

}  // namespace rivermetry
