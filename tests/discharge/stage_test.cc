// The discharge stage: files in, files out, options from YAML/JSON, water-level JSON, bathymetry profiles.
#include <cmath>

#include <gtest/gtest.h>

#include "bathymetry/section.h"
#include "core/config.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "discharge/bathymetry_profile.h"
#include "discharge/discharge_stage.h"
#include "simulation/scene.h"
#include "testing/discharge_synthetic.h"
#include "tests/test_util.h"

namespace rivermetry::discharge {
namespace {

// A V channel along a rotated line, with tracks from u_s = 0.9 d^(2/3) pointing against the line normal.
void WriteInputs(const std::string& dir) {
  const Eigen::Vector2d o(412000.0, 5654000.0), d(std::cos(0.4), std::sin(0.4)), n(-d.y(), d.x());
  auto bed = [](double s) { return 100.0 + std::min(1.2, std::abs(s - 5.0) / 5.0 * 1.2); };
  std::vector<std::vector<std::string>> rows;
  for (int i = 0; i <= 120; ++i) {
    const double s = -1 + 0.1 * i;
    const Eigen::Vector2d p = o + s * d;
    rows.push_back({fmt::format("{:.3f}", s), fmt::format("{:.4f}", p.x()), fmt::format("{:.4f}", p.y()),
                    fmt::format("{:.4f}", bed(s))});
  }
  WriteCsv(dir + "/profile.csv", {"station_m", "x", "y", "z"}, rows);
  rows.clear();
  for (int i = 0; i < 400; ++i) {
    const double s = 1.0 + 8.0 * (i % 100) / 99.0, off = -0.4 + 0.8 * (i / 100) / 3.0;
    const double v = 0.9 * std::pow(101.0 - bed(s), 2.0 / 3.0);
    const Eigen::Vector2d p = o + s * d + off * n, vel = -v * n;
    rows.push_back({std::to_string(i), fmt::format("{:.4f}", p.x()), fmt::format("{:.4f}", p.y()), "101.0",
                    fmt::format("{:.6f}", vel.x()), fmt::format("{:.6f}", vel.y())});
  }
  WriteCsv(dir + "/velocities.csv", {"track_id", "X", "Y", "Z", "vx_m_s", "vy_m_s"}, rows);
  WriteFileAtomic(dir + "/water_level.json", "{\"water_level_m\": 101.0, \"standard_uncertainty_m\": 0.01}");
}

TEST(DischargeStage, FilesInFilesOut) {
  const std::string dir = rivermetry::testing::TempDir("discharge_stage");
  WriteInputs(dir);
  DischargeStageInputs in;
  in.profile_csv = dir + "/profile.csv";
  in.tracks_csv = dir + "/velocities.csv";
  in.water_level_json = dir + "/water_level.json";
  DischargeOptions o;
  o.monte_carlo_draws = 300;
  o.uncertainty_budget = false;
  const DischargeReport r = RunDischargeStage(in, o, dir + "/out");
  // V channel of half-width 4.1667 m and depth 1 m: A = 4.1667 m^2. Q close to alpha * int 0.9 d^(5/3) db
  // = 0.85 * 0.9 * 2 * 4.1667 * 3/8 = 2.3906 (the closed form of the V, the mid-section sum is within 1 %).
  EXPECT_NEAR(r.area_m2, 25.0 / 6.0, 0.01);
  EXPECT_NEAR(r.discharge_m3s, 0.85 * 0.9 * 2 * 25.0 / 6.0 * 3.0 / 8.0, 0.01 * 2.39);
  EXPECT_TRUE(r.normal_flipped);
  EXPECT_EQ(r.section_id, "profile");
  EXPECT_DOUBLE_EQ(r.water_level.std_m, 0.01);
  for (const char* f : {"discharge.json", "stations.csv", "discharge.svg", "options.json"})
    EXPECT_TRUE(FileExists(dir + "/out/" + f)) << f;
  const Json opts = LoadJsonFile(dir + "/out/options.json");
  EXPECT_EQ(opts["options"]["discharge"]["monte_carlo_draws"], 300);
  // Overrides of the water level; a missing level is an error.
  in.water_level_m = 100.9;
  in.water_level_std_m = 0.0;
  EXPECT_NEAR(RunDischargeStage(in, o, dir + "/out2").water_level.level_m, 100.9, 1e-12);
  in = DischargeStageInputs{};
  in.profile_csv = dir + "/profile.csv";
  in.tracks_csv = dir + "/velocities.csv";
  EXPECT_THROW(RunDischargeStage(in, o, dir + "/out3"), InputError);
}

TEST(DischargeStage, WaterLevelJsonErrors) {
  const std::string dir = rivermetry::testing::TempDir("discharge_wl_json");
  WriteFileAtomic(dir + "/a.json", "{\"water_level_m\": 100.2}");
  EXPECT_THROW(ReadWaterLevelJson(dir + "/a.json"), InputError);
  WriteFileAtomic(dir + "/b.json", "{\"water_level_m\": \"high\", \"std_m\": 0.01}");
  EXPECT_THROW(ReadWaterLevelJson(dir + "/b.json"), InputError);
  WriteFileAtomic(dir + "/c.json", "{\"water_level_m\": 100.2, \"water_level_std_m\": 0.02}");
  EXPECT_NEAR(ReadWaterLevelJson(dir + "/c.json").std_m, 0.02, 1e-15);
}

TEST(DischargeStage, OptionsFromYamlAndJson) {
  const YAML::Node n = YAML::Load(
      "station_count: 30\nfill: interpolate\nmethod: mean\ncoefficient:\n  model: power\n  power_law_exponent: 0.2\n");
  const DischargeOptions o = DischargeOptionsFromYaml(YamlReader(n, "p.yaml"));
  EXPECT_EQ(o.station_count, 30);
  EXPECT_EQ(o.fill, FillMethod::kInterpolate);
  EXPECT_EQ(o.method, IntegrationMethod::kMeanSection);
  EXPECT_EQ(o.coefficient.model, CoefficientModel::kPowerLaw);
  EXPECT_DOUBLE_EQ(o.coefficient.power_law_exponent, 0.2);
  EXPECT_THROW(DischargeOptionsFromYaml(YamlReader(YAML::Load("stations: 3\n"), "p.yaml")), InputError);
  EXPECT_THROW(DischargeOptionsFromYaml(YamlReader(YAML::Load("coefficient:\n  constant: 1.5\n"), "p.yaml")),
               InputError);
  // JSON round trip of the effective options.
  DischargeOptions d;
  d.station_spacing_m = 0.4;
  d.coefficient.model = CoefficientModel::kLogLaw;
  d.seed = 99;
  const DischargeOptions back = DischargeOptionsFromJson(d.ToJson(), "opts");
  EXPECT_EQ(back.ToJson().dump(), d.ToJson().dump());
  EXPECT_THROW(DischargeOptionsFromJson(Json{{"station_count", "many"}}, "opts"), InputError);
  EXPECT_THROW(DischargeOptionsFromJson(Json{{"nope", 1}}, "opts"), InputError);
}

TEST(DischargeStage, BathymetryProfileConversion) {
  Profile p;
  p.line.name = "XS7";
  for (int i = 0; i <= 10; ++i) p.points.push_back({double(i), Eigen::Vector3d(10.0 + i, 20.0, 5.0 + std::abs(i - 5) * 0.2)});
  const SectionProfile s = FromBathymetryProfile(p, 5.5);
  EXPECT_EQ(s.id(), "XS7");
  EXPECT_EQ(s.points().size(), 11u);
  EXPECT_NEAR(s.BedElevation(2.5), 5.5, 1e-12);
  EXPECT_NEAR(s.StationOf({13.0, 25.0}), 3.0, 1e-12);
  // A gap on dry ground is fine; a gap in the water is an error.
  p.gaps.push_back({0.0, 1.0});
  EXPECT_NO_THROW(FromBathymetryProfile(p, 5.5));
  p.gaps = {{4.0, 6.0}};
  EXPECT_THROW(FromBathymetryProfile(p, 5.5), InputError);
}

// All truth sections of the virtual river through files: one multi-section profile CSV, one tracks CSV.
TEST(DischargeStage, VirtualRiverSectionsThroughFiles) {
  const std::string dir = rivermetry::testing::TempDir("discharge_stage_sections");
  const VirtualRiver river(SceneOptions{});
  std::vector<std::vector<std::string>> prows;
  std::vector<SurfaceTrack> tracks;
  int k = 0;
  for (const SectionLine& line : river.TruthSections()) {
    for (const auto& smp : river.SampleSection(line, 0.05))
      prows.push_back({line.id, fmt::format("{:.4f}", smp.point_in_world.x()),
                       fmt::format("{:.4f}", smp.point_in_world.y()), fmt::format("{:.4f}", smp.point_in_world.z())});
    SyntheticTrackOptions to;
    to.seed = 500 + k++;
    const auto t = SampleSyntheticTracks(river, line, to);
    tracks.insert(tracks.end(), t.begin(), t.end());
  }
  WriteCsv(dir + "/profiles.csv", {"section", "X", "Y", "Z"}, prows);
  WriteTracksCsv(dir + "/tracks.csv", tracks);
  DischargeStageInputs in;
  in.tracks_csv = dir + "/tracks.csv";
  in.water_level_m = river.WaterLevel();
  in.water_level_std_m = 0.01;
  DischargeOptions o;
  o.coefficient.constant = river.VelocityCoefficient();
  o.monte_carlo_draws = 500;
  o.uncertainty_budget = false;
  const SectionsSummary s = RunDischargeStageSections({dir + "/profiles.csv"}, in, o, dir + "/out");
  ASSERT_EQ(s.sections.size(), 5u);
  for (const auto& r : s.sections) {
    EXPECT_NEAR(r.discharge_m3s, river.Discharge(), 0.03 * river.Discharge()) << r.section_id;
    EXPECT_TRUE(FileExists(dir + "/out/" + r.section_id + "/discharge.json")) << r.section_id;
  }
  EXPECT_NEAR(s.mean_discharge_m3s, river.Discharge(), 0.02 * river.Discharge());
  EXPECT_LT(s.spread_std_m3s, 0.03 * river.Discharge());
  const Json j = LoadJsonFile(dir + "/out/discharge_summary.json");
  EXPECT_EQ(j["sections"].size(), 5u);
  EXPECT_EQ(CsvTable::Read(dir + "/out/discharge_summary.csv").rows(), 5u);
  // Tracks of XS1 only: the other sections are skipped and listed; no track at all is an error.
  std::vector<SurfaceTrack> xs1 = SampleSyntheticTracks(river, river.TruthSections()[0], {});
  WriteTracksCsv(dir + "/xs1.csv", xs1);
  in.tracks_csv = dir + "/xs1.csv";
  const SectionsSummary one = RunDischargeStageSections({dir + "/profiles.csv"}, in, o, dir + "/out1");
  ASSERT_EQ(one.sections.size(), 1u);
  EXPECT_EQ(one.failed.size(), 4u);
  EXPECT_EQ(LoadJsonFile(dir + "/out1/discharge_summary.json")["failed_sections"].size(), 4u);
  WriteTracksCsv(dir + "/far.csv", {{{0.0, 0.0}, {1.0, 0.0}}});
  in.tracks_csv = dir + "/far.csv";
  EXPECT_THROW(RunDischargeStageSections({dir + "/profiles.csv"}, in, o, dir + "/out2"), InputError);
}

// Real surveyed section (Ngwerere, EPSG:32735) at the water level of its camera configuration (z_0 = 1182.2 m):
// with a uniform 1 m/s normal velocity and alpha = 1, Q equals the wetted area by a hand trapezoid integration of
// the same points (clipped at the water level) within 0.5 %.
TEST(DischargeStage, NgwerereSurveyedSection) {
  RM_REQUIRE_SHARED_DATA("ngwerere");
  const std::string csv = shared_data_dir + "/ngwerere/ngwerere_cross_section.csv";
  const SectionProfile p = ReadProfileCsv(csv);
  const double w = 1182.2;
  const CsvTable t = CsvTable::Read(csv);
  std::vector<Eigen::Vector3d> pts;
  for (size_t r = 0; r < t.rows(); ++r) pts.push_back({t.Number(r, 0), t.Number(r, 1), t.Number(r, 2)});
  const Eigen::Vector2d u = (pts.back().head<2>() - pts.front().head<2>()).normalized();
  double area = 0;
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    const double s0 = (pts[i].head<2>() - pts.front().head<2>()).dot(u);
    const double s1 = (pts[i + 1].head<2>() - pts.front().head<2>()).dot(u);
    const double d0 = w - pts[i].z(), d1 = w - pts[i + 1].z();
    if (d0 >= 0 && d1 >= 0) area += 0.5 * (d0 + d1) * (s1 - s0);
    else if (d0 > 0) area += 0.5 * d0 * (s1 - s0) * d0 / (d0 - d1);
    else if (d1 > 0) area += 0.5 * d1 * (s1 - s0) * d1 / (d1 - d0);
  }
  ASSERT_GT(area, 0.1);
  std::vector<SurfaceTrack> tracks;
  const Eigen::Vector2d nrm = p.normal_in_world();
  for (int i = 0; i <= 4000; ++i) {
    const double s = p.min_station_m() + (p.max_station_m() - p.min_station_m()) * i / 4000.0;
    tracks.push_back({p.PointAtStation(s) + 0.05 * nrm, nrm});
  }
  DischargeOptions o;
  o.station_spacing_m = 0.005;
  o.station_window_m = 0.004;
  o.min_tracks_per_station = 1;
  o.coefficient.constant = 1.0;
  o.monte_carlo_draws = 0;
  const DischargeReport r = ComputeDischarge(p, tracks, {w, 0.01}, o);
  EXPECT_EQ(r.measured_stations, static_cast<int>(r.stations.size()));
  EXPECT_NEAR(r.discharge_m3s, area, 0.005 * area);
  EXPECT_NEAR(r.area_m2, area, 0.005 * area);
  std::printf("  ngwerere: wetted area %.4f m2 (hand %.4f), top width %.3f m, Q(1 m/s) %.4f m3/s\n", r.area_m2, area,
              r.top_width_m, r.discharge_m3s);
}

}  // namespace
}  // namespace rivermetry::discharge
