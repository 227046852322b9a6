// Hand-computed sections: rectangular and triangular channels, uniform and linear velocity, both ISO 748
// integration methods, directly and through tracks.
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

TEST(VelocityArea, MidSectionOfRectangleIsExact) {
  std::vector<Vertical> v;
  for (double b : Stations(0, 4, 9)) v.push_back({b, 1.5, 0.2 + 0.1 * b});
  const IntegrationResult r = IntegrateMidSection(v);
  // Linear velocity, constant depth: the trapezoid rule is exact: h * (0.2 B + 0.05 B^2).
  EXPECT_NEAR(r.discharge_m3s, 1.5 * (0.2 * 4 + 0.05 * 16), 1e-12);
  EXPECT_NEAR(r.area_m2, 6.0, 1e-12);
  EXPECT_NEAR(r.width_m.front(), 0.25, 1e-12);
  EXPECT_NEAR(r.width_m[4], 0.5, 1e-12);
}

TEST(VelocityArea, MeanSectionOfRectangleIsExact) {
  std::vector<Vertical> v;
  for (double b : Stations(0, 4, 5)) v.push_back({b, 2.0, 0.5});
  const IntegrationResult r = IntegrateMeanSection(v);
  EXPECT_NEAR(r.discharge_m3s, 4.0, 1e-12);
  double sum = 0;
  for (double q : r.discharge_m3s_per_vertical) sum += q;
  EXPECT_NEAR(sum, 4.0, 1e-12);
}

TEST(VelocityArea, UnsortedVerticalsAreRejected) {
  EXPECT_THROW(IntegrateMidSection({{1, 1, 1}, {0, 1, 1}}), ProcessingError);
}

TEST(VelocityArea, FastTotalsMatchTables) {
  std::vector<Vertical> v;
  std::vector<double> b, d, u;
  for (int i = 0; i < 13; ++i) {
    v.push_back({0.3 * i + 0.01 * i * i, std::sin(0.2 * i) + 0.1, 0.3 + 0.05 * i});
    b.push_back(v.back().station_m);
    d.push_back(v.back().depth_m);
    u.push_back(v.back().mean_velocity_m_s);
  }
  EXPECT_NEAR(MidSectionDischarge(b.data(), d.data(), u.data(), 13), IntegrateMidSection(v).discharge_m3s, 1e-12);
  EXPECT_NEAR(MeanSectionDischarge(b.data(), d.data(), u.data(), 13), IntegrateMeanSection(v).discharge_m3s, 1e-12);
}

// Rectangular channel 4 m wide, bed at 10.0, water at 11.0 (depth 1 m), vertical walls.
SectionProfile Rectangle(const Line& line = Line()) {
  return MakeProfile({{0, 12.0}, {0, 10.0}, {4, 10.0}, {4, 12.0}}, line);
}

TEST(DischargeHand, RectangleUniformVelocityFromTracks) {
  const Line line;
  const SectionProfile prof = Rectangle(line);
  DischargeOptions o = NoUncertainty();
  o.station_count = 9;
  const auto tracks = TracksAt(Stations(0, 4, 9), [](double) { return 0.5; }, line, 0.2);
  const DischargeReport r = ComputeDischarge(prof, tracks, {11.0, 0.01}, o);
  EXPECT_NEAR(r.discharge_m3s, 0.85 * 0.5 * 1.0 * 4.0, 1e-9);
  EXPECT_NEAR(r.discharge_mean_section_m3s, 0.85 * 0.5 * 4.0, 1e-9);
  EXPECT_NEAR(r.area_m2, 4.0, 1e-9);
  EXPECT_NEAR(r.top_width_m, 4.0, 1e-12);
  EXPECT_EQ(r.measured_stations, 9);
  EXPECT_NEAR(r.stations.front().depth_m, 1.0, 1e-12);  // full depth at the wall
  EXPECT_NEAR(r.stations[4].station_m, 2.0, 1e-12);
  EXPECT_EQ(r.stations[4].track_count, 4);
  EXPECT_FALSE(r.normal_flipped);
  // Sensitivity: Q proportional to depth in a rectangle: +-delta / h exactly.
  for (const auto& s : r.sensitivity) EXPECT_NEAR(s.relative_change, s.delta_level_m / 1.0, 1e-9);
}

TEST(DischargeHand, RectangleLinearVelocityBothMethodsExact) {
  const Line line{{500000.0, 6000000.0}, 2.2};
  const SectionProfile prof = Rectangle(line);
  DischargeOptions o = NoUncertainty();
  o.station_count = 9;
  o.coefficient.constant = 0.9;
  const auto v = [](double s) { return 0.2 + 0.1 * s; };
  const DischargeReport r = ComputeDischarge(prof, TracksAt(Stations(0, 4, 9), v, line), {11.0, 0.0}, o);
  const double exact = 0.9 * 1.0 * (0.2 * 4 + 0.05 * 16);
  EXPECT_NEAR(r.discharge_mid_section_m3s, exact, 1e-9);
  EXPECT_NEAR(r.discharge_mean_section_m3s, exact, 1e-9);
  for (const auto& st : r.stations) EXPECT_NEAR(st.surface_velocity_m_s, v(st.station_m), 1e-12);
}

TEST(DischargeHand, FlowAgainstTheNormalIsReorientedAndPositive) {
  const Line line;
  DischargeOptions o = NoUncertainty();
  o.station_count = 9;
  const auto tracks = TracksAt(Stations(0, 4, 9), [](double) { return -0.5; }, line);
  const DischargeReport r = ComputeDischarge(Rectangle(line), tracks, {11.0, 0.0}, o);
  EXPECT_TRUE(r.normal_flipped);
  EXPECT_NEAR(r.discharge_m3s, 0.85 * 0.5 * 4.0, 1e-9);
  EXPECT_NEAR(r.normal_in_world.dot(line.Normal()), -1.0, 1e-12);
}

