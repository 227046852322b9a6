// Monte Carlo uncertainty against closed forms, bad input, readers and writers.
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "core/config.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "discharge/discharge.h"
#include "tests/discharge/discharge_test_util.h"
#include "tests/test_util.h"

namespace rivermetry::discharge {
namespace {

using testing::Line;
using testing::MakeProfile;
using testing::NoUncertainty;
using testing::Stations;
using testing::TracksAt;

SectionProfile Rectangle(const Line& line = Line()) {
  return MakeProfile({{0, 12.0}, {0, 10.0}, {4, 10.0}, {4, 12.0}}, line);
}

DischargeOptions OnlyMonteCarlo() {
  DischargeOptions o;
  o.station_count = 9;
  o.monte_carlo_draws = 4000;
  o.bed_std_m = 0;
  o.velocity_std_floor_mps = 0;
  o.velocity_scale_std = 0;
  o.fill_relative_std = 0;
  o.coefficient.standard_uncertainty = 0;
  return o;
}

// Q = alpha v B (W - z) in a rectangle: u(Q) = alpha v B u(W) exactly, normal, so the 95 % interval is
// Q +- 1.96 u(Q).
TEST(DischargeUncertainty, WaterLevelOnlyMatchesClosedForm) {
  const Line line;
  DischargeOptions o = OnlyMonteCarlo();
  const auto tracks = TracksAt(Stations(0, 4, 9), [](double) { return 0.5; }, line);
  const DischargeReport r = ComputeDischarge(Rectangle(line), tracks, {11.0, 0.02}, o);
  const double u = 0.85 * 0.5 * 4 * 0.02;
  EXPECT_NEAR(r.uncertainty.std_m3s, u, 0.04 * u);
  EXPECT_NEAR(r.uncertainty.p025_m3s, r.discharge_m3s - 1.96 * u, 0.1 * u);
  EXPECT_NEAR(r.uncertainty.p975_m3s, r.discharge_m3s + 1.96 * u, 0.1 * u);
  EXPECT_NEAR(r.uncertainty.std_water_level_m3s, r.uncertainty.std_m3s, 1e-12);
  EXPECT_LT(r.uncertainty.std_velocity_m3s, 1e-9);
  EXPECT_LT(r.uncertainty.std_bed_m3s, 1e-9);
}

// Each measured station's median has u = (t(0.975, n-1) / 1.96) 1.2533 sigma / sqrt(n); Q = alpha h sum w_i v_i, so
// u(Q) = alpha h sqrt(sum (w_i u_i)^2).
TEST(DischargeUncertainty, VelocityOnlyMatchesClosedForm) {
  const Line line;
  std::vector<SurfaceTrack> tracks;
  for (double s : Stations(0, 4, 9))
    for (double dv : {-0.1, -0.05, 0.0, 0.05, 0.1}) tracks.push_back({line.At(s, dv), (0.6 + dv) * line.Normal()});
  DischargeOptions o = OnlyMonteCarlo();
  const DischargeReport r = ComputeDischarge(Rectangle(line), tracks, {11.0, 0.0}, o);
  const double sigma = 1.4826 * 0.05, ui = 2.776 / 1.96 * 1.2533 * sigma / std::sqrt(5.0);
  double s2 = 0;
  for (const auto& st : r.stations) {
    EXPECT_NEAR(st.velocity_uncertainty_m_s, ui, 1e-12);
    s2 += std::pow(st.width_m * ui, 2);
  }
  const double u = 0.85 * 1.0 * std::sqrt(s2);
  EXPECT_NEAR(r.uncertainty.std_m3s, u, 0.04 * u);
  EXPECT_NEAR(r.uncertainty.mean_m3s, r.discharge_m3s, 0.1 * u);
}

TEST(DischargeUncertainty, CoefficientOnlyMatchesClosedFormAndBudgetAddsUp) {
  const Line line;
  DischargeOptions o = OnlyMonteCarlo();
  o.coefficient.standard_uncertainty = 0.04;
  const auto tracks = TracksAt(Stations(0, 4, 9), [](double) { return 0.5; }, line);
  const DischargeReport r = ComputeDischarge(Rectangle(line), tracks, {11.0, 0.0}, o);
  EXPECT_NEAR(r.uncertainty.std_m3s, 0.04 * 0.5 * 4, 0.04 * 0.08);
  EXPECT_NEAR(r.uncertainty.std_coefficient_m3s, r.uncertainty.std_m3s, 1e-12);
  // All sources: independent, so the total variance is close to the sum of the one-at-a-time variances.
  o.velocity_std_floor_mps = 0.02;
  o.velocity_scale_std = 0.02;
  o.bed_std_m = 0.02;
  const DischargeReport all = ComputeDischarge(Rectangle(line), tracks, {11.0, 0.01}, o);
  const auto& u = all.uncertainty;
  const double sum = std::sqrt(u.std_water_level_m3s * u.std_water_level_m3s + u.std_velocity_m3s * u.std_velocity_m3s +
                               u.std_coefficient_m3s * u.std_coefficient_m3s + u.std_bed_m3s * u.std_bed_m3s);
  EXPECT_NEAR(u.std_m3s, sum, 0.05 * sum);
  EXPECT_GT(u.std_bed_m3s, 0.0);
  EXPECT_GT(u.std_velocity_m3s, 0.0);
  EXPECT_NEAR(u.expanded_k2_m3s, 2 * u.std_m3s, 1e-12);
}

// A common velocity scale error: u(Q) = velocity_scale_std * Q.
TEST(DischargeUncertainty, VelocityScaleOnlyMatchesClosedForm) {
  const Line line;
  DischargeOptions o = OnlyMonteCarlo();
  o.velocity_scale_std = 0.03;
  const auto tracks = TracksAt(Stations(0, 4, 9), [](double s) { return 0.3 + 0.1 * s; }, line);
  const DischargeReport r = ComputeDischarge(Rectangle(line), tracks, {11.0, 0.0}, o);
  EXPECT_NEAR(r.uncertainty.std_m3s, 0.03 * r.discharge_m3s, 0.04 * 0.03 * r.discharge_m3s);
  EXPECT_NEAR(r.uncertainty.std_velocity_m3s, r.uncertainty.std_m3s, 1e-12);
}

TEST(DischargeUncertainty, SameSeedSameResult) {
  const Line line;
  DischargeOptions o;
  o.monte_carlo_draws = 500;
  const auto tracks = TracksAt(Stations(0, 4, 25), [](double s) { return 0.3 + 0.1 * s; }, line);
  const DischargeReport a = ComputeDischarge(Rectangle(line), tracks, {11.0, 0.01}, o);
  const DischargeReport b = ComputeDischarge(Rectangle(line), tracks, {11.0, 0.01}, o);
  EXPECT_EQ(a.uncertainty.std_m3s, b.uncertainty.std_m3s);
  o.seed = 2;
  const DischargeReport c = ComputeDischarge(Rectangle(line), tracks, {11.0, 0.01}, o);
  EXPECT_NE(a.uncertainty.std_m3s, c.uncertainty.std_m3s);
}

TEST(DischargeUncertainty, SlopingBanksMoveTheEdgesWithTheLevel) {
  // V channel: A(W) = (W - 10)^2 * 2 for half-width 2 (W - 10): Q ~ (W - 10)^2 for uniform velocity.
  const Line line;
  const SectionProfile vee = MakeProfile({{-2, 13.0}, {0, 12.0}, {4, 10.0}, {8, 12.0}, {10, 13.0}}, line);
  DischargeOptions o = NoUncertainty();
  o.station_count = 41;
  std::vector<double> s;
  for (int i = 0; i <= 80; ++i) s.push_back(-0.1 + 0.1025 * i);
  o.fill = FillMethod::kInterpolate;
  const DischargeReport r = ComputeDischarge(vee, TracksAt(s, [](double) { return 1.0; }, line), {12.0, 0.0}, o);
  for (const auto& sen : r.sensitivity) {
    // Edge verticals are re-placed on the new water edges; verticals inside keep their positions.
    const double exact = std::pow((2.0 + sen.delta_level_m) / 2.0, 2) - 1;
    EXPECT_NEAR(sen.relative_change, exact, 0.02 * std::abs(exact) + 1e-3) << sen.delta_level_m;
  }
}

// ---- bad input ----

TEST(DischargeBadInput, NoTracksNearTheSection) {
  const Line line;
  std::vector<SurfaceTrack> tracks = {{line.At(2.0, 5.0), line.Normal()}, {line.At(2.5, -4.0), line.Normal()}};
  try {
    ComputeDischarge(Rectangle(line), tracks, {11.0, 0.0}, NoUncertainty());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no track within 1 m"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("4.00 m"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ComputeDischarge(Rectangle(line), {}, {11.0, 0.0}, NoUncertainty()), InputError);
}

TEST(DischargeBadInput, TracksInAnotherCrs) {
  const Line line;  // UTM-like section
  // Tracks in geographic degrees or a local frame: ~5.6e6 m away.
  std::vector<SurfaceTrack> tracks;
  for (int i = 0; i < 20; ++i) tracks.push_back({{13.7 + 1e-5 * i, 51.05}, {0.3, 0.4}});
  try {
    ComputeDischarge(Rectangle(line), tracks, {11.0, 0.0}, NoUncertainty());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("coordinate reference system"), std::string::npos) << e.what();
  }
}

TEST(DischargeBadInput, DrySection) {
  const Line line;
  const auto tracks = TracksAt(Stations(0, 4, 9), [](double) { return 0.5; }, line);
  try {
    ComputeDischarge(Rectangle(line), tracks, {9.99, 0.0}, NoUncertainty());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no wetted part at water level 9.990"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ComputeDischarge(Rectangle(line), tracks, {10.0, 0.0}, NoUncertainty()), InputError);
}

TEST(DischargeBadInput, TooFewTracksEverywhere) {
  const Line line;
  std::vector<SurfaceTrack> tracks = {{line.At(2.0, 0.1), line.Normal()}};
  EXPECT_THROW(ComputeDischarge(Rectangle(line), tracks, {11.0, 0.0}, NoUncertainty()), InputError);
}

TEST(DischargeBadInput, BadOptionsAndLevels) {
  const Line line;
  const auto tracks = TracksAt(Stations(0, 4, 9), [](double) { return 0.5; }, line);
  DischargeOptions o = NoUncertainty();
  o.station_count = 2;
  EXPECT_THROW(ComputeDischarge(Rectangle(line), tracks, {11.0, 0.0}, o), InputError);
  o = NoUncertainty();
  o.monte_carlo_draws = 10;
  EXPECT_THROW(ComputeDischarge(Rectangle(line), tracks, {11.0, 0.0}, o), InputError);
  EXPECT_THROW(ComputeDischarge(Rectangle(line), tracks, {std::nan(""), 0.0}, NoUncertainty()), InputError);
  EXPECT_THROW(ComputeDischarge(Rectangle(line), tracks, {11.0, -0.1}, NoUncertainty()), InputError);
  EXPECT_THROW(ParseFillMethod("nearest"), InputError);
  EXPECT_THROW(ParseCoefficientModel("manning"), InputError);
  EXPECT_THROW(ParseIntegrationMethod("simpson"), InputError);
}

TEST(DischargeBadInput, BadProfiles) {
  EXPECT_THROW(SectionProfile::FromPoints("a", {{0, {0, 0, 1}}}, "p"), InputError);
  EXPECT_THROW(SectionProfile::FromPoints("a", {{1, {1, 0, 1}}, {0, {0, 0, 1}}}, "p"), InputError);
  EXPECT_THROW(SectionProfile::FromPoints("a", {{0, {0, 0, 1}}, {1, {0, 0, 1}}}, "p"), InputError);
  EXPECT_THROW(SectionProfile::FromPoints("a", {{0, {0, 0, 1}}, {1, {1, 0, std::nan("")}}}, "p"), InputError);
}

TEST(SectionProfileGeometry, ExtentMatchesIntervalsOnRandomProfiles) {
  std::srand(5);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<std::pair<double, double>> sz;
    double s = 0;
    for (int i = 0; i < 30; ++i) {
      if (std::rand() % 7 != 0) s += 0.1 + (std::rand() % 100) / 100.0;  // sometimes a vertical wall
      sz.push_back({s, 10.0 + (std::rand() % 1000) / 500.0});
    }
    const SectionProfile p = MakeProfile(sz);
    const double w = 10.5 + (std::rand() % 100) / 100.0;
    const auto iv = p.WettedIntervals(w);
    double l = 0, r = 0;
    ASSERT_EQ(p.WettedExtent(w, &l, &r), !iv.empty());
    if (iv.empty()) continue;
    EXPECT_DOUBLE_EQ(l, iv.front().first);
    EXPECT_DOUBLE_EQ(r, iv.back().second);
    double width = 0;
    for (const auto& [a, b] : iv) {
      width += b - a;
      EXPECT_LT(p.BedElevation(0.5 * (a + b)), w + 1e-9);
    }
    EXPECT_LE(width, r - l + 1e-12);
  }
}

// ---- readers and writers ----

TEST(DischargeIo, TracksCsvRoundTripAndAliases) {
  const std::string dir = rivermetry::testing::TempDir("discharge_tracks_io");
  std::vector<SurfaceTrack> t = {{{412000.5, 5654000.25}, {0.25, -0.5}}, {{412001.0, 5654001.0}, {1.0, 0.0}}};
  WriteTracksCsv(dir + "/t.csv", t);
  const auto back = ReadTracksCsv(dir + "/t.csv");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_NEAR(back[0].position_in_world.y(), 5654000.25, 1e-4);
  EXPECT_NEAR(back[0].velocity_m_s.y(), -0.5, 1e-6);
  WriteFileAtomic(dir + "/alias.csv", "# comment\nE,N,vE,vN,extra\n1,2,3,4,x\n");
  const auto a = ReadTracksCsv(dir + "/alias.csv");
  EXPECT_EQ(a[0].velocity_m_s.x(), 3.0);
  WriteFileAtomic(dir + "/bad.csv", "x,y,vx\n1,2,3\n");
  try {
    ReadTracksCsv(dir + "/bad.csv");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("north velocity"), std::string::npos) << e.what();
  }
  WriteFileAtomic(dir + "/nan.csv", "x,y,vx,vy\n1,2,3,abc\n");
  EXPECT_THROW(ReadTracksCsv(dir + "/nan.csv"), InputError);
  // velocities.csv of the velocimetry stage: rejected tracks (possibly with empty fields) are skipped.
  WriteFileAtomic(dir + "/vel.csv",
                  "track_id,X,Y,Z,vx_m_s,vy_m_s,status\n1,10,20,1,0.5,0.1,kept\n2,,,,,,steadiness\n3,11,21,1,0.4,0,kept\n");
  int skipped = -1;
  const auto v = ReadTracksCsv(dir + "/vel.csv", &skipped);
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(skipped, 1);
  EXPECT_EQ(v[1].position_in_world.x(), 11.0);
  WriteFileAtomic(dir + "/none.csv", "X,Y,vx_m_s,vy_m_s,status\n1,2,3,4,range\n");
  EXPECT_THROW(ReadTracksCsv(dir + "/none.csv"), InputError);
  WriteFileAtomic(dir + "/empty.csv", "x,y,vx,vy\n");
  EXPECT_THROW(ReadTracksCsv(dir + "/empty.csv"), InputError);
}

TEST(DischargeIo, ProfileCsvWithAndWithoutStations) {
  const std::string dir = rivermetry::testing::TempDir("discharge_profile_io");
  WriteFileAtomic(dir + "/p.csv", "station,X,Y,Z\n0,100,200,5\n3,103,204,4\n5,105,207,5\n");
  const SectionProfile p = ReadProfileCsv(dir + "/p.csv");
  EXPECT_EQ(p.points().size(), 3u);
  EXPECT_NEAR(p.BedElevation(1.5), 4.5, 1e-12);
  WriteFileAtomic(dir + "/q.csv", "X,Y,Z\n0,0,5\n3,4,4\n6,8,5\n");
  const SectionProfile q = ReadProfileCsv(dir + "/q.csv");
  EXPECT_NEAR(q.points()[1].station_m, 5.0, 1e-12);
  EXPECT_NEAR(q.max_station_m(), 10.0, 1e-12);
  EXPECT_NEAR(q.StationOf({3, 4}), 5.0, 1e-12);
  EXPECT_NEAR(q.OffsetOf({-4, 3}), 5.0, 1e-12);  // left of the line
  WriteFileAtomic(dir + "/m.csv", "section,X,Y,Z\nA,0,0,5\nA,1,0,4\nB,0,1,5\nB,2,1,3\nB,4,1,5\n");
  EXPECT_THROW(ReadProfileCsv(dir + "/m.csv"), InputError);
  EXPECT_EQ(ReadProfileCsv(dir + "/m.csv", "B").points().size(), 3u);
  EXPECT_THROW(ReadProfileCsv(dir + "/m.csv", "C"), InputError);
}

TEST(DischargeIo, OutputsAreWrittenAndConsistent) {
  const Line line;
  const SectionProfile vee = MakeProfile({{-1, 12.5}, {0, 12.0}, {4, 10.0}, {8, 12.0}, {9, 12.5}}, line, "XS1");
  DischargeOptions o;
  o.monte_carlo_draws = 200;
  const auto tracks = TracksAt(Stations(2, 6, 9), [](double) { return 0.5; }, line);
  const DischargeReport r = ComputeDischarge(vee, tracks, {12.0, 0.01}, o);
  const std::string dir = rivermetry::testing::TempDir("discharge_outputs") + "/out";
  WriteDischargeOutputs(r, vee, dir);
  const Json j = LoadJsonFile(dir + "/discharge.json");
  EXPECT_NEAR(j["discharge_m3s"].get<double>(), r.discharge_m3s, 1e-12);
  EXPECT_EQ(j["velocity_coefficient_model"], "constant");
  EXPECT_EQ(j["water_level_sensitivity"].size(), 6u);
  const CsvTable t = CsvTable::Read(dir + "/stations.csv");
  EXPECT_EQ(t.rows(), r.stations.size());
  double q = 0;
  int filled = 0;
  for (size_t i = 0; i < t.rows(); ++i) {
    q += t.Number(i, t.Column("discharge_m3s"));
    filled += t.Cell(i, t.Column("flag")) == "filled_depth_law";
  }
  EXPECT_NEAR(q, r.discharge_m3s, 1e-4);
  EXPECT_GT(filled, 0);
  const std::string svg = ReadFileToString(dir + "/discharge.svg");
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("filled"), std::string::npos);
  EXPECT_NE(svg.find("</svg>\n"), std::string::npos);
}

}  // namespace
}  // namespace rivermetry::discharge
