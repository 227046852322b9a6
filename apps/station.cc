#include "apps/station.h"

#include <glob.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>

#include "apps/pipeline.h"
#include "bathymetry/stages.h"
#include "core/csv.h"
#include "core/options.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/time_util.h"
#include "discharge/rating_curve.h"
#include "velocimetry/video_metadata.h"

namespace fs = std::filesystem;

namespace rivermetry {
namespace {

// Size + FNV-1a of the first and last 64 KiB: tells a copy of a clip under another name from another clip without
// reading thousands of whole videos on every batch.
std::string Fingerprint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const uint64_t size = FileSizeBytes(path);
  uint64_t h = kFnvOffset;
  auto eat = [&](uint64_t offset, uint64_t n) {
    std::string buf(n, '\0');
    in.seekg(static_cast<std::streamoff>(offset));
    in.read(buf.data(), static_cast<std::streamsize>(n));
    h = Fnv(h, buf.data(), buf.size());
  };
  const uint64_t chunk = 64 * 1024;
  eat(0, std::min(size, chunk));
  if (size > chunk) eat(std::max(chunk, size - chunk), std::min(chunk, size - chunk));
  return fmt::format("{}:{:016x}", size, h);
}

std::vector<std::string> Glob(const std::string& pattern) {
  glob_t g{};
  const int rc = glob(pattern.c_str(), GLOB_NOSORT, nullptr, &g);
  std::vector<std::string> out;
  if (rc == 0)
    for (size_t i = 0; i < g.gl_pathc; ++i)
      if (fs::is_regular_file(g.gl_pathv[i])) out.push_back(fs::path(g.gl_pathv[i]).lexically_normal().string());
  globfree(&g);
  std::sort(out.begin(), out.end());
  return out;
}

// How an entry dates its videos.
struct TimeRule {
  std::string from;     // filename, container, csv, given
  std::string pattern;  // filename
  std::map<std::string, std::pair<double, int>> csv;  // file name or relative path -> time, line
  std::string csv_file;
  double given = 0;
};

TimeRule ReadTimeRule(const YamlReader& e, const std::string& where, const std::string& key, bool is_glob,
                      const std::string& base_dir) {
  TimeRule r;
  if (!e.Has("time")) {
    r.from = "container";
    return r;
  }
  const YAML::Node t = e.node()["time"];
  if (t.IsScalar()) {
    if (is_glob)
      ThrowInput("{}: {}.time = '{}': one time for a glob of videos; give {{from: filename, pattern: ...}}, "
                 "{{from: csv, file: ...}} or {{from: container}}",
                 where, key, t.Scalar());
    r.from = "given";
    r.given = ParseIsoTimeOrThrow(t.Scalar(), fmt::format("{}: {}.time", where, key));
    return r;
  }
  const YamlReader tr = e.Child("time");
  tr.RejectUnknownKeys({"from", "pattern", "file"});
  r.from = tr.Required<std::string>("from");
  if (r.from == "filename") {
    r.pattern = tr.Required<std::string>("pattern");
    try {
      TimeFromPattern("", r.pattern);  // an unsupported conversion is an error of the file, named here
    } catch (const InputError& e) {
      ThrowInput("{}: {}.time.pattern: {}", where, key, e.what());
    }
  } else if (r.from == "csv") {
    r.csv_file = ResolveProjectPath(base_dir, tr.Required<std::string>("file"), where, key + ".time.file", true);
    const CsvTable c = CsvTable::Read(r.csv_file);
    const int fc = c.Column("file"), tc = c.Column("time");
    for (size_t i = 0; i < c.rows(); ++i) {
      const double when = ParseIsoTimeOrThrow(c.Cell(i, tc), fmt::format("{}:{}: column 'time'", r.csv_file, c.LineOf(i)));
      if (!r.csv.emplace(c.Cell(i, fc), std::make_pair(when, c.LineOf(i))).second)
        ThrowInput("{}:{}: file '{}' is listed twice", r.csv_file, c.LineOf(i), c.Cell(i, fc));
    }
  } else if (r.from != "container") {
    ThrowInput("{}: {}.time.from = '{}' (expected filename, container or csv)", where, key, r.from);
  }
  return r;
}

void DateVideo(const TimeRule& rule, const std::string& base_dir, StationVideo* v) {
  const std::string& file = v->video.file;
  v->time_source = rule.from;
  if (rule.from == "given") {
    v->time_unix_s = rule.given;
  } else if (rule.from == "filename") {
    const std::string stem = fs::path(file).stem().string();
    v->time_unix_s = TimeFromPattern(stem, rule.pattern);
    if (!v->time_unix_s)
      v->problem = fmt::format("its name '{}' does not match the time pattern '{}'", stem, rule.pattern);
  } else if (rule.from == "csv") {
    const std::string rel = fs::path(file).lexically_relative(base_dir).string();
    auto it = rule.csv.find(rel);
    if (it == rule.csv.end()) it = rule.csv.find(fs::path(file).filename().string());
    if (it == rule.csv.end())
      v->problem = fmt::format("{} lists no time for it (column file: '{}' or '{}')", rule.csv_file, rel,
                               fs::path(file).filename().string());
    else
      v->time_unix_s = it->second.first;
  } else {
    try {
      const VideoContainerInfo info = ReadVideoContainerInfo(file);
      if (info.creation_time_unix_s)
        v->time_unix_s = info.creation_time_unix_s;
      else if (!info.creation_time_text.empty())
        v->problem = fmt::format("its container's creation_time '{}' is not an ISO 8601 time", info.creation_time_text);
      else
        v->problem = "its container records no creation time; date the videos by their names (time: {from: filename, "
                     "pattern: ...}) or a CSV (time: {from: csv, file: ...})";
    } catch (const InputError& e) {
      v->problem = e.what();
    }
  }
}

}  // namespace

