#include "apps/pipeline.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"

namespace fs = std::filesystem;

namespace rivermetry {

uint64_t Fnv(uint64_t h, const void* data, size_t n) {
  constexpr uint64_t kFnvPrime = 1099511628211ull;
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * kFnvPrime;
  return h;
}

namespace {

uint64_t HashFile(uint64_t h, const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInput("{}: cannot be read", path);
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h = Fnv(h, buf.data(), static_cast<size_t>(in.gcount()));
  }
  return h;
}

}  // namespace

uint64_t HashPath(const std::string& path) {
  uint64_t h = kFnvOffset;
  std::error_code ec;
  if (!fs::exists(path, ec)) ThrowInput("{}: no such file or folder", path);
  if (fs::is_directory(path)) {
    std::vector<std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(path))
      if (e.is_regular_file()) files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      const std::string rel = fs::relative(f, path).string();
      h = Fnv(h, rel.data(), rel.size());
      h = HashFile(h, f);
    }
    return h;
  }
  return HashFile(h, path);
}

std::string HexKey(uint64_t h) { return fmt::format("{:016x}", h); }

OutputFolderLock::OutputFolderLock(const std::string& dir) : path_(JoinPath(dir, ".rivermetry.lock")) {
  // Not O_TRUNC: a refused run must not erase the holder's pid.
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) ThrowInput("{}: cannot create the run lock file: {}", path_, std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char buf[32] = {0};
    const ssize_t n = ::pread(fd_, buf, sizeof(buf) - 1, 0);
    ::close(fd_);
    fd_ = -1;
    if (err != EWOULDBLOCK) ThrowInput("{}: cannot lock: {}", path_, std::strerror(err));
    std::string pid = n > 0 ? std::string(buf, size_t(n)) : std::string();
    pid.erase(std::remove_if(pid.begin(), pid.end(), [](char c) { return c < '0' || c > '9'; }), pid.end());
    ThrowProcessing("output folder {} is in use by another rivermetry run ({}; lock {}): wait for it to finish or "
                    "give this project another output_dir",
                    dir, pid.empty() ? "pid unknown" : "pid " + pid, path_);
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) != ssize_t(pid.size()))
    LogWarning("{}: could not write this run's pid into the lock file: {}", path_, std::strerror(errno));
}

OutputFolderLock::~OutputFolderLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the lock; the file stays (removing it would race with a new holder)
}

OutputFolderLock::OutputFolderLock(OutputFolderLock&& other) noexcept
    : path_(std::move(other.path_)), fd_(other.fd_) {
  other.fd_ = -1;
}

OutputFolderLock& OutputFolderLock::operator=(OutputFolderLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(other.path_);
    fd_ = other.fd_;
    other.fd_ = -1;
  }
  return *this;
}

namespace {
const std::string& EnsuredDirectory(const std::string& dir) {
  EnsureDirectory(dir);
  return dir;
}
}  // namespace

Pipeline::Pipeline(std::string project_dir)
    : project_dir_(std::move(project_dir)), lock_(EnsuredDirectory(project_dir_)) {}

void Pipeline::AddStage(StageSpec spec) {
  for (const auto& d : spec.depends_on) {
    bool found = false;
    for (const auto& s : stages_) found = found || s.name == d;
    if (!found) ThrowProcessing("stage '{}' depends on unknown or later stage '{}'", spec.name, d);
  }
  stages_.push_back(std::move(spec));
}

std::string Pipeline::StageDir(const std::string& name) const { return JoinPath(project_dir_, name); }

Json Pipeline::CompletedSummary(const std::string& name) const {
  const std::string f = JoinPath(StageDir(name), "stage.json");
  if (!FileExists(f)) return Json();
  return LoadJsonFile(f).value("summary", Json());
}

