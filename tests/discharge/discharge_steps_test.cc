// The steps of ComputeDischarge, each on a hand-made input with a hand-computed answer.
#include "discharge/discharge_steps.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/discharge/discharge_test_util.h"

namespace rivermetry::discharge::internal {
namespace {

constexpr double kTol = 1e-12;

// A section line through the origin along east (station = x, normal = north).
testing::Line EastLine() {
  testing::Line l;
  l.origin = {0, 0};
  l.azimuth_rad = 0;
  return l;
}

// V channel: banks at 12.5 m, water edges at stations 0 and 8 for the level 12.0, thalweg 10.0 at station 4.
SectionProfile Vee() {
  return testing::MakeProfile({{-1, 12.5}, {0, 12.0}, {4, 10.0}, {8, 12.0}, {9, 12.5}}, EastLine());
}

SurfaceTrack TrackAt(double station, double offset, double normal_m_s, double along_m_s = 0) {
  SurfaceTrack t;
  t.position_in_world = EastLine().At(station, offset);
  t.velocity_m_s = normal_m_s * EastLine().Normal() + along_m_s * EastLine().Dir();
  return t;
}

VerticalState V(int index, bool edge, double station, double depth) {
  VerticalState x;
  x.index = index;
  x.edge = edge;
  x.station_m = station;
  x.depth_m = depth;
  return x;
}

// Five nominal stations 0..4 m (1 m apart) with `measured` velocities (NaN = unmeasured).
SectionModel Model(const DischargeOptions* o, const std::vector<double>& velocities) {
  SectionModel m;
  m.options = o;
  m.n = static_cast<int>(velocities.size());
  for (int i = 0; i < m.n; ++i) {
    m.station_m.push_back(i);
    m.bed_m.push_back(0);
    m.measured.push_back(!std::isnan(velocities[i]));
    m.velocity_m_s.push_back(std::isnan(velocities[i]) ? 0.0 : velocities[i]);
    m.velocity_std_m_s.push_back(0.01);
  }
  return m;
}

// The V's five nominal stations 0, 2, .., 8 m, all measured at `velocity_m_s` (+- 0.05 m/s).
SectionModel VeeModel(const SectionProfile* vee, const DischargeOptions* o, double velocity_m_s) {
  SectionModel m;
  m.profile = vee;
  m.options = o;
  m.n = 5;
  m.station_m = {0, 2, 4, 6, 8};
  m.bed_m = {12, 11, 10, 11, 12};
  m.measured.assign(5, 1);
  m.velocity_m_s.assign(5, velocity_m_s);
  m.velocity_std_m_s.assign(5, 0.05);
  return m;
}

// Verticals at stations 0..4 with depths 0, 1, 2, 1, 0 (edges at 0 and 4).
Work Diamond() {
  Work w;
  w.v = {V(0, true, 0, 0), V(1, false, 1, 1), V(2, false, 2, 2), V(3, false, 3, 1), V(4, true, 4, 0)};
  return w;
}

const double kNan = std::numeric_limits<double>::quiet_NaN();

TEST(DischargeSteps, StationsSpanTheWettedWidth) {
  DischargeOptions o;
  o.station_count = 5;
  const StationLayout l = PlaceStations(Vee(), 12.0, o, "vee");
  EXPECT_NEAR(l.left_m, 0.0, kTol);
  EXPECT_NEAR(l.right_m, 8.0, kTol);
  EXPECT_NEAR(l.top_width_m, 8.0, kTol);
  EXPECT_EQ(l.wetted_intervals, 1);
  EXPECT_NEAR(l.spacing_m, 2.0, kTol);
  EXPECT_NEAR(l.window_m, 1.0, kTol);
  ASSERT_EQ(l.station_m.size(), 5u);
  const double beds[] = {12, 11, 10, 11, 12};
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(l.station_m[i], 2.0 * i, kTol);
    EXPECT_NEAR(l.bed_m[i], beds[i], kTol);
  }
  EXPECT_TRUE(l.warnings.empty());
  // By spacing: 8 m at 3 m -> 4 verticals 8/3 m apart; an explicit window.
  o.station_spacing_m = 3;
  o.station_window_m = 0.4;
  const StationLayout s = PlaceStations(Vee(), 12.0, o, "vee");
  ASSERT_EQ(s.station_m.size(), 4u);
  EXPECT_NEAR(s.spacing_m, 8.0 / 3.0, kTol);
  EXPECT_DOUBLE_EQ(s.window_m, 0.4);
  // Above both ends of the profile: cut off (two warnings), the whole profile is wet.
  const StationLayout high = PlaceStations(Vee(), 12.6, DischargeOptions(), "vee");
  EXPECT_EQ(high.warnings.size(), 2u);
  EXPECT_NEAR(high.top_width_m, 10.0, kTol);
  EXPECT_THROW(PlaceStations(Vee(), 9.0, o, "vee"), InputError);
}

TEST(DischargeSteps, TracksNearTheSectionAndTheFlowDirection) {
  DischargeOptions o;
  o.station_count = 5;  // window 1 m: stations -1 .. 9 m count
  const StationLayout l = PlaceStations(Vee(), 12.0, o, "vee");
  const std::vector<SurfaceTrack> tracks = {TrackAt(4, 0.5, -1), TrackAt(4, 1.5, -1), TrackAt(8.9, -0.2, -1),
                                            TrackAt(9.5, 0, 2), TrackAt(-0.5, 0.9, 0.5)};
  EXPECT_EQ(TracksNearSection(Vee(), tracks, l, o, "vee"), (std::vector<int>{0, 2, 4}));
  bool flipped = false;
  // Median normal component of the near tracks: -1 -> flipped.
  const Eigen::Vector2d n = FlowNormal(Vee(), tracks, {0, 2, 4}, true, &flipped);
  EXPECT_TRUE(flipped);
  EXPECT_NEAR(n.x(), 0.0, kTol);
  EXPECT_NEAR(n.y(), -1.0, kTol);
  EXPECT_NEAR(FlowNormal(Vee(), tracks, {0, 2, 4}, false, &flipped).y(), 1.0, kTol);
  EXPECT_FALSE(flipped);
  EXPECT_THROW(TracksNearSection(Vee(), {}, l, o, "vee"), InputError);
  EXPECT_THROW(TracksNearSection(Vee(), {TrackAt(4, 5000, 1)}, l, o, "vee"), InputError);  // CRS hint
  EXPECT_THROW(TracksNearSection(Vee(), {TrackAt(4, 5, 1)}, l, o, "vee"), InputError);
}

TEST(DischargeSteps, TracksFallIntoEveryWindowTheyLieIn) {
  StationLayout l;
  l.left_m = 0;
  l.right_m = 8;
  l.spacing_m = 2;
  l.window_m = 1.25;
  l.station_m = {0, 2, 4, 6, 8};
  const std::vector<SurfaceTrack> tracks = {TrackAt(1.0, 0, 0.3, 5), TrackAt(4.1, 0.2, 0.6), TrackAt(6.0, 0, 0.9),
                                            TrackAt(7.0, 0, 1.2)};
  std::vector<char> used;
  const auto per = NormalVelocitiesPerStation(Vee(), tracks, {0, 1, 3}, EastLine().Normal(), l, &used);
  ASSERT_EQ(per.size(), 5u);
  ASSERT_EQ(per[0].size(), 1u);  // 1.0 m: 1 m from stations 0 and 2
  ASSERT_EQ(per[1].size(), 1u);
  EXPECT_NEAR(per[0][0], 0.3, kTol);  // the along-section 5 m/s does not count
  ASSERT_EQ(per[2].size(), 1u);
  EXPECT_NEAR(per[2][0], 0.6, kTol);
  ASSERT_EQ(per[3].size(), 1u);  // 7.0 m: stations 6 and 8; the track at 6.0 is not near
  ASSERT_EQ(per[4].size(), 1u);
  EXPECT_NEAR(per[3][0], 1.2, kTol);
  EXPECT_EQ(used, (std::vector<char>{1, 1, 0, 1}));
}

TEST(DischargeSteps, StationStatisticsByHand) {
  EXPECT_DOUBLE_EQ(SmallSampleFactor(1), 12.706 / 1.96);
  EXPECT_DOUBLE_EQ(SmallSampleFactor(2), 12.706 / 1.96);
  EXPECT_DOUBLE_EQ(SmallSampleFactor(5), 2.776 / 1.96);
  EXPECT_DOUBLE_EQ(SmallSampleFactor(30), 2.045 / 1.96);
  EXPECT_DOUBLE_EQ(SmallSampleFactor(31), 1.0);
  // 1.0 1.2 0.9 1.1 3.0: median 1.1, |deviations| 0.1 0.1 0.2 0 1.9 -> MAD 0.1; mean 1.44, sum of squares 3.092.
  const StationResult s = StationStatistics({1.0, 1.2, 0.9, 1.1, 3.0}, 0.01);
  EXPECT_EQ(s.track_count, 5);
  EXPECT_DOUBLE_EQ(s.measured_surface_velocity_m_s, 1.1);
  EXPECT_NEAR(s.spread_mad_m_s, 0.14826, kTol);
  EXPECT_NEAR(s.spread_std_m_s, std::sqrt(3.092 / 4), kTol);
  EXPECT_NEAR(s.velocity_uncertainty_m_s, 2.776 / 1.96 * 1.2533 * 0.14826 / std::sqrt(5.0), kTol);
  // MAD 0 (three of four equal): sigma from the standard deviation, 0.5.
  const StationResult c = StationStatistics({1, 1, 1, 2}, 0.01);
  EXPECT_DOUBLE_EQ(c.spread_mad_m_s, 0.0);
  EXPECT_DOUBLE_EQ(c.spread_std_m_s, 0.5);
  EXPECT_NEAR(c.velocity_uncertainty_m_s, 3.182 / 1.96 * 1.2533 * 0.5 / 2, kTol);
  // All equal: the floor.
  EXPECT_DOUBLE_EQ(StationStatistics({0.5, 0.5, 0.5}, 0.02).velocity_uncertainty_m_s, 0.02);
  const StationResult none = StationStatistics({}, 0.01);
  EXPECT_EQ(none.track_count, 0);
  EXPECT_EQ(none.velocity_uncertainty_m_s, 0.0);
}

TEST(DischargeSteps, VerticalsBetweenTheWaterEdges) {
  DischargeOptions o;
  const SectionProfile p = Vee();
  const SectionModel m = VeeModel(&p, &o, 0.5);
  // Level 11.0: water edges at 2 and 6 m; only the station at 4 m lies strictly between them.
  std::vector<VerticalState> vs;
  BuildVerticals(m, 11.0, 2.0, 6.0, Perturbation{}, &vs);
  ASSERT_EQ(vs.size(), 3u);
  EXPECT_TRUE(vs[0].edge);
  EXPECT_EQ(vs[0].index, 0);
  EXPECT_DOUBLE_EQ(vs[0].station_m, 2.0);
  EXPECT_NEAR(vs[0].depth_m, 0.0, kTol);
  EXPECT_EQ(vs[1].index, 2);
  EXPECT_DOUBLE_EQ(vs[1].depth_m, 1.0);
  EXPECT_TRUE(vs[2].edge);
  EXPECT_EQ(vs[2].index, 4);
  // A bed 0.1 m higher everywhere: the wet vertical loses 0.1 m, the dry edges stay at 0.
  const double bed_offset[] = {0.1, 0.1, 0.1, 0.1, 0.1};
  Perturbation pb;
  pb.bed_offset_m = bed_offset;
  BuildVerticals(m, 11.0, 2.0, 6.0, pb, &vs);
  EXPECT_DOUBLE_EQ(vs[1].depth_m, 0.9);
  EXPECT_NEAR(vs[0].depth_m, 0.0, kTol);
  EXPECT_NEAR(vs[2].depth_m, 0.0, kTol);
}

TEST(DischargeSteps, MeasuredVelocitiesAndTheirPerturbation) {
  DischargeOptions o;
  const SectionModel m = Model(&o, {kNan, 0.5, kNan, 0.7, kNan});
  Work w = Diamond();
  const double offsets[] = {9, 0.05, 9, -0.1, 9};
  Perturbation p;
  p.velocity_offset_m_s = offsets;
  AssignMeasuredVelocities(m, p, &w.v);
  EXPECT_DOUBLE_EQ(w.v[1].surface_m_s, 0.55);
  EXPECT_DOUBLE_EQ(w.v[3].surface_m_s, 0.7 - 0.1);
  EXPECT_EQ(w.v[2].surface_m_s, 0.0);  // unmeasured: left to the fill
}

TEST(DischargeSteps, DepthLawFillFromAnchorsOnBothSides) {
  DischargeOptions o;  // depth law, p = 2/3
  // Measured at 1 m (depth 1, 0.5 m/s: k = 0.5) and 3 m (depth 1, 0.9 m/s: k = 0.9).
  const SectionModel m = Model(&o, {kNan, 0.5, kNan, 0.9, kNan});
  Work w = Diamond();
  AssignMeasuredVelocities(m, Perturbation{}, &w.v);
  FillUnmeasuredVelocities(m, 0, 4, Perturbation{}, &w);
  EXPECT_NEAR(w.v[2].surface_m_s, 0.7 * std::pow(2.0, 2.0 / 3.0), kTol);  // k halfway: 0.7
  EXPECT_EQ(w.v[2].flag, StationFlag::kDepthLaw);
  EXPECT_EQ(w.v[0].surface_m_s, 0.0);  // depth 0
  EXPECT_EQ(w.v[0].flag, StationFlag::kDepthLaw);
  EXPECT_EQ(w.v[1].flag, StationFlag::kMeasured);
  // One anchor (at 2 m, depth 2, 0.8 m/s): constant k beyond it; the fill factor multiplies filled values.
  const SectionModel one = Model(&o, {kNan, kNan, 0.8, kNan, kNan});
  Work w1 = Diamond();
  const double factor[] = {1, 1.5, 1, 0.5, 1};
  Perturbation p;
  p.fill_factor = factor;
  AssignMeasuredVelocities(one, p, &w1.v);
  FillUnmeasuredVelocities(one, 0, 4, p, &w1);
  EXPECT_NEAR(w1.v[1].surface_m_s, 1.5 * 0.8 / std::pow(2.0, 2.0 / 3.0), kTol);
  EXPECT_NEAR(w1.v[3].surface_m_s, 0.5 * 0.8 / std::pow(2.0, 2.0 / 3.0), kTol);
}

TEST(DischargeSteps, InterpolatedAndZeroFills) {
  DischargeOptions o;
  o.fill = FillMethod::kInterpolate;
  // Measured at 2 m only (0.8 m/s): linear to zero at the water edges 0 and 4 m.
  const SectionModel m = Model(&o, {kNan, kNan, 0.8, kNan, kNan});
  Work w = Diamond();
  AssignMeasuredVelocities(m, Perturbation{}, &w.v);
  FillUnmeasuredVelocities(m, 0, 4, Perturbation{}, &w);
  EXPECT_DOUBLE_EQ(w.v[1].surface_m_s, 0.4);
  EXPECT_DOUBLE_EQ(w.v[3].surface_m_s, 0.4);
  EXPECT_DOUBLE_EQ(w.v[0].surface_m_s, 0.0);
  EXPECT_EQ(w.v[1].flag, StationFlag::kInterpolated);
  // Between measured stations (1 m: 0.4, 3 m: 0.8) linear: 0.6 at 2 m.
  const SectionModel two = Model(&o, {kNan, 0.4, kNan, 0.8, kNan});
  Work w2 = Diamond();
  AssignMeasuredVelocities(two, Perturbation{}, &w2.v);
  FillUnmeasuredVelocities(two, 0, 4, Perturbation{}, &w2);
  EXPECT_NEAR(w2.v[2].surface_m_s, 0.6, kTol);
  // Zero at the banks: interpolated between measured stations, zero outside them.
  o.fill = FillMethod::kZeroAtBanks;
  Work w3 = Diamond();
  AssignMeasuredVelocities(two, Perturbation{}, &w3.v);
  FillUnmeasuredVelocities(two, 0, 4, Perturbation{}, &w3);
  EXPECT_NEAR(w3.v[2].surface_m_s, 0.6, kTol);
  EXPECT_EQ(w3.v[2].flag, StationFlag::kInterpolated);
  EXPECT_EQ(w3.v[0].surface_m_s, 0.0);
  EXPECT_EQ(w3.v[0].flag, StationFlag::kZeroAtBank);
}

TEST(DischargeSteps, CoefficientScaleAndDryVerticals) {
  CoefficientOptions c;
  c.constant = 0.85;
  std::vector<VerticalState> vs = {V(0, true, 0, 0), V(1, false, 1, 0), V(2, false, 2, 1.5)};
  vs[2].surface_m_s = 1.0;
  Perturbation p;
  p.coefficient_offset = 0.05;
  p.velocity_scale = 1.1;
  ApplyVelocityCoefficient(c, p, &vs);
  EXPECT_EQ(vs[0].flag, StationFlag::kMeasured);  // an edge at depth 0 is not "dry"
  EXPECT_EQ(vs[1].flag, StationFlag::kDry);
  EXPECT_DOUBLE_EQ(vs[2].coefficient, 0.85 + 0.05);
  EXPECT_DOUBLE_EQ(vs[2].surface_m_s, 1.1);
  EXPECT_DOUBLE_EQ(vs[2].mean_m_s, (0.85 + 0.05) * 1.1);
}

TEST(DischargeSteps, MidAndMeanSectionIntegrationOfVerticals) {
  // Depths 0 1 2 1 0 at 1 m spacing, mean velocity 1 m/s at the wet verticals.
  Work w = Diamond();
  for (auto& x : w.v) x.mean_m_s = x.depth_m > 0 ? 1.0 : 0.0;
  EXPECT_DOUBLE_EQ(IntegrateVerticals(IntegrationMethod::kMidSection, &w), 4.0);  // (1 + 2 + 1) * 1 m
  // Panels: 0.25 (u_j + u_j+1)(d_j + d_j+1) w: 0.25 + 1.5 + 1.5 + 0.25.
  EXPECT_DOUBLE_EQ(IntegrateVerticals(IntegrationMethod::kMeanSection, &w), 3.5);
  EXPECT_EQ(w.b, (std::vector<double>{0, 1, 2, 3, 4}));
}

TEST(DischargeSteps, EvaluateIsNaNWhenDry) {
  DischargeOptions o;
  const SectionProfile p = Vee();
  SectionModel m = Model(&o, {kNan, 0.5, kNan, 0.7, kNan});
  m.profile = &p;
  Work w;
  EXPECT_TRUE(std::isnan(Evaluate(m, 9.0, Perturbation{}, &w)));
}

TEST(DischargeSteps, StationTableFromTheNominalEvaluation) {
  DischargeOptions o;
  o.fill_relative_std = 0.1;
  const SectionProfile p = Vee();
  SectionModel m = Model(&o, {kNan, 0.5, kNan});
  m.profile = &p;
  Work w;
  w.v = {V(0, true, 0, 0), V(1, false, 4, 2), V(2, true, 8, 0)};
  w.v[1].surface_m_s = 0.5;
  w.v[1].coefficient = 0.8;
  w.v[1].mean_m_s = 0.4;
  w.v[0].flag = w.v[2].flag = StationFlag::kDepthLaw;
  w.v[0].surface_m_s = 0.2;  // a filled edge velocity (carries no discharge at depth 0)
  IntegrationResult prim;
  prim.width_m = {2, 4, 2};
  prim.area_m2_per_vertical = {0, 8, 0};
  prim.discharge_m3s_per_vertical = {0, 3.2, 0};
  DischargeReport r;
  r.stations.resize(3);
  r.discharge_m3s = 3.2;
  r.area_m2 = 8;
  const double filled_q = AssembleStationTable(m, w, prim, &r);
  EXPECT_EQ(filled_q, 0.0);
  EXPECT_DOUBLE_EQ(r.stations[1].discharge_share, 1.0);
  EXPECT_DOUBLE_EQ(r.stations[1].width_m, 4.0);
  EXPECT_NEAR(r.stations[1].point_in_world.x(), 4.0, kTol);
  EXPECT_NEAR(r.stations[1].bed_elevation_m, 0.0, kTol);  // from the verticals, not the profile
  EXPECT_DOUBLE_EQ(r.stations[0].velocity_uncertainty_m_s, 0.1 * 0.2);  // filled: fill_relative_std * |u|
  EXPECT_DOUBLE_EQ(r.mean_velocity_m_s, 0.4);
  EXPECT_DOUBLE_EQ(r.mean_surface_velocity_m_s, 0.5);
  EXPECT_DOUBLE_EQ(r.measured_share, 1.0);
  EXPECT_EQ(r.measured_stations, 1);
  EXPECT_EQ(r.filled_stations, 0);  // the filled edges have no depth
}

TEST(DischargeSteps, DrawsSummarised) {
  EXPECT_DOUBLE_EQ(StdDev({1, 2, 3, 4, 5}), std::sqrt(2.5));
  EXPECT_EQ(StdDev({7}), 0.0);
  const UncertaintyResult u = SummarizeDraws({5, 1, 4, 2, 3});
  EXPECT_EQ(u.draws, 5);
  EXPECT_DOUBLE_EQ(u.mean_m3s, 3.0);
  EXPECT_DOUBLE_EQ(u.std_m3s, std::sqrt(2.5));
  EXPECT_DOUBLE_EQ(u.expanded_k2_m3s, 2 * std::sqrt(2.5));
  EXPECT_NEAR(u.p025_m3s, 1.1, kTol);  // position 0.1 between 1 and 2
  EXPECT_NEAR(u.p975_m3s, 4.9, kTol);
}

// Measured everywhere on the V at level 12: the Monte Carlo without sources gives the nominal Q every draw.
TEST(DischargeSteps, MonteCarloWithoutSourcesIsTheNominalDischarge) {
  DischargeOptions o;
  o.station_count = 5;
  const SectionProfile p = Vee();
  const SectionModel m = VeeModel(&p, &o, 0.5);
  Work w;
  const double q = Evaluate(m, 12.0, Perturbation{}, &w);
  // Mid-section: depths 0 1 2 1 0 at 2 m spacing, 0.85 * 0.5 m/s: (1 + 2 + 1) * 2 m * 0.425 m/s.
  EXPECT_NEAR(q, 4 * 2 * 0.425, kTol);
  int dry = -1;
  const auto none = MonteCarlo(m, {12.0, 0.01}, Sources{false, false, false, false}, 100, 1, &dry);
  ASSERT_EQ(none.size(), 100u);
  EXPECT_EQ(dry, 0);
  for (double x : none) EXPECT_EQ(x, q);
  const auto a = MonteCarlo(m, {12.0, 0.01}, Sources{}, 100, 7, &dry);
  const auto b = MonteCarlo(m, {12.0, 0.01}, Sources{}, 100, 7, &dry);
  EXPECT_EQ(a, b);  // same seed, same draws
  // A level uncertainty of 10 m leaves about half the draws dry.
  MonteCarlo(m, {12.0, 10.0}, Sources{true, false, false, false}, 100, 1, &dry);
  EXPECT_GT(dry, 20);
  UncertaintyResult u;
  o.monte_carlo_draws = 100;
  o.bed_std_m = 0;
  UncertaintyBudget(m, {12.0, 0.0}, &u);
  EXPECT_NEAR(u.std_water_level_m3s, 0.0, kTol);  // no level uncertainty
  EXPECT_NEAR(u.std_bed_m3s, 0.0, kTol);          // no bed uncertainty
  EXPECT_GT(u.std_velocity_m3s, 0.0);
  EXPECT_GT(u.std_coefficient_m3s, 0.0);
  const auto sens = WaterLevelSensitivity(m, 12.0, q);
  ASSERT_EQ(sens.size(), 6u);
  EXPECT_DOUBLE_EQ(sens[0].delta_level_m, -0.03);
  EXPECT_DOUBLE_EQ(sens[5].delta_level_m, 0.03);
  Perturbation up;
  up.level_offset_m = 0.03;
  const double q_up = Evaluate(m, 12.0, up, &w);
  EXPECT_EQ(sens[5].discharge_m3s, q_up);
  EXPECT_DOUBLE_EQ(sens[5].relative_change, (q_up - q) / q);
  EXPECT_GT(sens[5].relative_change, 0.0);
  EXPECT_LT(sens[0].relative_change, 0.0);
}

TEST(DischargeSteps, WarningsOnTheFinishedReport) {
  DischargeOptions o;
  DischargeReport r;
  r.discharge_m3s = r.discharge_mid_section_m3s = r.discharge_mean_section_m3s = 1.0;
  r.measured_stations = 10;
  r.wetted_intervals = 1;
  r.stations.resize(25);
  for (auto& st : r.stations) {
    st.depth_m = 1;
    st.discharge_share = 0.04;
  }
  AddWarnings(o, 0.0, 0, &r);
  EXPECT_TRUE(r.warnings.empty());
  r.stations[3].discharge_share = 0.2;        // one vertical carries 20 %
  r.discharge_mean_section_m3s = 0.95;        // methods 5 % apart
  r.measured_stations = 4;                    // few measured stations
  r.wetted_intervals = 2;                     // an island
  AddWarnings(o, 0.3, 2, &r);                 // 30 % filled, 2 reverse
  EXPECT_EQ(r.warnings.size(), 6u);
  for (auto& st : r.stations) st.depth_m = 0;
  r.warnings.clear();
  AddWarnings(o, 0.0, 0, &r);
  ASSERT_EQ(r.warnings.size(), 5u);            // + too few wet verticals, - filled, - reverse
  EXPECT_EQ(r.warnings[1], "only 0 wet verticals (ISO 748 recommends at least 20)");
}

}  // namespace
}  // namespace rivermetry::discharge::internal
