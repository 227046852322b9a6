// Filled-station logic and velocity-coefficient models against closed forms.
#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"
#include "discharge/discharge.h"
#include "tests/discharge/discharge_test_util.h"

namespace rivermetry::discharge {
namespace {

using testing::Line;
using testing::MakeProfile;
using testing::NoUncertainty;
using testing::Stations;
using testing::TracksAt;

// V channel 0..8 m, thalweg depth 2 m at station 4 (water 12.0), 17 verticals (0.5 m spacing).
SectionProfile Vee(const Line& line = Line()) {
  return MakeProfile({{-1, 12.5}, {0, 12.0}, {4, 10.0}, {8, 12.0}, {9, 12.5}}, line);
}
double VeeDepth(double s) { return s <= 4 ? s / 2 : (8 - s) / 2; }

TEST(FillStations, DepthLawReproducesTheLawExactly) {
  const Line line;
  const double k = 0.7;
  // Tracks only at stations 3.0 .. 5.0 (velocity = k d^(2/3)); everything else must be filled by the law.
  std::vector<double> meas = {3.0, 3.5, 4.0, 4.5, 5.0};
  DischargeOptions o = NoUncertainty();
  o.station_count = 17;
  const auto v = [&](double s) { return k * std::pow(VeeDepth(s), 2.0 / 3.0); };
  const DischargeReport r = ComputeDischarge(Vee(line), TracksAt(meas, v, line), {12.0, 0.0}, o);
  ASSERT_EQ(r.stations.size(), 17u);
  int filled = 0;
  for (const auto& st : r.stations) {
    EXPECT_NEAR(st.surface_velocity_m_s, v(st.station_m), 1e-12) << st.station_m;
    const bool is_meas = st.station_m > 2.9 && st.station_m < 5.1;
    EXPECT_EQ(st.flag == StationFlag::kMeasured, is_meas) << st.station_m;
    if (!is_meas) {
      EXPECT_EQ(st.flag, StationFlag::kDepthLaw);
      ++filled;
    }
  }
  EXPECT_EQ(r.measured_stations, 5);
  EXPECT_EQ(r.filled_stations, filled - 2);  // the two dry edge verticals are not counted as filled
  // Mid-section Q of k d^(5/3) on 17 verticals, summed by hand.
  double q = 0;
  for (const auto& st : r.stations) q += 0.85 * v(st.station_m) * VeeDepth(st.station_m) * st.width_m;
  EXPECT_NEAR(r.discharge_m3s, q, 1e-12);
}

TEST(FillStations, DepthLawInterpolatesTheScaleBetweenMeasuredStations) {
  const Line line;
  // Measured at 1.0 (k = 0.5) and 3.0 (k = 0.9) only; station 2.0 gets k = 0.7; stations < 1 get 0.5.
  std::vector<SurfaceTrack> tracks;
  for (auto [s, k] : {std::pair<double, double>{1.0, 0.5}, {3.0, 0.9}}) {
    const auto t = TracksAt({s}, [&](double x) { return k * std::pow(VeeDepth(x), 2.0 / 3.0); }, line);
    tracks.insert(tracks.end(), t.begin(), t.end());
  }
  DischargeOptions o = NoUncertainty();
  o.station_count = 17;
  const DischargeReport r = ComputeDischarge(Vee(line), tracks, {12.0, 0.0}, o);
  EXPECT_NEAR(r.stations[4].surface_velocity_m_s, 0.7 * std::pow(1.0, 2.0 / 3.0), 1e-12);   // station 2.0
  EXPECT_NEAR(r.stations[3].surface_velocity_m_s, 0.6 * std::pow(0.75, 2.0 / 3.0), 1e-12);  // station 1.5
  EXPECT_NEAR(r.stations[1].surface_velocity_m_s, 0.5 * std::pow(0.25, 2.0 / 3.0), 1e-12);  // station 0.5
  EXPECT_NEAR(r.stations[12].surface_velocity_m_s, 0.9 * std::pow(VeeDepth(6.0), 2.0 / 3.0), 1e-12);
  EXPECT_GT(r.warnings.size(), 0u);  // most of Q is at filled stations
}

TEST(FillStations, InterpolationIsLinearAndGoesToZeroAtTheEdges) {
  const Line line;
  // Measured at 2.0 (0.4 m/s) and 6.0 (0.8 m/s).
  std::vector<SurfaceTrack> tracks = TracksAt({2.0}, [](double) { return 0.4; }, line);
  const auto t2 = TracksAt({6.0}, [](double) { return 0.8; }, line);
  tracks.insert(tracks.end(), t2.begin(), t2.end());
  DischargeOptions o = NoUncertainty();
  o.station_count = 17;
  o.fill = FillMethod::kInterpolate;
  const DischargeReport r = ComputeDischarge(Vee(line), tracks, {12.0, 0.0}, o);
  for (const auto& st : r.stations) {
    const double s = st.station_m;
    double want;
    if (s < 2.0) want = 0.4 * s / 2.0;
    else if (s <= 6.0) want = 0.4 + 0.1 * (s - 2.0);
    else want = 0.8 * (8.0 - s) / 2.0;
    EXPECT_NEAR(st.surface_velocity_m_s, want, 1e-12) << s;
    if (std::abs(s - 2.0) > 1e-9 && std::abs(s - 6.0) > 1e-9) {
      EXPECT_EQ(st.flag, StationFlag::kInterpolated) << s;
    }
  }
}

TEST(FillStations, ZeroAtBanksKeepsInteriorInterpolation) {
  const Line line;
  std::vector<SurfaceTrack> tracks = TracksAt({2.0}, [](double) { return 0.4; }, line);
  const auto t2 = TracksAt({6.0}, [](double) { return 0.8; }, line);
  tracks.insert(tracks.end(), t2.begin(), t2.end());
  DischargeOptions o = NoUncertainty();
  o.station_count = 17;
  o.fill = FillMethod::kZeroAtBanks;
  const DischargeReport r = ComputeDischarge(Vee(line), tracks, {12.0, 0.0}, o);
  for (const auto& st : r.stations) {
    const double s = st.station_m;
    if (s < 1.99 || s > 6.01) {
      EXPECT_EQ(st.surface_velocity_m_s, 0.0) << s;
      EXPECT_EQ(st.flag, StationFlag::kZeroAtBank) << s;
    } else {
      EXPECT_NEAR(st.surface_velocity_m_s, 0.4 + 0.1 * (s - 2.0), 1e-12) << s;
    }
  }
}

TEST(FillStations, TooFewTracksMakeAStationUnmeasured) {
  const Line line;
  auto tracks = TracksAt(Stations(0, 8, 17), [](double) { return 0.5; }, line);
  tracks.resize(tracks.size() - 2);  // the last station (8.0) keeps 2 tracks < 3
  DischargeOptions o = NoUncertainty();
  o.station_count = 17;
  const DischargeReport r = ComputeDischarge(Vee(line), tracks, {12.0, 0.0}, o);
  EXPECT_EQ(r.stations.back().track_count, 2);
  EXPECT_NE(r.stations.back().flag, StationFlag::kMeasured);
  EXPECT_EQ(r.stations[15].flag, StationFlag::kMeasured);
}

// Independent numerical integration of a velocity profile u(z)/u(h) over the depth (Simpson, fine).
double NumericRatio(const std::function<double(double)>& u, double h, double z_lo) {
  const int n = 200000;
  const double dz = (h - z_lo) / n;
  double s = u(z_lo) + u(h);
  for (int i = 1; i < n; ++i) s += (i % 2 ? 4 : 2) * u(z_lo + i * dz);
  return s * dz / 3 / h / u(h);
}

TEST(VelocityCoefficient, PowerLawClosedForm) {
  EXPECT_NEAR(PowerLawCoefficient(1.0 / 7.0), 7.0 / 8.0, 1e-15);
  EXPECT_NEAR(PowerLawCoefficient(1.0 / 6.0), 6.0 / 7.0, 1e-15);
  for (double e : {1.0 / 10, 1.0 / 7, 1.0 / 6, 1.0 / 3}) {
    const double h = 1.3;
    EXPECT_NEAR(PowerLawCoefficient(e), NumericRatio([&](double z) { return std::pow(z / h, e); }, h, 0.0), 2e-4);
  }
}

TEST(VelocityCoefficient, LogLawClosedFormMatchesNumericalIntegration) {
  for (double ks : {0.01, 0.05, 0.2}) {
    const double z0 = ks / 30;
    for (double h : {0.1, 0.5, 1.0, 3.0}) {
      const double num = NumericRatio([&](double z) { return std::log(z / z0); }, h, z0);
      EXPECT_NEAR(LogLawCoefficient(h, z0), num, 1e-9) << ks << " " << h;
    }
  }
  EXPECT_EQ(LogLawCoefficient(0.001, 0.002), 0.0);
  EXPECT_LT(LogLawCoefficient(0.2, 0.05 / 30), LogLawCoefficient(2.0, 0.05 / 30));  // deeper -> larger alpha
}

TEST(VelocityCoefficient, PerVerticalModelsEnterTheDischarge) {
  const Line line;
  const SectionProfile rect = MakeProfile({{0, 12.0}, {0, 10.0}, {4, 10.0}, {4, 12.0}}, line);
  const auto tracks = TracksAt(Stations(0, 4, 9), [](double) { return 0.5; }, line);
  DischargeOptions o = NoUncertainty();
  o.station_count = 9;
  o.coefficient.model = CoefficientModel::kLogLaw;
  o.coefficient.roughness_ks_m = 0.06;
  const DischargeReport lg = ComputeDischarge(rect, tracks, {11.5, 0.0}, o);
  const double z0 = 0.002, h = 1.5;
  const double alpha = 1 - (1 - z0 / h) / std::log(h / z0);
  EXPECT_NEAR(lg.discharge_m3s, alpha * 0.5 * h * 4, 1e-9);
  EXPECT_NEAR(lg.stations[3].coefficient, alpha, 1e-12);
  o.coefficient.model = CoefficientModel::kPowerLaw;
  o.coefficient.power_law_exponent = 1.0 / 6.0;
  const DischargeReport pw = ComputeDischarge(rect, tracks, {11.5, 0.0}, o);
  EXPECT_NEAR(pw.discharge_m3s, 6.0 / 7.0 * 0.5 * h * 4, 1e-9);
}

TEST(VelocityCoefficient, LogLawVariesAcrossTheVee) {
  const Line line;
  DischargeOptions o = NoUncertainty();
  o.station_count = 17;
  o.coefficient.model = CoefficientModel::kLogLaw;
  const DischargeReport r =
      ComputeDischarge(Vee(line), TracksAt(Stations(0, 8, 17), [](double) { return 1.0; }, line), {12.0, 0.0}, o);
  for (const auto& st : r.stations)
    EXPECT_NEAR(st.coefficient, LogLawCoefficient(st.depth_m, 0.05 / 30), 1e-12);
  EXPECT_GT(r.stations[8].coefficient, r.stations[2].coefficient);
  // z0 given directly overrides ks.
  o.coefficient.roughness_z0_m = 0.004;
  const DischargeReport z =
      ComputeDischarge(Vee(line), TracksAt(Stations(0, 8, 17), [](double) { return 1.0; }, line), {12.0, 0.0}, o);
  EXPECT_NEAR(z.stations[8].coefficient, LogLawCoefficient(2.0, 0.004), 1e-12);
}

TEST(VelocityCoefficient, OutOfRangeConstantIsAnInputError) {
  const Line line;
  const SectionProfile rect = MakeProfile({{0, 12.0}, {0, 10.0}, {4, 10.0}, {4, 12.0}}, line);
  const auto tracks = TracksAt(Stations(0, 4, 9), [](double) { return 0.5; }, line);
  for (double c : {0.0, -0.5, 1.21, std::nan("")}) {
    DischargeOptions o = NoUncertainty();
    o.coefficient.constant = c;
    try {
      ComputeDischarge(rect, tracks, {11.0, 0.0}, o);
      ADD_FAILURE() << "accepted coefficient " << c;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("coefficient.constant"), std::string::npos) << e.what();
    }
  }
  DischargeOptions o = NoUncertainty();
  o.coefficient.constant = 1.2;  // the inclusive upper bound
  EXPECT_NO_THROW(ComputeDischarge(rect, tracks, {11.0, 0.0}, o));
}

}  // namespace
}  // namespace rivermetry::discharge
