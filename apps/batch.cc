#include "apps/batch.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>

#include "apps/pipeline.h"
#include "apps/station_smk.h"
#include "apps/report.h"
#include "apps/run_project.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/level_series.h"
#include "core/log.h"
#include "core/options.h"
#include "core/svg_plot.h"
#include "core/time_util.h"
#include "core/water_level_file.h"
#include "discharge/rating_stage.h"
#include "discharge/section_profile.h"
#include "sfm/process.h"

namespace fs = std::filesystem;

namespace rivermetry {
namespace {

constexpr const char* kSurveyStages[] = {"sfm", "water_level", "refraction", "surface", "sections"};

std::string VideoDir(const Station& s, const std::string& name) { return JoinPath(JoinPath(s.output_dir, "videos"), name); }
std::string SurveyDir(const Station& s) { return s.survey.output_dir; }

const StationVideo& FindVideo(const Station& s, const std::string& name) {
  for (const auto& v : s.videos)
    if (v.name == name) return v;
  std::string names;
  for (const auto& v : s.videos) names += (names.empty() ? "" : ", ") + v.name;
  ThrowInput("{}: no video named '{}' (videos: {})", s.file, name, names);
}

// The survey stages' keys and run ids: what a video's results depend on.
Json SurveyKey(const Station& s) {
  const std::string done = JoinPath(SurveyDir(s), "done.json");
  if (!FileExists(done))
    ThrowInput("{}: the survey has not completed ({} is missing): run `rivermetry batch {} --step survey` first",
               s.file, done, s.file);
  return LoadJsonFile(done).at("stages");
}

// Size and time of last change of a file: the cheap part of a video's key (hashing thousands of clips on every
// batch would cost more than it saves).
Json FileStamp(const std::string& path) {
  struct stat st {};
  if (path.empty() || ::stat(path.c_str(), &st) != 0) return Json();
  return {{"size", static_cast<int64_t>(st.st_size)},
          {"mtime_ns", static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec}};
}

// The level of a video: its value, standard uncertainty and where it came from; an empty reason when known.
struct VideoLevel {
  double level_m = 0, u_m = 0;
  std::string source, reason;
};

VideoLevel LevelOf(const Station& s, const StationVideo& v, const LevelSeries* gauge) {
  VideoLevel l;
  if (v.level_from == "given") {
    l.level_m = v.level_m;
    l.u_m = v.level_std_m;
    l.source = "given in the station file";
  } else if (v.level_from == "survey") {
    const WaterLevelFile w = ReadWaterLevelFile(JoinPath(JoinPath(SurveyDir(s), "water_level"), "water_level.json"));
    l.level_m = w.water_level_m;
    l.u_m = w.has_standard_uncertainty() ? w.standard_uncertainty_m : 0.01;
    l.source = "the survey's water level (" + (w.source.empty() ? std::string("water-line observations") : w.source) + ")";
  } else {
    if (!v.time_unix_s) {
      l.reason = "no time, so no gauge level";
      return l;
    }
    const InterpolatedLevel g = InterpolateLevel(*gauge, *v.time_unix_s, s.gauge_max_gap_s, s.gauge_tolerance_s);
    if (!g.ok) {
      l.reason = "no water level: " + g.reason;
      return l;
    }
    l.level_m = g.level_m;
    l.u_m = std::hypot(g.u_m, s.gauge_std_m);
    l.source = fmt::format("gauge {} at {}", fs::path(gauge->file).filename().string(), FormatIsoTime(*v.time_unix_s));
  }
  return l;
}

// What a video's result depends on: its key (see batch.h) and its level.
struct VideoPlan {
  VideoLevel level;
  Json key;
};

VideoPlan PlanVideo(const Station& s, const StationVideo& v, const LevelSeries* gauge, const Json& survey_key) {
  VideoPlan p;
  if (v.problem.empty()) p.level = LevelOf(s, v, gauge);
  p.key = {{"revision", kResultsRevision},
           {"video", FileStamp(v.video.file)},
           {"camera", FileStamp(v.video.camera)},
           {"gcp_observations", FileStamp(v.video.gcp_observations)},
           {"pose", FileStamp(v.video.pose)},
           {"method", v.video.method},
           {"intrinsics", v.video.intrinsics},
           {"moving", v.video.moving},
           {"problem", v.problem},
           {"level", {{"m", p.level.level_m}, {"u_m", p.level.u_m}, {"reason", p.level.reason}}},
           {"survey", survey_key},
           {"section", s.section},
           {"options",
            {{"ptv", YamlToJson(s.survey.ptv)},
             {"lspiv", YamlToJson(s.survey.lspiv)},
             {"stiv", YamlToJson(s.survey.stiv)},
             {"discharge", YamlToJson(s.survey.discharge)}}}};
  return p;
}

// Whether the done.json at `done` records this key (and, with retry_failed, an ok status); its content in *old.
bool RecordIsCurrent(const std::string& done, const Json& key, const BatchOptions& options, Json* old) {
  if (options.force || !FileExists(done)) return false;
  try {
    *old = LoadJsonFile(done);
  } catch (const InputError&) {
    return false;
  }
  return old->value("key", Json()) == key && (old->value("status", "") == "ok" || !options.retry_failed);
}

// The survey's section profiles (name -> profile CSV).
std::vector<std::pair<std::string, std::string>> SectionProfiles(const Station& s) {
  std::vector<std::pair<std::string, std::string>> out;
  const std::string dir = JoinPath(SurveyDir(s), "sections");
  const Json sj = LoadJsonFile(JoinPath(dir, "sections.json"));
  for (const auto& js : sj.value("sections", Json::array()))
    if (js.contains("profile_csv")) out.emplace_back(js.value("name", ""), JoinPath(dir, js["profile_csv"].get<std::string>()));
  return out;
}

// Whether the surveyed profile holds the level: wet somewhere, and not over either end (the section would need
// extrapolating beyond what was surveyed). "" when it does.
std::string LevelOutsideSection(const std::string& name, const std::string& csv, double level_m) {
  const discharge::SectionProfile p = discharge::ReadProfileCsv(csv);
  const auto& pts = p.points();
  if (level_m <= p.LowestBed())
    return fmt::format("section {}: level {:.3f} m is at or below its lowest bed point {:.3f} m (no flow there)", name,
                       level_m, p.LowestBed());
  const double left = pts.front().point_in_world.z(), right = pts.back().point_in_world.z();
  if (level_m >= std::min(left, right))
    return fmt::format("section {}: level {:.3f} m is above its surveyed {} end ({:.3f} m): the section would need "
                       "extrapolating",
                       name, level_m, left <= right ? "left" : "right", std::min(left, right));
  return "";
}

void LinkSurveyFolder(const std::string& video_dir, const std::string& survey_dir, const std::string& stage) {
  const fs::path link = fs::path(video_dir) / stage;
  std::error_code ec;
  if (fs::is_symlink(link, ec)) return;
  fs::create_directory_symlink(fs::path(survey_dir).lexically_relative(video_dir) / stage, link, ec);
  if (ec) LogWarning("{}: cannot link the survey's {} folder here ({}); the video's report lacks it", video_dir, stage,
                     ec.message());
}

Json FailedRecord(const StationVideo& v, const std::string& reason) {
  Json r = {{"name", v.name}, {"status", "failed"}, {"reason", reason}, {"file", v.video.file},
            {"method", v.video.method}};
  if (v.time_unix_s) r["time"] = FormatIsoTime(*v.time_unix_s);
  return r;
}

// Every video's outcome from its done.json (a missing one: not processed).
std::vector<VideoOutcome> ReadOutcomes(const Station& s) {
  std::vector<VideoOutcome> out;
  for (const auto& v : s.videos) {
    const std::string done = JoinPath(VideoDir(s, v.name), "done.json");
    VideoOutcome o;
    o.name = v.name;
    if (FileExists(done)) {
      o.record = LoadJsonFile(done);
      o.status = o.record.value("status", "failed");
      o.reason = o.record.value("reason", "");
    } else {
      o.status = "not processed";
      o.reason = "no done.json: the video step has not run (or was interrupted)";
      o.record = FailedRecord(v, o.reason);
      o.record["status"] = o.status;
    }
    out.push_back(o);
  }
  return out;
}

// The discharge of one video: the station's section, or the best measured one.
Json PickSection(const Station& s, const Json& discharge_summary, const std::vector<std::string>& overtopped,
                 std::string* reason) {
  const Json secs = discharge_summary.value("sections", Json::object());
  Json best;
  std::string best_name;
  for (const auto& [name, d] : secs.items()) {
    if (d.contains("error") || !d.contains("discharge_m3s")) continue;
    if (std::find(overtopped.begin(), overtopped.end(), name) != overtopped.end()) continue;
    if (s.section != "best") {
      if (name == s.section) {
        best = d;
        best_name = name;
      }
      continue;
    }
    if (best.is_null() ||
        d.value("measured_share_of_discharge", 0.0) > best.value("measured_share_of_discharge", 0.0)) {
      best = d;
      best_name = name;
    }
  }
  if (best.is_null()) {
    if (s.section != "best") {
      const Json err = secs.contains(s.section) ? secs[s.section].value("error", Json()) : Json();
      *reason = !err.is_null()
                    ? fmt::format("section {}: {}", s.section, err.is_string() ? err.get<std::string>() : err.dump())
                    : fmt::format("section {} gave no discharge (see discharge/)", s.section);
    } else {
      *reason = "no section gave a discharge (see discharge/)";
    }
    return Json();
  }
  best["section"] = best_name;
  return best;
}

}  // namespace

void RunSurveyStep(const Station& s, const BatchOptions& options) {
  ValidateProjectOptions(s.survey);
  EnsureDirectory(SurveyDir(s));
  const std::string done = JoinPath(SurveyDir(s), "done.json");
  Pipeline pipe(SurveyDir(s));
  const std::vector<ProfileLine> lines = ProjectSectionLines(s.survey);
  AddSurveyStages(pipe, s.survey, lines);
  PipelineRunOptions ro;
  ro.force = options.force;
  const std::vector<StageOutcome> outcomes = pipe.Run(ro);
  bool any_ran = false;
  for (const auto& o : outcomes) any_ran = any_ran || !o.skipped;
  if (!any_ran && FileExists(done)) return;  // unchanged: the marker stays as it is (its time too, for Snakemake)
  Json stages = Json::object();
  for (const char* name : kSurveyStages) {
    const Json m = LoadJsonFile(JoinPath(pipe.StageDir(name), "stage.json"));
    stages[name] = {{"key", m.value("key", "")}, {"run_id", m.value("run_id", "")}};
  }
  // Deterministic content (Snakemake reruns the videos when the marker's content changes, not its time).
  WriteJsonFile(done, {{"status", "ok"}, {"stages", stages}});
}

VideoOutcome RunVideoStep(const Station& s, const std::string& name, const BatchOptions& options) {
  const StationVideo& v = FindVideo(s, name);
  const Json survey_key = SurveyKey(s);
  const std::string dir = VideoDir(s, v.name), done = JoinPath(dir, "done.json");
  EnsureDirectory(dir);
  VideoOutcome out;
  out.name = v.name;
  auto finish = [&](Json record) {
    WriteJsonFile(done, record);
    out.record = record;
    out.status = record.value("status", "failed");
    out.reason = record.value("reason", "");
    if (out.status != "ok") LogWarning("video '{}': failed: {}", v.name, out.reason);
    return out;
  };
  // The level first: it is part of the key.
  std::unique_ptr<LevelSeries> gauge;
  if (v.level_from == "gauge" && v.problem.empty()) gauge = std::make_unique<LevelSeries>(ReadLevelSeries(s.gauge_csv));
  const VideoPlan plan = PlanVideo(s, v, gauge.get(), survey_key);
  const VideoLevel& level = plan.level;
  const Json& key = plan.key;
  Json old;
  if (RecordIsCurrent(done, key, options, &old)) {
    out.record = old;
    out.status = old.value("status", "failed");
    out.reason = old.value("reason", "");
    LogInfo("video '{}': unchanged ({}), skipped", v.name, out.status);
    return out;
  }
  // The video's folder is locked from here on, outside the try below: a second process on the same video (an
  // orphaned cluster job) is refused (ProcessingError, exit 2) without touching the first one's record.
  Pipeline pipe(dir);
  std::error_code ec;
  fs::remove(done, ec);  // no stale marker while it runs
  out.ran = true;
  Json record;
  if (!v.problem.empty()) record = FailedRecord(v, v.problem);
  else if (!level.reason.empty()) record = FailedRecord(v, level.reason);
  if (!record.is_null()) {
    record["key"] = key;
    return finish(record);
  }
  const Timer timer;
  try {
    // Sections the level overtops (or leaves dry) give no discharge.
    std::vector<std::string> outside, overtopped;
    const auto profiles = SectionProfiles(s);
    for (const auto& [sec, csv] : profiles) {
      const std::string why = LevelOutsideSection(sec, csv, level.level_m);
      if (!why.empty()) {
        outside.push_back(why);
        overtopped.push_back(sec);
      }
    }
    if (profiles.empty()) ThrowProcessing("the survey's sections stage produced no profile (see survey/sections)");
    if (overtopped.size() == profiles.size() ||
        (s.section != "best" && std::find(overtopped.begin(), overtopped.end(), s.section) != overtopped.end())) {
      std::string all;
      for (const auto& w : outside) all += (all.empty() ? "" : "; ") + w;
      record = FailedRecord(v, all);
    } else {
      Project p = s.survey;
      p.output_dir = dir;
      p.videos = {v.video};
      for (const char* st : {"sfm", "refraction", "surface", "sections"}) LinkSurveyFolder(dir, SurveyDir(s), st);
      const WaterLevelFile wl{level.level_m, level.u_m, level.source};
      pipe.AddStage({"water_level", {}, {}, WaterLevelFileToJson(wl), [wl](StageContext& ctx) {
                       WriteWaterLevelFile(JoinPath(ctx.dir, "water_level.json"), wl);
                       ctx.summary = WaterLevelFileToJson(wl);
                     }});
      const std::vector<ProfileLine> lines = ProjectSectionLines(p);
      ChainDirs dirs = ChainDirs::Of(pipe);
      dirs.surface = JoinPath(SurveyDir(s), "surface");
      dirs.sections = JoinPath(SurveyDir(s), "sections");
      dirs.survey_key = survey_key;
      AddVelocimetryStage(pipe, p, lines, dirs);
      AddDischargeStage(pipe, p, lines, dirs);
      PipelineRunOptions ro;
      ro.force = options.force;
      const std::vector<StageOutcome> stages = pipe.Run(ro);
      // The video's own report (the run report, with the survey's folders linked in).
      const Json summary = BuildRunSummary(p, stages);
      EnsureDirectory(JoinPath(dir, "report"));
      WriteJsonFile(JoinPath(dir, "report/summary.json"), summary);
      BuildRunReport(p, summary, dir).Write(JoinPath(dir, "report/report.html"));
      const Json dis = pipe.CompletedSummary("discharge");
      std::string why;
      const Json q = PickSection(s, dis, overtopped, &why);
      if (q.is_null()) {
        record = FailedRecord(v, why);
      } else {
        const Json vel = pipe.CompletedSummary("velocimetry").value("videos", Json::object()).value(v.name, Json());
        const Json u = q.value("uncertainty", Json::object());
        record = {{"name", v.name},
                  {"status", "ok"},
                  {"file", v.video.file},
                  {"time", v.time_unix_s ? Json(FormatIsoTime(*v.time_unix_s)) : Json()},
                  {"time_source", v.time_source},
                  {"level_m", level.level_m},
                  {"u_level_m", level.u_m},
                  {"level_source", level.source},
                  {"method", v.video.method},
                  {"section", q["section"]},
                  {"discharge_m3s", q.value("discharge_m3s", Json())},
                  {"u_discharge_m3s", u.value("standard_uncertainty_m3s", Json())},
                  {"interval_95_m3s", u.value("interval_95_m3s", Json())},
                  {"measured_share", q.value("measured_share_of_discharge", Json())},
                  {"vectors_used", q.value("tracks", Json::object()).value("used", Json())},
                  {"warnings", q.value("warnings", Json::array())},
                  {"sections_not_used", outside},
                  {"velocimetry", vel},
                  {"report", "report/report.html"}};
      }
    }
  } catch (const Interrupted&) {
    throw;  // Ctrl-C / a killed job: no record, the next batch resumes
  } catch (const InternalError&) {
    throw;  // a bug: stop and say so
  } catch (const std::exception& e) {
    record = FailedRecord(v, e.what());
  }
  LogInfo("video '{}': {} in {:.1f} s", v.name, record.value("status", ""), timer.Seconds());
  record["key"] = key;
  return finish(record);
}

namespace {

std::string Num(const Json& v, int prec = 3) {
  return v.is_number() ? fmt::format("{:.{}f}", v.get<double>(), prec) : std::string();
}

// The rating curve fitted to the gaugings (the ok videos), into <output_dir>/rating/; null with the reason in *note
// when it cannot be fitted (too few gaugings or stages). The prior of h0 comes from the station's section (with
// `section: best`, the section most videos used).
std::optional<discharge::RatingReport> FitStationRating(const Station& s, const std::vector<Json>& rows,
                                                        std::string* note) {
  std::vector<discharge::Gauging> g;
  std::map<std::string, int> section_uses;
  for (const auto& r : rows) {
    if (r.value("status", "") != "ok" || !(r.value("u_discharge_m3s", 0.0) > 0) || !(r.value("discharge_m3s", 0.0) > 0))
      continue;
    discharge::Gauging x;
    x.time = r.value("time", Json("")).is_string() ? r.value("time", "") : "";
    x.h_m = r["level_m"].get<double>();
    x.u_h_m = r.value("u_level_m", 0.0);
    x.q_m3s = r["discharge_m3s"].get<double>();
    x.u_q_m3s = r["u_discharge_m3s"].get<double>();
    x.source = r.value("name", "");
    g.push_back(x);
    ++section_uses[r.value("section", "")];
  }
  std::string section = s.section;
  if (section == "best") {
    int most = 0;
    for (const auto& [name, n] : section_uses)
      if (n > most) {
        most = n;
        section = name;
      }
  }
  std::unique_ptr<discharge::SectionProfile> profile;
  for (const auto& [name, csv] : SectionProfiles(s))
    if (name == section) profile = std::make_unique<discharge::SectionProfile>(discharge::ReadProfileCsv(csv));
  discharge::RatingOptions o;
  ReadOptionsYaml(YamlReader(s.rating, s.file, "rating"), &o);
  o.Check();
  try {
    discharge::RatingReport r = discharge::RunRatingStage(
        g, profile.get(), o, JoinPath(s.output_dir, "rating"),
        {{"gaugings", "the station's videos with a discharge (timeseries.csv)"}, {"h0_prior_section", profile ? section : ""}});
    *note = fmt::format("Rating curve: {} control{} ({}), fitted to {} of {} gaugings over {:.3f}–{:.3f} m{}.",
                        r.controls, r.controls > 1 ? "s" : "", r.controls_choice, r.gaugings_used, r.gaugings_total,
                        r.h_min_m, r.h_max_m,
                        profile ? fmt::format("; prior of h0 from section {}", section) : std::string());
    return r;
  } catch (const InputError& e) {
    *note = fmt::format("No rating curve from {} gaugings: {}", g.size(), e.what());
  } catch (const Interrupted&) {
    throw;
  } catch (const InternalError&) {
    throw;
  } catch (const ProcessingError& e) {
    *note = fmt::format("No rating curve: {}", e.what());
  }
  return std::nullopt;
}

// Q against time (hours from the first video), with the 95 % intervals and the failed videos marked on the axis.
// With a rating curve and a gauge, the curve applied to the gauge's levels too (dashed beyond the gauged range).
void HydrographSvg(const Station& s, const std::vector<Json>& rows, double t0,
                   const std::optional<discharge::RatingReport>& rating, const std::string& path) {
  SvgPlot plot("Discharge at the station", fmt::format("time (h from {})", FormatIsoTime(t0)), "Q (m³/s)");
  if (rating && !s.gauge_csv.empty()) {
    const LevelSeries g = ReadLevelSeries(s.gauge_csv);
    std::vector<double> t, q;
    bool inside_prev = true, legend_in = false, legend_out = false;
    auto flush = [&](bool inside) {
      if (t.size() > 1) {
        bool& shown = inside ? legend_in : legend_out;
        plot.AddLine(t, q, inside ? "#2ca02c" : "#98df8a", 1.5,
                     shown ? "" : (inside ? "curve at the gauge" : "curve, extrapolated"), !inside);
        shown = true;
      }
      t.clear();
      q.clear();
    };
    for (const auto& x : g.samples) {
      const bool inside = x.level_m >= rating->h_min_m && x.level_m <= rating->h_max_m;
      if (inside != inside_prev && !t.empty()) {
        const double tl = t.back(), ql = q.back();
        flush(inside_prev);
        t.push_back(tl);
        q.push_back(ql);
      }
      inside_prev = inside;
      t.push_back((x.time_unix_s - t0) / 3600.0);
      q.push_back(rating->DischargeAt(x.level_m));
    }
    flush(inside_prev);
  }
  std::vector<double> t, q, tf, zf;
  for (const auto& r : rows) {
    if (!r.contains("time") || !r["time"].is_string()) continue;
    const double h = (ParseIsoTime(r["time"].get<std::string>()).value_or(t0) - t0) / 3600.0;
    if (r.value("status", "") != "ok") {
      tf.push_back(h);
      zf.push_back(0);
      continue;
    }
    t.push_back(h);
    q.push_back(r["discharge_m3s"].get<double>());
    const Json iv = r.value("interval_95_m3s", Json());
    if (iv.is_array() && iv.size() == 2)
      plot.AddLine({h, h}, {iv[0].get<double>(), iv[1].get<double>()}, "#1f77b4", 1.0);
  }
  if (!t.empty()) {
    std::vector<size_t> order(t.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return t[a] < t[b]; });
    std::vector<double> ts, qs;
    for (size_t i : order) {
      ts.push_back(t[i]);
      qs.push_back(q[i]);
    }
    plot.AddPoints(ts, qs, "#1f77b4", 3.5, "Q per video, 95 %");
  }
  if (!tf.empty()) plot.AddPoints(tf, zf, "#d62728", 4.0, "failed video");
  plot.Save(path, 1000, 450);
}

// The gauge's levels against time with the levels the videos were given.
void LevelsSvg(const Station& s, const std::vector<Json>& rows, double t0, const std::string& path) {
  SvgPlot plot("Water level at the station", fmt::format("time (h from {})", FormatIsoTime(t0)), "level (m)");
  if (!s.gauge_csv.empty()) {
    const LevelSeries g = ReadLevelSeries(s.gauge_csv);
    std::vector<double> t, h;
    for (const auto& x : g.samples) {
      t.push_back((x.time_unix_s - t0) / 3600.0);
      h.push_back(x.level_m);
    }
    plot.AddLine(t, h, "#7f7f7f", 1.0, "gauge " + fs::path(s.gauge_csv).filename().string());
  }
  std::vector<double> t, h;
  for (const auto& r : rows)
    if (r.value("status", "") == "ok" && r.contains("time") && r["time"].is_string()) {
      t.push_back((ParseIsoTime(r["time"].get<std::string>()).value_or(t0) - t0) / 3600.0);
      h.push_back(r["level_m"].get<double>());
    }
  plot.AddPoints(t, h, "#1f77b4", 3.5, "level of each video");
  plot.Save(path, 1000, 350);
}

}  // namespace

