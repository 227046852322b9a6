#include "discharge/discharge_stage.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/water_level_file.h"

namespace rivermetry::discharge {

WaterLevel ReadWaterLevelJson(const std::string& path) {
  const WaterLevelFile file = ReadWaterLevelFile(path);
  if (!file.has_standard_uncertainty()) ThrowInput("{}: missing key 'standard_uncertainty_m'", path);
  return WaterLevel{file.water_level_m, file.standard_uncertainty_m};
}

namespace {

template <typename Get>
DischargeOptions FromGetter(Get&& get) {
  DischargeOptions o;
  get("station_count", o.station_count);
  get("station_spacing_m", o.station_spacing_m);
  get("max_distance_to_section_m", o.max_distance_to_section_m);
  get("station_window_m", o.station_window_m);
  get("min_tracks_per_station", o.min_tracks_per_station);
  std::string fill = FillMethodName(o.fill), method = o.method == IntegrationMethod::kMidSection ? "mid" : "mean";
  get("fill", fill);
  o.fill = ParseFillMethod(fill);
  get("depth_law_exponent", o.depth_law_exponent);
  get("method", method);
  o.method = ParseIntegrationMethod(method);
  get("auto_orient", o.auto_orient);
  get("monte_carlo_draws", o.monte_carlo_draws);
  get("seed", o.seed);
  get("uncertainty_budget", o.uncertainty_budget);
  get("bed_std_m", o.bed_std_m);
  get("velocity_std_floor_mps", o.velocity_std_floor_mps);
  get("velocity_scale_std", o.velocity_scale_std);
  get("fill_relative_std", o.fill_relative_std);
  get("far_away_m", o.far_away_m);
  get("max_subsection_share", o.max_subsection_share);
  get("min_verticals", o.min_verticals);
  get("max_filled_share", o.max_filled_share);
  return o;
}

const std::vector<std::string> kKeys = {"station_count", "station_spacing_m", "max_distance_to_section_m",
                                        "station_window_m", "min_tracks_per_station", "fill", "depth_law_exponent",
                                        "coefficient", "method", "auto_orient", "monte_carlo_draws", "seed",
                                        "uncertainty_budget", "bed_std_m", "velocity_std_floor_mps", "velocity_scale_std",
                                        "fill_relative_std", "far_away_m", "max_subsection_share", "min_verticals",
                                        "max_filled_share"};
const std::vector<std::string> kCoefKeys = {"model", "constant", "power_law_exponent", "roughness_ks_m",
                                            "roughness_z0_m", "standard_uncertainty"};

}  // namespace

DischargeOptions DischargeOptionsFromYaml(const YamlReader& y) {
  y.RejectUnknownKeys(kKeys);
  DischargeOptions o = FromGetter([&](const std::string& k, auto& v) { v = y.Optional(k, v); });
  const YamlReader c = y.Child("coefficient");
  c.RejectUnknownKeys(kCoefKeys);
  o.coefficient.model = ParseCoefficientModel(c.Optional<std::string>("model", CoefficientModelName(o.coefficient.model)));
  o.coefficient.constant = c.Optional("constant", o.coefficient.constant);
  o.coefficient.power_law_exponent = c.Optional("power_law_exponent", o.coefficient.power_law_exponent);
  o.coefficient.roughness_ks_m = c.Optional("roughness_ks_m", o.coefficient.roughness_ks_m);
  o.coefficient.roughness_z0_m = c.Optional("roughness_z0_m", o.coefficient.roughness_z0_m);
  o.coefficient.standard_uncertainty = c.Optional("standard_uncertainty", o.coefficient.standard_uncertainty);
  o.Check();
  return o;
}

DischargeOptions DischargeOptionsFromJson(const Json& j, const std::string& what) {
  if (!j.is_object()) ThrowInput("{}: discharge options must be an object", what);
  for (const auto& [k, v] : j.items())
    if (std::find(kKeys.begin(), kKeys.end(), k) == kKeys.end()) ThrowInput("{}: unknown discharge option '{}'", what, k);
  auto get_from = [&](const Json& obj, const std::string& prefix) {
    return [&obj, prefix, what](const std::string& k, auto& v) {
      if (!obj.contains(k)) return;
      try {
        v = obj[k].get<std::decay_t<decltype(v)>>();
      } catch (const std::exception&) {
        ThrowInput("{}: option '{}{}' has the wrong type ({})", what, prefix, k, obj[k].dump());
      }
    };
  };
  DischargeOptions o = FromGetter(get_from(j, ""));
  if (j.contains("coefficient")) {
    const Json& c = j["coefficient"];
    if (!c.is_object()) ThrowInput("{}: option 'coefficient' must be an object", what);
    for (const auto& [k, v] : c.items())
      if (std::find(kCoefKeys.begin(), kCoefKeys.end(), k) == kCoefKeys.end())
        ThrowInput("{}: unknown discharge option 'coefficient.{}'", what, k);
    auto g = get_from(c, "coefficient.");
    std::string model = CoefficientModelName(o.coefficient.model);
    g("model", model);
    o.coefficient.model = ParseCoefficientModel(model);
    g("constant", o.coefficient.constant);
    g("power_law_exponent", o.coefficient.power_law_exponent);
    g("roughness_ks_m", o.coefficient.roughness_ks_m);
    g("roughness_z0_m", o.coefficient.roughness_z0_m);
    g("standard_uncertainty", o.coefficient.standard_uncertainty);
  }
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
  for (const auto& r : sections)
    arr.push_back({{"section_id", r.section_id},
                   {"discharge_m3s", r.discharge_m3s},
                   {"standard_uncertainty_m3s", r.uncertainty.std_m3s},
                   {"interval_95_m3s", {r.uncertainty.p025_m3s, r.uncertainty.p975_m3s}},
                   {"wetted_area_m2", r.area_m2},
                   {"measured_share_of_discharge", r.measured_share},
                   {"warnings", r.warnings.size()}});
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
                                          const std::string& out_dir) {
  if (profile_csvs.empty()) ThrowInput("discharge: no profile CSV given");
  SectionsSummary sum;
  std::vector<std::string> seen;
  for (const auto& csv : profile_csvs) {
    for (const auto& id : ProfileCsvSectionIds(csv)) {
      DischargeStageInputs in = common;
      in.profile_csv = csv;
      in.section_id = id;
      const std::string name = id.empty() ? std::filesystem::path(csv).stem().string() : id;
      if (std::find(seen.begin(), seen.end(), name) != seen.end())
        ThrowInput("discharge: section id '{}' appears twice ({}); ids must be unique", name, csv);
      seen.push_back(name);
      try {
        sum.sections.push_back(RunDischargeStage(in, options, JoinPath(out_dir, name)));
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

}  // namespace rivermetry::discharge