std::vector<StageOutcome> Pipeline::Run(const PipelineRunOptions& opt) {
  for (const auto& o : opt.only) {
    bool found = false;
    for (const auto& s : stages_) found = found || s.name == o;
    if (!found) {
      std::string names;
      for (const auto& s : stages_) names += (names.empty() ? "" : ", ") + s.name;
      ThrowInput("unknown stage '{}' (stages: {})", o, names);
    }
  }
  std::map<std::string, std::string> keys;
  std::map<std::string, bool> reran;
  // Each execution of a stage gets a run id; a stage records the run ids of the upstream outputs it used, so
  // an upstream stage re-run on its own (--only X --force) makes the stages after it stale.
  std::map<std::string, std::string> run_ids;
  std::vector<StageOutcome> out;
  // Stages whose outputs a selected stage reads (directly or through others): these must be complete.
  std::set<std::string> needed;
  for (auto it = stages_.rbegin(); it != stages_.rend(); ++it) {
    const bool sel = opt.only.empty() || std::find(opt.only.begin(), opt.only.end(), it->name) != opt.only.end();
    if (sel || needed.count(it->name))
      for (const auto& d : it->depends_on) needed.insert(d);
  }
  int index = 0;
  for (const auto& s : stages_) {
    ++index;
    uint64_t h = Fnv(kFnvOffset, &kResultsRevision, sizeof(kResultsRevision));
    h = Fnv(h, s.name.data(), s.name.size());
    const std::string opts = s.options.dump();
    h = Fnv(h, opts.data(), opts.size());
    for (const auto& p : s.input_paths) {
      h = Fnv(h, p.data(), p.size());
      const uint64_t ph = HashPath(p);
      h = Fnv(h, &ph, sizeof(ph));
    }
    bool upstream_reran = false;
    for (const auto& d : s.depends_on) {
      h = Fnv(h, keys[d].data(), keys[d].size());
      upstream_reran = upstream_reran || reran[d];
    }
    const std::string key = HexKey(h);
    keys[s.name] = key;
    const std::string dir = StageDir(s.name);
    const std::string marker = JoinPath(dir, "stage.json");
    StageOutcome oc;
    oc.name = s.name;
    const bool selected = opt.only.empty() || std::find(opt.only.begin(), opt.only.end(), s.name) != opt.only.end();
    Json upstream_runs = Json::object();
    for (const auto& d : s.depends_on) upstream_runs[d] = run_ids[d];
    bool complete = false;
    std::string completed_run_id;
    if (FileExists(marker)) {
      try {
        const Json m = LoadJsonFile(marker);
        // (markers written before run ids existed carry no upstream_runs: their key decides alone)
        complete = m.value("key", "") == key && (!m.contains("upstream_runs") || m["upstream_runs"] == upstream_runs);
        completed_run_id = m.value("run_id", "");
      } catch (const InputError&) {
        complete = false;
      }
    }
    if (complete) run_ids[s.name] = completed_run_id;
    if (!selected && !complete && !needed.count(s.name)) {
      oc.skipped = true;
      LogInfo("[{}/{}] {}: not selected and out of date (its inputs changed): the next full run updates it", index,
              stages_.size(), s.name);
      out.push_back(oc);
      continue;
    }
    if (!selected) {
      if (!complete)
        ThrowInput("stage '{}' has not completed with the current inputs; run it (or the whole project) first", s.name);
      oc.skipped = true;
      oc.summary = CompletedSummary(s.name);
      LogInfo("[{}/{}] {}: not selected, using its completed outputs", index, stages_.size(), s.name);
      out.push_back(oc);
      continue;
    }
    if (complete && !opt.force && !upstream_reran) {
      oc.skipped = true;
      oc.summary = CompletedSummary(s.name);
      LogInfo("[{}/{}] {}: unchanged (inputs and options identical), skipped", index, stages_.size(), s.name);
      out.push_back(oc);
      continue;
    }
    LogInfo("[{}/{}] {}: running", index, stages_.size(), s.name);
    std::error_code ec;
    fs::remove(marker, ec);
    EnsureDirectory(dir);
    StageContext ctx{s.name, dir, s.options, Json::object()};
    WriteEffectiveOptions(dir, "run:" + s.name, s.options);
    Timer t;
    s.run(ctx);
    oc.seconds = t.Seconds();
    oc.summary = ctx.summary;
    Json m;
    m["stage"] = s.name;
    m["key"] = key;
    const std::string run_id = HexKey(
        Fnv(h, key.data(), key.size()) ^
        static_cast<uint64_t>(std::chrono::system_clock::now().time_since_epoch().count()));
    m["run_id"] = run_id;
    m["upstream_runs"] = upstream_runs;
    run_ids[s.name] = run_id;
    m["seconds"] = oc.seconds;
    m["summary"] = ctx.summary;
    WriteJsonFile(marker, m);
    reran[s.name] = true;
    LogInfo("[{}/{}] {}: done in {:.1f} s", index, stages_.size(), s.name, oc.seconds);
    out.push_back(oc);
  }
  return out;
}

}  // namespace rivermetry