BatchResult RunCollectStep(const Station& s) {
  BatchResult res;
  const std::string report_dir = JoinPath(s.output_dir, "report");
  EnsureDirectory(report_dir);
  OutputFolderLock lock(report_dir);
  std::vector<Json> rows;
  res.videos = ReadOutcomes(s);
  for (const auto& o : res.videos) {
    (o.status == "ok" ? res.ok : res.failed)++;
    rows.push_back(o.record);
  }
  // Gaugings for the rating curve: every ok video with a positive Q and u(Q).
  std::string rating_note;
  const std::optional<discharge::RatingReport> rating = FitStationRating(s, rows, &rating_note);
  if (rating) res.rating = rating->ToJson();
  std::map<std::string, const discharge::GaugingResidual*> in_rating;  // video -> its gauging in the fit
  if (rating)
    for (const auto& x : rating->gaugings) in_rating[x.gauging.source] = &x;
  // The time series.
  res.timeseries_csv = JoinPath(s.output_dir, "timeseries.csv");
  std::vector<std::vector<std::string>> ts;
  for (const auto& r : rows) {
    const Json iv = r.value("interval_95_m3s", Json());
    std::string flags;
    for (const auto& w : r.value("warnings", Json::array())) flags += (flags.empty() ? "" : " | ") + w.get<std::string>();
    for (const auto& w : r.value("sections_not_used", Json::array()))
      flags += (flags.empty() ? "" : " | ") + w.get<std::string>();
    ts.push_back({r.value("time", Json("")).is_string() ? r.value("time", "") : "", r.value("name", ""),
                  r.value("status", ""), Num(r.value("level_m", Json()), 4), Num(r.value("u_level_m", Json()), 4),
                  r.value("level_source", ""), Num(r.value("discharge_m3s", Json()), 4),
                  Num(r.value("u_discharge_m3s", Json()), 4), iv.is_array() ? Num(iv[0], 4) : "",
                  iv.is_array() ? Num(iv[1], 4) : "", r.value("method", ""), r.value("section", Json("")).is_string() ? r.value("section", "") : "",
                  Num(r.value("vectors_used", Json()), 0), Num(r.value("measured_share", Json()), 3), flags,
                  r.value("reason", "")});
    const auto it = in_rating.find(r.value("name", ""));
    ts.back().push_back(it == in_rating.end() ? "" : it->second->status);
    ts.back().push_back(it == in_rating.end() ? "" : Num(Json(it->second->standardised), 2));
    ts.back().push_back(rating && r.value("level_m", Json()).is_number()
                            ? Num(Json(rating->DischargeAt(r["level_m"].get<double>())), 4)
                            : "");
  }
  WriteCsv(res.timeseries_csv,
           {"time", "video", "status", "level_m", "u_level_m", "level_source", "Q_m3s", "u_Q_m3s", "Q_p025_m3s",
            "Q_p975_m3s", "method", "section", "vectors_used", "measured_share", "flags", "reason", "rating",
            "rating_standardised_residual", "Q_rating_m3s"},
           ts);
  // Pictures and the report.
  double t0 = 0;
  for (const auto& v : s.videos)
    if (v.time_unix_s) {
      t0 = *v.time_unix_s;
      break;
    }
  const std::string hydro = JoinPath(report_dir, "hydrograph.svg");
  HydrographSvg(s, rows, t0, rating, hydro);
  const std::string levels_svg = JoinPath(report_dir, "levels.svg");
  LevelsSvg(s, rows, t0, levels_svg);
  Report rep;
  rep.title = "Station report: " + s.name;
  rep.subtitle = fmt::format("rivermetry {} · station {} · CRS {}", RIVERMETRY_VERSION, s.file,
                             s.crs.empty() ? "unknown" : s.crs);
  ReportSection sum;
  sum.title = "Summary";
  sum.paragraphs.push_back(fmt::format("{} videos: {} with a discharge, {} failed or not processed. Time series: "
                                       "timeseries.csv (its column `rating` says how each gauging entered the curve).",
                                       s.videos.size(), res.ok, res.failed));
  sum.paragraphs.push_back(rating_note);
  sum.figures.push_back({hydro, "Discharge per video with its 95 % interval; failed videos in red on the time axis"});
  sum.figures.push_back({levels_svg, "Water level: the gauge series and the level each video was given"});
  rep.sections.push_back(sum);
  if (rating) {
    ReportSection rs;
    rs.title = "Rating curve";
    rs.paragraphs.push_back(rating_note);
    ReportTable pt{"Parameters (posterior: mode, median, standard deviation, 95 % interval, R-hat)",
                   {"parameter", "mode", "median", "std", "95 % interval", "R-hat"},
                   {}};
    for (const auto& x : rating->parameters)
      pt.rows.push_back({x.name, fmt::format("{:.4g}", x.map), fmt::format("{:.4g}", x.median),
                         fmt::format("{:.3g}", x.std), fmt::format("{:.4g} – {:.4g}", x.p025, x.p975),
                         fmt::format("{:.3f}", x.rhat)});
    rs.tables.push_back(pt);
    ReportTable gt{"Gaugings (one per video with a discharge)",
                   {"video", "time", "h (m)", "Q (m³/s)", "u(Q)", "Q of the curve", "standardised residual", "status"},
                   {}};
    for (const auto& x : rating->gaugings)
      gt.rows.push_back({x.gauging.source, x.gauging.time, fmt::format("{:.3f}", x.gauging.h_m),
                         fmt::format("{:.4f}", x.gauging.q_m3s), fmt::format("{:.4f}", x.gauging.u_q_m3s),
                         fmt::format("{:.4f}", x.q_fit_m3s), fmt::format("{:+.2f}", x.standardised),
                         x.status + (x.reason.empty() ? "" : ": " + x.reason)});
    rs.tables.push_back(gt);
    for (const auto& w : rating->warnings) rs.paragraphs.push_back("Warning: " + w);
    rs.figures.push_back({JoinPath(s.output_dir, "rating/rating.svg"),
                          "Rating curve with its 95 % band, the gaugings with their 95 % intervals, the gauged range"});
    rep.sections.push_back(rs);
  }
  ReportSection tab, notes;
  notes.title = "Warnings and failures";
  tab.title = "Videos";
  ReportTable t{"One row per video (its warnings, or why it failed, in the next section; its own report is linked below)",
                {"time", "video", "status", "level (m)", "Q (m³/s)", "95 % interval", "section", "vectors",
                 "measured share", "warnings"},
                {}};
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    const auto& row = ts[i];
    const Json share = r.value("measured_share", Json());
    const size_t warnings = r.value("warnings", Json::array()).size() + r.value("sections_not_used", Json::array()).size();
    t.rows.push_back({row[0], row[1], row[2], row[3], row[6], row[8].empty() ? "" : row[8] + " – " + row[9], row[11],
                      row[12],
                      share.is_number() ? fmt::format("{:.0f} %", 100 * share.get<double>()) : std::string(),
                      warnings > 0 ? std::to_string(warnings) : std::string()});
    // A failed video's reason, and an ok video's warnings, in full in the next section.
    if (r.value("status", "") != "ok")
      notes.paragraphs.push_back(fmt::format("{} ({}): {}: {}", row[1], row[0], row[2], row[15]));
    else if (!row[14].empty())
      notes.paragraphs.push_back(fmt::format("{} ({}): {}", row[1], row[0], row[14]));
    if (r.value("status", "") == "ok")
      tab.links.emplace_back(fmt::format("{} ({}): its report", r.value("name", ""), row[0]),
                             fs::path(JoinPath(VideoDir(s, r.value("name", "")), "report/report.html"))
                                 .lexically_relative(report_dir)
                                 .string());
  }
  tab.tables.push_back(t);
  rep.sections.push_back(tab);
  if (!notes.paragraphs.empty()) rep.sections.push_back(notes);
  res.report_html = JoinPath(report_dir, "station.html");
  rep.Write(res.report_html);
  LogInfo("station '{}': {} videos, {} with a discharge, {} failed; {}", s.name, s.videos.size(), res.ok, res.failed,
          res.report_html);
  return res;
}

