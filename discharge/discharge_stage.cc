#include "discharge/discharge_stage.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/options.h"
#include "core/water_level_file.h"

namespace rivermetry::discharge {

WaterLevel ReadWaterLevelJson(const std::string& path) {
  const WaterLevelFile file = ReadWaterLevelFile(path);
  if (!file.has_standard_uncertainty()) ThrowInput("{}: missing key 'standard_uncertainty_m'", path);
  return WaterLevel{file.water_level_m, file.standard_uncertainty_m};
}

DischargeOptions DischargeOptionsFromYaml(const YamlReader& y) {
  DischargeOptions o;
  ReadOptionsYaml(y, &o);
  o.Check();
  return o;
}

DischargeOptions DischargeOptionsFromJson(const Json& j, const std::string& what) {
  DischargeOptions o;
  OptionTable t;
  DescribeOptions(t.Root(), o);
  t.ReadJson(j, what);
  o.Check();
  return o;
}

DischargeReport RunDischargeStage(const DischargeStageInputs& in, const DischargeOptions& options,
                                  const std::string& out_dir) {
  options.Check();
  if (in.profile_csv.empty()) ThrowInput("discharge: no profile CSV given");
  if (in.tracks_csv.empty()) ThrowInput("discharge: no tracks CSV given");
  WaterLevel wl{std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  if (!in.water_level_json.empty()) wl = ReadWaterLevelJson(in.water_level_json);
  if (std::isfinite(in.water_level_m)) wl.level_m = in.water_level_m;
  if (std::isfinite(in.water_level_std_m)) wl.std_m = in.water_level_std_m;
  if (!std::isfinite(wl.level_m)) ThrowInput("discharge: no water level given (a value or the water-level JSON)");
  if (!std::isfinite(wl.std_m))
    ThrowInput("discharge: no standard uncertainty of the water level given (a value or the water-level JSON)");
  Timer timer;
  const SectionProfile profile = ReadProfileCsv(in.profile_csv, in.section_id);
  int skipped = 0;
  const std::vector<SurfaceTrack> tracks = ReadTracksCsv(in.tracks_csv, &skipped);
  LogInfo("discharge: section '{}' ({} profile points), {} tracks ({} rejected rows skipped), water level {:.3f} "
          "+- {:.3f} m",
          profile.id(), profile.points().size(), tracks.size(), skipped, wl.level_m, wl.std_m);
  const DischargeReport r = ComputeDischarge(profile, tracks, wl, options);
  WriteDischargeOutputs(r, profile, out_dir);
  Json eff;
  eff["inputs"] = {{"profile_csv", in.profile_csv},
                   {"section_id", in.section_id},
                   {"tracks_csv", in.tracks_csv},
                   {"water_level_json", in.water_level_json},
                   {"water_level_m", wl.level_m},
                   {"water_level_std_m", wl.std_m}};
  eff["discharge"] = options.ToJson();
  WriteEffectiveOptions(out_dir, "discharge", eff);
  LogInfo("discharge: Q = {:.4f} m^3/s, u(Q) = {:.4f} m^3/s, 95 % [{:.4f}, {:.4f}] ({:.2f} s)", r.discharge_m3s,
          r.uncertainty.std_m3s, r.uncertainty.p025_m3s, r.uncertainty.p975_m3s, timer.Seconds());
  for (const auto& w : r.warnings) LogWarning("discharge: {}", w);
  return r;
}

Json SectionsSummary::ToJson() const {
  Json j;
  Json arr = Json::array();
  for (size_t i = 0; i < sections.size(); ++i) {
    const DischargeReport& r = sections[i];
    arr.push_back({{"section_id", r.section_id},
                   {"folder", i < folders.size() ? folders[i] : r.section_id},
                   {"discharge_m3s", r.discharge_m3s},
                   {"standard_uncertainty_m3s", r.uncertainty.std_m3s},
                   {"interval_95_m3s", {r.uncertainty.p025_m3s, r.uncertainty.p975_m3s}},
                   {"wetted_area_m2", r.area_m2},
                   {"measured_share_of_discharge", r.measured_share},
                   {"warnings", r.warnings.size()}});
  }
  j["sections"] = arr;
  j["mean_discharge_m3s"] = mean_discharge_m3s;
  j["median_discharge_m3s"] = median_discharge_m3s;
  j["spread_std_m3s"] = spread_std_m3s;
  j["warnings"] = warnings;
  Json f = Json::array();
  for (const auto& [id, err] : failed) f.push_back({{"section_id", id}, {"error", err}});
  j["failed_sections"] = f;
  return j;
}

SectionsSummary RunDischargeStageSections(const std::vector<std::string>& profile_csvs,
                                          const DischargeStageInputs& common, const DischargeOptions& options,
                                          const std::string& out_dir, const std::vector<std::string>& names) {
  if (profile_csvs.empty()) ThrowInput("discharge: no profile CSV given");
  if (!names.empty() && names.size() != profile_csvs.size())
    ThrowInput("discharge: {} section names for {} profile CSVs", names.size(), profile_csvs.size());
  SectionsSummary sum;
  std::vector<std::string> seen;
  for (size_t c = 0; c < profile_csvs.size(); ++c) {
    const std::string& csv = profile_csvs[c];
    const std::vector<std::string> ids = ProfileCsvSectionIds(csv);
    for (const auto& id : ids) {
      DischargeStageInputs in = common;
      in.profile_csv = csv;
      in.section_id = id;
      const std::string name = !names.empty() && ids.size() == 1 ? names[c]
                               : id.empty()                      ? std::filesystem::path(csv).stem().string()
                                                                 : id;
      if (std::find(seen.begin(), seen.end(), name) != seen.end())
        ThrowInput("discharge: section id '{}' appears twice ({}); ids must be unique", name, csv);
      seen.push_back(name);
      try {
        sum.sections.push_back(RunDischargeStage(in, options, JoinPath(out_dir, name)));
        sum.folders.push_back(name);
      } catch (const InputError& e) {
        LogWarning("discharge: section '{}' skipped: {}", name, e.what());
        sum.failed.emplace_back(name, e.what());
      }
    }
  }
  if (sum.sections.empty())
    ThrowInput("discharge: every section failed ({} sections; first: {})", sum.failed.size(),
               sum.failed.front().second);
  std::vector<double> q;
  for (const auto& r : sum.sections) q.push_back(r.discharge_m3s);
  for (double x : q) sum.mean_discharge_m3s += x / q.size();
  std::vector<double> sorted = q;
  std::sort(sorted.begin(), sorted.end());
  const size_t m = sorted.size() / 2;
  sum.median_discharge_m3s = sorted.size() % 2 ? sorted[m] : 0.5 * (sorted[m - 1] + sorted[m]);
  if (q.size() > 1) {
    double v = 0;
    for (double x : q) v += (x - sum.mean_discharge_m3s) * (x - sum.mean_discharge_m3s);
    sum.spread_std_m3s = std::sqrt(v / (q.size() - 1));
  }
  for (const auto& r : sum.sections)
    if (q.size() > 2 && std::abs(r.discharge_m3s - sum.median_discharge_m3s) > 2 * r.uncertainty.std_m3s &&
        r.uncertainty.std_m3s > 0)
      sum.warnings.push_back(fmt::format("section '{}': Q = {:.4f} m^3/s is more than 2 u(Q) from the median of "
                                         "all sections ({:.4f} m^3/s)",
                                         r.section_id, r.discharge_m3s, sum.median_discharge_m3s));
  EnsureDirectory(out_dir);
  WriteJsonFile(JoinPath(out_dir, "discharge_summary.json"), sum.ToJson());
  std::vector<std::vector<std::string>> rows;
  for (const auto& r : sum.sections)
    rows.push_back({r.section_id, fmt::format("{:.5f}", r.discharge_m3s), fmt::format("{:.5f}", r.uncertainty.std_m3s),
                    fmt::format("{:.5f}", r.uncertainty.p025_m3s), fmt::format("{:.5f}", r.uncertainty.p975_m3s),
                    fmt::format("{:.4f}", r.area_m2), fmt::format("{:.4f}", r.measured_share),
                    std::to_string(r.warnings.size())});
  WriteCsv(JoinPath(out_dir, "discharge_summary.csv"),
           {"section", "discharge_m3s", "u_m3s", "p025_m3s", "p975_m3s", "area_m2", "measured_share", "warnings"},
           rows);
  for (const auto& w : sum.warnings) LogWarning("discharge: {}", w);
  return sum;
}

DischargeOptions ReadDischargeConfigFile(const std::string& path) {
  const YAML::Node root = LoadYamlFile(path);
  const YamlReader y(root, path);
  return DischargeOptionsFromYaml(y.Has("discharge") ? y.Child("discharge") : y);
}

bool HoldsSeveralSections(const std::vector<std::string>& profile_csvs, const std::string& section_id) {
  if (profile_csvs.empty()) ThrowInput("discharge: no section profile CSV given (--profile)");
  return section_id.empty() && (profile_csvs.size() > 1 || ProfileCsvSectionIds(profile_csvs.front()).size() > 1);
}

}  // namespace rivermetry::discharge
