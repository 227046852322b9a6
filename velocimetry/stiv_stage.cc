#include "velocimetry/stiv_stage.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/log.h"
#include "core/profile.h"
#include "core/stats.h"

namespace rivermetry {
namespace {

bool GivesLines(const StivOptions& o) {
  return !o.lines_csv.empty() || !o.section_profile_csv.empty() || !o.section_line.empty();
}

// Median and deciles of the kept lines' speeds (summary.json `speed_m_s`; absent without a kept line).
Json SpeedSummary(const StivResult& r) {
  std::vector<double> v;
  for (const auto& l : r.lines)
    if (l.status == "kept" && std::isfinite(l.speed_m_s)) v.push_back(l.speed_m_s);
  if (v.empty()) return Json();
  return {{"median", Median(v)}, {"p10", Quantile(v, 0.1)}, {"p90", Quantile(v, 0.9)}, {"count", v.size()}};
}

// The section line to lay stations on: the wetted part of the profile (first to last point whose bed is below
// the water level), or the given line.
std::vector<double> SectionLineOf(const StivSection& s, double water_level_m) {
  if (s.profile_csv.empty()) {
    if (s.line.size() != 4)
      ThrowInput("stiv: section '{}' has neither a profile nor a line x0,y0,x1,y1 ({} numbers)", s.name, s.line.size());
    return s.line;
  }
  const ProfileTable table = ReadProfileTable(s.profile_csv);
  const ProfileTableSection& sec = table.Select("");
  int first = -1, last = -1;
  for (size_t i = 0; i < sec.points.size(); ++i)
    if (sec.points[i].point_in_world.z() < water_level_m) {
      if (first < 0) first = int(i);
      last = int(i);
    }
  if (first < 0 || first == last)
    ThrowInput("{}: section '{}': {} point(s) of its profile lie below the water level {:.3f} m: no wetted part to "
               "lay STIV stations on",
               s.profile_csv, s.name, first < 0 ? 0 : 1, water_level_m);
  const Eigen::Vector3d& a = sec.points[first].point_in_world;
  const Eigen::Vector3d& b = sec.points[last].point_in_world;
  return {a.x(), a.y(), b.x(), b.y()};
}

}  // namespace

void StivStageOptions::Check() const {
  stiv.Check();
  frames.Check();
  mask.Check();
  resection.Check();
  coregistration.Check();
}

StivStageResult RunStivStage(const PtvStageInputs& in, const StivStageOptions& options, const std::string& out_dir) {
  StivStageOptions effective = options;  // every option of the stage as it runs (options.json)
  effective.frames.path = in.video;
  effective.coregister = effective.coregister || in.moving_camera;
  effective.Check();
  const std::vector<StivLine> lines = PlaceStivLines(effective.stiv);
  const ResolvedVideoInputs resolved =
      ResolveVideoInputs("stiv", in, effective.frames.first_frame, effective.mask, effective.resection);

  const StivResult result = RunStiv(resolved.inputs, lines, effective.stiv, effective.frames, effective.coregister,
                                    effective.coregistration);
  Json extra = resolved.summary_extra;
  const Json speed = SpeedSummary(result);
  if (!speed.is_null()) extra["speed_m_s"] = speed;
  WriteResolvedInputs(out_dir, resolved);
  WriteStivOutputs(out_dir, OptionsToJson(effective), result, resolved.crs, extra);
  RequireStivVelocities(result.report);

  StivStageResult r;
  r.report = result.report;
  r.summary = result.report.ToJson();
  r.summary["extra"] = resolved.summary_extra;
  if (!speed.is_null()) r.summary["speed_m_s"] = speed;
  return r;
}

StivStageResult RunStivStageOnSections(const PtvStageInputs& in, const StivStageOptions& options,
                                       const std::vector<StivSection>& sections, const std::string& out_dir) {
  StivStageOptions effective = options;
  effective.frames.path = in.video;
  effective.coregister = effective.coregister || in.moving_camera;
  effective.Check();
  if (GivesLines(effective.stiv))
    ThrowInput("stiv: the options give search lines (lines_csv, section_profile_csv or section_line) and sections "
               "were given too: use one or the other");
  if (sections.empty()) ThrowInput("stiv: no section to lay the search lines on");
  const std::string label = in.label.empty() ? in.video : in.label;
  const ResolvedVideoInputs resolved =
      ResolveVideoInputs("stiv", in, effective.frames.first_frame, effective.mask, effective.resection);

  StivResult merged;
  Json used = Json::array(), skipped = Json::object();
  std::string reasons;
  int next_id = 1;
  for (const StivSection& s : sections) {
    StivOptions o = effective.stiv;
    StivResult r;
    try {
      o.section_line = SectionLineOf(s, resolved.water_level_m);
      r = RunStiv(resolved.inputs, PlaceStivLines(o), o, effective.frames, effective.coregister,
                  effective.coregistration);
    } catch (const InputError& e) {
      LogWarning("stiv[{}]: section '{}' skipped: {}", label, s.name, e.what());
      skipped[s.name] = e.what();
      reasons += fmt::format("\n  section '{}': {}", s.name, e.what());
      continue;
    }
    const int first_id = next_id;
    for (StivLineResult& l : r.lines) {
      l.line.id = next_id++;
      merged.lines.push_back(std::move(l));
    }
    used.push_back({{"name", s.name}, {"section_line", o.section_line}, {"first_line_id", first_id},
                    {"last_line_id", next_id - 1}});
    StivReport& m = merged.report;
    if (merged.first_frame.empty()) {
      merged.first_frame = r.first_frame;
      merged.search_mask = r.search_mask;
      m.frames = r.report.frames;
      m.coregistration = r.report.coregistration;
      m.frames_per_second = r.report.frames_per_second;
    }
    m.lines += r.report.lines;
    m.kept += r.report.kept;
    for (const auto& [k, v] : r.report.status_counts) m.status_counts[k] += v;
    m.seconds_total += r.report.seconds_total;
    m.seconds_sampling += r.report.seconds_sampling;
    m.seconds_coregistration += r.report.seconds_coregistration;
    m.seconds_orientation += r.report.seconds_orientation;
  }
  if (used.empty())
    ThrowInput("stiv: video '{}': none of the {} section(s) tried lies in the video's view (the STIV search lines "
               "must lie in the image and the water mask):{}",
               label, sections.size(), reasons);
  if (!skipped.empty())
    LogWarning("stiv[{}]: search lines on {} of {} sections ({} skipped: outside the view)", label, used.size(),
               sections.size(), skipped.size());
  else
    LogInfo("stiv[{}]: search lines on all {} sections", label, sections.size());

  Json extra = resolved.summary_extra;
  const Json sections_json = {{"tried", sections.size()}, {"used", used}, {"skipped", skipped}};
  extra["sections"] = sections_json;
  const Json speed = SpeedSummary(merged);
  if (!speed.is_null()) extra["speed_m_s"] = speed;
  WriteResolvedInputs(out_dir, resolved);
  WriteStivOutputs(out_dir, OptionsToJson(effective), merged, resolved.crs, extra);
  RequireStivVelocities(merged.report);

  StivStageResult out;
  out.report = merged.report;
  out.summary = merged.report.ToJson();
  out.summary["extra"] = resolved.summary_extra;
  out.summary["sections"] = sections_json;
  if (!speed.is_null()) out.summary["speed_m_s"] = speed;
  return out;
}

}  // namespace rivermetry