// Symmetric V: banks at 11.0 at stations 0 and 4, thalweg 10.0 at station 2; water 11.0.
TEST(DischargeHand, TriangleUniformVelocityIsExact) {
  const Line line;
  const SectionProfile prof = MakeProfile({{-1, 11.5}, {0, 11.0}, {2, 10.0}, {4, 11.0}, {5, 11.5}}, line);
  DischargeOptions o = NoUncertainty();
  o.station_count = 9;
  const DischargeReport r =
      ComputeDischarge(prof, TracksAt(Stations(0, 4, 9), [](double) { return 0.8; }, line), {11.0, 0.0}, o);
  EXPECT_NEAR(r.left_edge_station_m, 0.0, 1e-12);
  EXPECT_NEAR(r.right_edge_station_m, 4.0, 1e-12);
  EXPECT_NEAR(r.area_m2, 2.0, 1e-12);
  EXPECT_NEAR(r.discharge_mid_section_m3s, 0.85 * 0.8 * 2.0, 1e-9);
  EXPECT_NEAR(r.discharge_mean_section_m3s, 0.85 * 0.8 * 2.0, 1e-9);
  EXPECT_NEAR(r.stations.front().depth_m, 0.0, 1e-12);
  EXPECT_NEAR(r.stations[4].depth_m, 1.0, 1e-12);
}

// Half V with a wall: depth d = h b / B on [0, B], velocity v = v0 + g b. With spacing D the methods have the
// closed-form errors  mid = alpha (I + g h D^2 / 6),  mean = alpha (I - g h D^2 / 12),
// I = (h / B) (v0 B^2 / 2 + g B^3 / 3).
TEST(DischargeHand, TriangleLinearVelocityMatchesClosedForms) {
  const Line line{{0.0, 0.0}, -1.0};
  const double B = 4, h = 1, v0 = 0.2, g = 0.1, D = 0.5;
  const SectionProfile prof = MakeProfile({{-1, 21.2}, {0, 21.0}, {B, 20.0}, {B, 22.0}}, line);
  DischargeOptions o = NoUncertainty();
  o.station_count = 9;
  const auto v = [&](double s) { return v0 + g * s; };
  const DischargeReport r = ComputeDischarge(prof, TracksAt(Stations(0, B, 9), v, line), {21.0, 0.0}, o);
  const double I = h / B * (v0 * B * B / 2 + g * B * B * B / 3);
  EXPECT_NEAR(r.discharge_mid_section_m3s, 0.85 * (I + g * h * D * D / 6), 1e-9);
  EXPECT_NEAR(r.discharge_mean_section_m3s, 0.85 * (I - g * h * D * D / 12), 1e-9);
  o.method = IntegrationMethod::kMeanSection;
  const DischargeReport m = ComputeDischarge(prof, TracksAt(Stations(0, B, 9), v, line), {21.0, 0.0}, o);
  EXPECT_NEAR(m.discharge_m3s, 0.85 * (I - g * h * D * D / 12), 1e-9);
  double sum = 0;
  for (const auto& st : m.stations) sum += st.discharge_m3s;
  EXPECT_NEAR(sum, m.discharge_m3s, 1e-12);
}

TEST(DischargeHand, SpacingOptionSetsTheVerticals) {
  DischargeOptions o = NoUncertainty();
  o.station_spacing_m = 0.3;  // 4 m / 0.3 -> 14 panels of 0.2857 m
  o.min_tracks_per_station = 1;
  o.station_window_m = 0.2;
  std::vector<double> s;
  for (int i = 0; i <= 40; ++i) s.push_back(0.1 * i);
  const DischargeReport r = ComputeDischarge(Rectangle(), TracksAt(s, [](double) { return 1.0; }), {11.0, 0.0}, o);
  EXPECT_EQ(r.stations.size(), 15u);
  EXPECT_NEAR(r.stations[1].station_m, 4.0 / 14, 1e-12);
  EXPECT_NEAR(r.discharge_m3s, 0.85 * 4.0, 1e-9);
}

TEST(DischargeHand, TracksFarFromTheLineAreIgnored) {
  const Line line;
  auto tracks = TracksAt(Stations(0, 4, 9), [](double) { return 0.5; }, line);
  // Outliers 3 m downstream (beyond max_distance_to_section_m = 1 m) with a wild velocity.
  for (double s : Stations(0, 4, 9)) tracks.push_back({line.At(s, 3.0), 5.0 * line.Normal()});
  const DischargeReport r = ComputeDischarge(Rectangle(line), tracks, {11.0, 0.0}, NoUncertainty());
  EXPECT_EQ(r.tracks_near_section, 36);
  EXPECT_EQ(r.tracks_total, 45);
}

TEST(DischargeHand, MedianResistsOutliersAndReportsSpread) {
  const Line line;
  std::vector<SurfaceTrack> tracks;
  for (double s : Stations(0, 4, 9)) {
    for (double v : {0.48, 0.50, 0.52, 0.50, 3.0}) tracks.push_back({line.At(s, 0.05), v * line.Normal()});
  }
  DischargeOptions o = NoUncertainty();
  o.station_count = 9;
  const DischargeReport r = ComputeDischarge(Rectangle(line), tracks, {11.0, 0.0}, o);
  EXPECT_NEAR(r.discharge_m3s, 0.85 * 0.5 * 4.0, 1e-9);
  EXPECT_NEAR(r.stations[3].spread_mad_m_s, 1.4826 * 0.02, 1e-9);
  EXPECT_EQ(r.stations[3].track_count, 5);
}

}  // namespace
}  // namespace rivermetry::discharge