BatchResult RunBatch(const Station& s, const BatchOptions& options) {
  EnsureDirectory(s.output_dir);
  RunSurveyStep(s, options);
  int ran = 0;
  for (size_t i = 0; i < s.videos.size(); ++i) {
    LogInfo("video {}/{}: '{}'", i + 1, s.videos.size(), s.videos[i].name);
    ran += RunVideoStep(s, s.videos[i].name, options).ran ? 1 : 0;
  }
  BatchResult r = RunCollectStep(s);
  r.ran = ran;
  return r;
}


BatchResult RunSnakemakeEngine(const Station& s, const BatchOptions& options, const SnakemakeEngineOptions& engine) {
  EnsureDirectory(s.output_dir);
  // One batch per output folder: Snakemake's own lock left by a killed run is then surely stale (--unlock below).
  OutputFolderLock lock(s.output_dir);
  const std::string dir = JoinPath(s.output_dir, "snakemake");
  EnsureDirectory(dir);
  const std::string snakefile = JoinPath(dir, "station.smk");
  if (!FileExists(snakefile) || ReadFileToString(snakefile) != kStationSnakefile) WriteFileAtomic(snakefile, kStationSnakefile);
  std::error_code ec;
  const std::string self = engine.executable.empty() ? fs::read_symlink("/proc/self/exe", ec).string() : engine.executable;
  if (self.empty()) ThrowProcessing("batch: cannot find this program's path (/proc/self/exe) for the Snakemake jobs");
  // Snakemake sees only whether a video's done.json exists: remove the markers whose inputs, settings, level or
  // options changed since (and, with --retry-failed, the failed ones), so that exactly those run again.
  if (FileExists(JoinPath(SurveyDir(s), "done.json"))) {
    const Json survey_key = SurveyKey(s);
    std::unique_ptr<LevelSeries> gauge;
    if (!s.gauge_csv.empty()) gauge = std::make_unique<LevelSeries>(ReadLevelSeries(s.gauge_csv));
    int stale = 0;
    for (const auto& v : s.videos) {
      const std::string done = JoinPath(VideoDir(s, v.name), "done.json");
      Json old;
      if (FileExists(done) && !RecordIsCurrent(done, PlanVideo(s, v, gauge.get(), survey_key).key, options, &old)) {
        fs::remove(done, ec);
        ++stale;
      }
    }
    if (stale > 0) LogInfo("batch: {} videos changed since their last run (or failed, with --retry-failed): run again", stale);
  }
  std::vector<std::string> base = {"snakemake", "--snakefile", snakefile, "--directory", s.output_dir, "--config",
                                   "station=" + fs::absolute(s.file).string(), "rivermetry=" + self,
                                   "output_dir=" + s.output_dir};
  if (options.force) base.push_back("step_args=--force");
  std::vector<std::string> run = {"--keep-going", "--rerun-incomplete", "--rerun-triggers", "input", "--printshellcmds"};
  if (options.force) run.push_back("--forceall");
  if (!engine.profile.empty()) {
    run.insert(run.end(), {"--profile", fs::absolute(engine.profile).string()});
    if (engine.jobs > 0) run.insert(run.end(), {"--jobs", std::to_string(engine.jobs)});
  } else {
    run.insert(run.end(), {"--cores", std::to_string(engine.cores)});
  }
  ProcessOptions po;
  po.timeout_s = 30 * 86400.0;
  po.stdout_path = JoinPath(dir, "snakemake.log");
  po.stderr_path = po.stdout_path;
  std::vector<std::string> unlock = base;
  unlock.push_back("--unlock");
  ProcessOptions quiet = po;
  quiet.stdout_path = quiet.stderr_path = JoinPath(dir, "unlock.log");
  RunProcess(unlock, quiet);
  std::vector<std::string> argv = base;
  argv.insert(argv.end(), run.begin(), run.end());
  LogInfo("batch: {} (log {})", FormatCommandLine(argv), po.stdout_path);
  Progress progress("snakemake: videos done", static_cast<int64_t>(s.videos.size()), "videos");
  po.on_poll = [&](double) {
    int done = 0;
    for (const auto& v : s.videos) done += FileExists(JoinPath(VideoDir(s, v.name), "done.json")) ? 1 : 0;
    progress.Update(done);
    CheckInterrupt();
  };
  const ProcessResult pr = RunProcess(argv, po);
  progress.Finish();
  if (!pr.ok()) {
    // Some job could not run (a crash, the cluster): the report lists what is missing, then the error says so.
    const BatchResult partial = RunCollectStep(s);
    CheckProcessResult("batch --engine snakemake", argv, pr, po.stdout_path);
    return partial;
  }
  BatchResult r;
  r.videos = ReadOutcomes(s);
  for (const auto& o : r.videos) (o.status == "ok" ? r.ok : r.failed)++;
  r.timeseries_csv = JoinPath(s.output_dir, "timeseries.csv");
  r.report_html = JoinPath(JoinPath(s.output_dir, "report"), "station.html");
  return r;
}

}  // namespace rivermetry