Station ReadStation(const std::string& path) {
  Station s;
  s.file = path;
  s.base_dir = fs::absolute(path).parent_path().string();
  const YAML::Node doc = LoadYamlFile(path);
  const YamlReader root(doc, path);
  root.RejectUnknownKeys({"name", "crs", "output_dir", "survey", "videos", "levels", "section", "rating"});
  s.name = root.Optional<std::string>("name", fs::path(path).stem().string());
  s.crs = root.Optional<std::string>("crs", "");
  s.output_dir = ResolveProjectPath(s.base_dir, root.Optional<std::string>("output_dir", "station_out"), path,
                                    "output_dir", false);
  // The survey: inline, or a project file.
  if (!root.Has("survey")) ThrowInput("{}: 'survey' is required (a project's inputs and options, or its file)", path);
  const YAML::Node sv = doc["survey"];
  if (sv.IsScalar()) {
    const std::string pf = ResolveProjectPath(s.base_dir, sv.Scalar(), path, "survey", true);
    s.survey = ReadProjectNode(LoadYamlFile(pf), pf, "", false);
    if (!s.survey.videos.empty())
      LogWarning("{}: the survey project {} lists {} videos: a batch ignores them (list a station's videos under "
                 "videos:)", path, pf, s.survey.videos.size());
    s.survey.videos.clear();
  } else {
    s.survey = ReadProjectNode(sv, path, "survey", false);
    if (!s.survey.videos.empty())
      ThrowInput("{}: survey.inputs.videos: list a station's videos under the top-level videos:", path);
  }
  s.survey.name = s.name;
  if (!s.crs.empty()) s.survey.crs = s.crs;
  s.crs = s.survey.crs;
  s.survey.output_dir = JoinPath(s.output_dir, "survey");

  const YamlReader lv = root.Child("levels");
  lv.RejectUnknownKeys({"gauge", "std_m", "max_gap_s", "tolerance_s"});
  s.gauge_csv = ResolveProjectPath(s.base_dir, lv.Optional<std::string>("gauge", ""), path, "levels.gauge", true);
  s.gauge_std_m = lv.Optional<double>("std_m", 0.0);
  s.gauge_max_gap_s = lv.Optional<double>("max_gap_s", s.gauge_max_gap_s);
  s.gauge_tolerance_s = lv.Optional<double>("tolerance_s", s.gauge_tolerance_s);
  if (!(s.gauge_std_m >= 0)) ThrowInput("{}: levels.std_m = {} must be >= 0", path, s.gauge_std_m);
  if (!(s.gauge_max_gap_s > 0)) ThrowInput("{}: levels.max_gap_s = {} must be positive", path, s.gauge_max_gap_s);
  if (!(s.gauge_tolerance_s >= 0)) ThrowInput("{}: levels.tolerance_s = {} must be >= 0", path, s.gauge_tolerance_s);
  s.section = root.Optional<std::string>("section", "best");
  if (s.section != "best") {
    std::string names;
    bool found = false;
    for (const auto& l : ReadSectionLines(s.survey.sections)) {
      names += (names.empty() ? "" : ", ") + l.name;
      found = found || l.name == s.section;
    }
    if (!found)
      ThrowInput("{}: section = '{}' is not a section of {} (sections: {}; or best)", path, s.section,
                 s.survey.sections, names);
  }
  s.rating = root.Has("rating") ? YAML::Clone(doc["rating"]) : YAML::Node();
  {  // checked now, not when the first collect step reads it
    discharge::RatingOptions ro;
    ReadOptionsYaml(YamlReader(s.rating, path, "rating"), &ro);
    ro.Check();
  }

  if (!root.Has("videos") || !doc["videos"].IsSequence() || doc["videos"].size() == 0)
    ThrowInput("{}: videos must be a non-empty list of entries (file: or glob:)", path);
  const YAML::Node vs = doc["videos"];
  std::map<std::string, std::string> by_path, by_print;  // -> name
  std::map<std::string, int> stem_uses;
  for (size_t i = 0; i < vs.size(); ++i) {
    const std::string key = fmt::format("videos[{}]", i);
    const YamlReader e(vs[i], path, key);
    e.RejectUnknownKeys({"file", "glob", "name", "time", "level", "level_m", "level_std_m", "camera",
                         "gcp_observations", "pose", "moving", "method", "intrinsics"});
    if (e.Has("file") == e.Has("glob")) ThrowInput("{}: {} needs exactly one of file: and glob:", path, key);
    const ProjectVideo settings = ReadVideoSettings(e, path, key, s.base_dir);
    const bool is_glob = e.Has("glob");
    const TimeRule rule = ReadTimeRule(e, path, key, is_glob, s.base_dir);
    std::vector<std::string> files;
    if (is_glob) {
      const std::string pat = e.Required<std::string>("glob");
      files = Glob(fs::path(pat).is_absolute() ? pat : (fs::path(s.base_dir) / pat).string());
      if (files.empty()) LogWarning("{}: {}.glob = '{}' matches no file", path, key, pat);
    } else {
      files.push_back(ResolveProjectPath(s.base_dir, e.Required<std::string>("file"), path, key + ".file", true));
    }
    if (e.Has("name") && (is_glob || files.size() != 1)) ThrowInput("{}: {}.name is for a file: entry", path, key);
    // The level.
    std::string level_from = s.gauge_csv.empty() ? "" : "gauge";
    double level = 0, level_std = 0;
    if (e.Has("level_m")) {
      level_from = "given";
      level = e.Required<double>("level_m");
      level_std = e.Optional<double>("level_std_m", 0.01);
      if (!std::isfinite(level) || !(level_std > 0))
        ThrowInput("{}: {}: level_m = {} needs a finite value and level_std_m > 0 (got {})", path, key, level, level_std);
    }
    if (e.Has("level")) {
      const std::string l = e.Required<std::string>("level");
      if (l != "gauge" && l != "survey")
        ThrowInput("{}: {}.level = '{}' (expected gauge or survey; a known level goes in level_m)", path, key, l);
      if (e.Has("level_m")) ThrowInput("{}: {}: give level or level_m, not both", path, key);
      if (l == "gauge" && s.gauge_csv.empty()) ThrowInput("{}: {}.level = gauge but levels.gauge is not set", path, key);
      level_from = l;
    }
    if (level_from.empty())
      ThrowInput("{}: {} has no water level: set levels.gauge, or level: survey (survey-day videos), or level_m", path,
                 key);
    for (const auto& f : files) {
      StationVideo v;
      v.video = settings;
      v.video.file = f;
      v.entry = key;
      std::string stem = e.Optional<std::string>("name", fs::path(f).stem().string());
      const int use = ++stem_uses[stem];
      v.name = use == 1 ? stem : fmt::format("{}_{}", stem, use);
      v.video.name = v.name;
      v.level_from = level_from;
      v.level_m = level;
      v.level_std_m = level_std;
      if (by_path.count(f)) {
        v.problem = fmt::format("the same file as video '{}' (listed twice)", by_path[f]);
      } else {
        by_path[f] = v.name;
        const std::string print = Fingerprint(f);
        if (by_print.count(print))
          v.problem = fmt::format("a copy of video '{}' (same size and content)", by_print[print]);
        else
          by_print[print] = v.name;
      }
      if (v.problem.empty()) DateVideo(rule, s.base_dir, &v);
      s.videos.push_back(v);
    }
  }
  if (s.videos.empty()) ThrowInput("{}: the videos entries match no file", path);
  std::stable_sort(s.videos.begin(), s.videos.end(), [](const StationVideo& a, const StationVideo& b) {
    if (a.time_unix_s.has_value() != b.time_unix_s.has_value()) return a.time_unix_s.has_value();
    if (a.time_unix_s && *a.time_unix_s != *b.time_unix_s) return *a.time_unix_s < *b.time_unix_s;
    return a.name < b.name;
  });
  return s;
}

}  // namespace rivermetry
