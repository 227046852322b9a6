// The steps of GeoreferenceTracks, each on a hand-made input with a known answer.
#include "velocimetry/georeference_steps.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "core/constants.h"

namespace rivermetry::ptv_internal {
namespace {

constexpr double kTol = 1e-12;

// A pinhole camera (no distortion) 10 m above the water plane z = 0, looking straight down: pixel (50, 50)
// is the nadir, 10 px are 1 m on the water (x to the east, image y to the south).
PtvInputs NadirInputs() {
  PtvInputs in;
  in.camera = Camera{101, 101, 100, 100, 50, 50};  // width, height, fx, fy, cx, cy
  in.cam_from_world = Rigid3d::FromMatrix(Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix(),
                                          Eigen::Vector3d(0, 0, 10));
  in.water_plane_in_world = Plane::Horizontal(0.0);
  return in;
}

Track MakeTrack(const std::vector<Eigen::Vector2d>& pixels, double dt_s = 0.5) {
  Track t;
  t.id = 7;
  for (size_t i = 0; i < pixels.size(); ++i) {
    TrackPoint p;
    p.frame_index = int64_t(i);
    p.seq = int(i);
    p.time_s = dt_s * double(i);
    p.pixel = pixels[i];
    t.points.push_back(p);
  }
  return t;
}

void ExpectPoint(const Eigen::Vector3d& p, double x, double y) {
  EXPECT_NEAR(p.x(), x, kTol);
  EXPECT_NEAR(p.y(), y, kTol);
  EXPECT_NEAR(p.z(), 0.0, kTol);
}

TrackVelocity Kept(double vx, double vy, double x = 0, double y = 0) {
  TrackVelocity v;
  v.velocity_m_s = {vx, vy};
  v.speed_m_s = v.velocity_m_s.norm();
  v.direction_deg = AzimuthDeg(v.velocity_m_s);
  v.center_in_world = {x, y, 0};
  return v;
}

TEST(GeoreferenceSteps, AzimuthAndAngleDifference) {
  EXPECT_DOUBLE_EQ(AzimuthDeg({0, 1}), 0.0);
  EXPECT_DOUBLE_EQ(AzimuthDeg({1, 0}), 90.0);
  EXPECT_DOUBLE_EQ(AzimuthDeg({0, -1}), 180.0);
  EXPECT_DOUBLE_EQ(AzimuthDeg({-1, 0}), 270.0);
  EXPECT_DOUBLE_EQ(AngleDiffDeg(350, 10), 20.0);
  EXPECT_DOUBLE_EQ(AngleDiffDeg(10, 350), 20.0);
  EXPECT_DOUBLE_EQ(AngleDiffDeg(90, 270), 180.0);
}

TEST(GeoreferenceSteps, FixedCameraRaysHitThePlaneAtTheirGroundPoints) {
  const PtvInputs in = NadirInputs();
  // (60, 50): 1 m east; (50, 60): 1 m south; (250, 50): 20 m east, 63.4 deg from the normal (grazing at 45).
  const Track t = MakeTrack({{60, 50}, {50, 60}, {250, 50}});
  const TrackPointsOnPlane g = GeoreferenceTrackPoints(t, in, 45.0, {});
  ASSERT_EQ(g.points_in_world.size(), 3u);
  ExpectPoint(g.points_in_world[0], 1.0, 0.0);
  ExpectPoint(g.points_in_world[1], 0.0, -1.0);
  EXPECT_FALSE(g.points_in_world[2].allFinite());
  EXPECT_EQ(g.grazing, 1);
  EXPECT_EQ(g.behind, 0);
  EXPECT_EQ(g.unregistered, 0);
  ASSERT_EQ(g.hits_in_world.size(), 2u);
  EXPECT_EQ(g.times_s, (std::vector<double>{0.0, 0.5}));
  // With a wider incidence limit the third ray hits 20 m east.
  const TrackPointsOnPlane wide = GeoreferenceTrackPoints(t, in, 85.0, {});
  EXPECT_EQ(wide.grazing, 0);
  ExpectPoint(wide.points_in_world[2], 20.0, 0.0);
}

TEST(GeoreferenceSteps, PlaneAboveTheCameraIsBehind) {
  PtvInputs in = NadirInputs();
  in.water_plane_in_world = Plane::Horizontal(20.0);
  const TrackPointsOnPlane g = GeoreferenceTrackPoints(MakeTrack({{50, 50}, {60, 50}}), in, 85.0, {});
  EXPECT_EQ(g.behind, 2);
  EXPECT_TRUE(g.hits_in_world.empty());
}

TEST(GeoreferenceSteps, HomographiesMapPointsIntoTheFirstFrame) {
  const PtvInputs in = NadirInputs();
  std::map<int64_t, Eigen::Matrix3d> h;
  h[0] = Eigen::Matrix3d::Identity();
  h[0](0, 2) = 10;  // frame 0: 10 px right of the reference frame
  h[2] = Eigen::Matrix3d::Identity();
  h[2](1, 2) = -10;  // frame 2: 10 px up
  // frame 1 is missing: unregistered
  const TrackPointsOnPlane g = GeoreferenceTrackPoints(MakeTrack({{50, 50}, {50, 50}, {50, 50}}), in, 85.0, h);
  EXPECT_EQ(g.unregistered, 1);
  ExpectPoint(g.points_in_world[0], 1.0, 0.0);
  EXPECT_FALSE(g.points_in_world[1].allFinite());
  ExpectPoint(g.points_in_world[2], 0.0, 1.0);
  EXPECT_EQ(g.times_s, (std::vector<double>{0.0, 1.0}));
}

TEST(GeoreferenceSteps, PerFramePosesAreUsedWhenGiven) {
  PtvInputs in = NadirInputs();
  Rigid3d moved = in.cam_from_world;
  moved.translation = in.cam_from_world.translation - in.cam_from_world.rotation * Eigen::Vector3d(2, 0, 0);
  in.cam_from_world_per_frame[1] = moved;  // frame 1 taken 2 m farther east
  const TrackPointsOnPlane g = GeoreferenceTrackPoints(MakeTrack({{50, 50}, {50, 50}}), in, 85.0, {});
  ExpectPoint(g.points_in_world[0], 0.0, 0.0);
  ExpectPoint(g.points_in_world[1], 2.0, 0.0);
}

TEST(GeoreferenceSteps, ImageFilterUsesStabilisedPixelsForAMovingCamera) {
  const PtvInputs in = NadirInputs();
  TrackFilterOptions fo;
  // The raw pixels jump 25-35 px per frame (camera shake); the world points move 0.5 m per frame, 5 px in
  // the first frame's view.
  const Track t = MakeTrack({{50, 50}, {85, 50}, {60, 50}, {95, 50}});
  const std::vector<Eigen::Vector3d> world = {{0, 0, 0}, {0.5, 0, 0}, {1.0, 0, 0}, {1.5, 0, 0}};
  EXPECT_EQ(TrackImageFilter(t, world, 4, in, false, fo), "step_length");
  EXPECT_EQ(TrackImageFilter(t, world, 4, in, true, fo), "");
  // A point without a world position is left out of the stabilised track: 3 of 4 possible points pass 0.65.
  std::vector<Eigen::Vector3d> gap = world;
  gap[3] = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(TrackImageFilter(t, gap, 4, in, true, fo), "");
  EXPECT_EQ(TrackImageFilter(t, gap, 5, in, true, fo), "min_tracked_fraction");  // 3 < 0.65 * 5
}

TEST(GeoreferenceSteps, FitAndEndpointVelocities) {
  // x = 1 + 0.5 t, y = 2 - 0.25 t at t = 0, 0.5, 1, 2.
  const std::vector<double> ts = {0.0, 0.5, 1.0, 2.0};
  std::vector<Eigen::Vector3d> xs;
  for (double t : ts) xs.emplace_back(1 + 0.5 * t, 2 - 0.25 * t, 0.0);
  TrackVelocity fit;
  FitTrackVelocity(ts, xs, "fit", &fit);
  EXPECT_NEAR(fit.velocity_m_s.x(), 0.5, kTol);
  EXPECT_NEAR(fit.velocity_m_s.y(), -0.25, kTol);
  EXPECT_NEAR(fit.speed_m_s, std::sqrt(0.3125), kTol);
  EXPECT_NEAR(fit.direction_deg, 90.0 + std::atan(0.5) * kRadToDeg, 1e-9);
  EXPECT_DOUBLE_EQ(fit.duration_s, 2.0);
  EXPECT_NEAR(fit.center_in_world.x(), 1 + 0.5 * 0.875, kTol);  // mean time 0.875 s
  EXPECT_NEAR(fit.center_in_world.y(), 2 - 0.25 * 0.875, kTol);
  EXPECT_TRUE(fit.rejected_by.empty());
  // A middle point 0.3 m off the line moves the fit but not the end points.
  xs[1].x() += 0.3;
  TrackVelocity ends, fit2;
  FitTrackVelocity(ts, xs, "endpoints", &ends);
  FitTrackVelocity(ts, xs, "fit", &fit2);
  EXPECT_NEAR(ends.velocity_m_s.x(), 0.5, kTol);
  EXPECT_NEAR(ends.velocity_m_s.y(), -0.25, kTol);
  // stt = 2.1875, the extra point contributes (0.5 - 0.875) * 0.3 = -0.1125 to stx.
  EXPECT_NEAR(fit2.velocity_m_s.x(), 0.5 - 0.1125 / 2.1875, kTol);
}

TEST(GeoreferenceSteps, ZeroDurationAndTooFewPoints) {
  TrackVelocity v;
  FitTrackVelocity({1.0, 1.0}, {{0, 0, 0}, {1, 0, 0}}, "fit", &v);
  EXPECT_EQ(v.rejected_by, "zero_duration");
  EXPECT_EQ(v.speed_m_s, 0.0);
  EXPECT_NEAR(v.center_in_world.x(), 0.5, kTol);
  TrackVelocity earlier;
  earlier.rejected_by = "step_length";
  FitTrackVelocity({1.0, 1.0}, {{0, 0, 0}, {1, 0, 0}}, "fit", &earlier);
  EXPECT_EQ(earlier.rejected_by, "step_length");  // the first rejection is kept
  TrackVelocity one;
  FitTrackVelocity({0.0}, {{3, 4, 0}}, "fit", &one);
  EXPECT_EQ(one.center_in_world, Eigen::Vector3d::Zero());  // nothing computed
  EXPECT_TRUE(one.rejected_by.empty());
}

TEST(GeoreferenceSteps, MainDirectionIsTheCircularMeanOfKeptTracks) {
  std::vector<TrackVelocity> v = {Kept(1, 0), Kept(0, 1), Kept(std::sqrt(2.0), std::sqrt(2.0)), Kept(-1, 0),
                                  Kept(0, 0)};
  v[3].rejected_by = "statistical";  // not counted, not changed
  std::vector<TrackVelocity> wide = v;
  EXPECT_NEAR(MainDirectionFilter(50, &wide), 45.0, kTol);
  EXPECT_TRUE(wide[0].rejected_by.empty());
  EXPECT_TRUE(wide[1].rejected_by.empty());
  EXPECT_TRUE(wide[4].rejected_by.empty());  // zero speed: direction 0, 45 deg off
  EXPECT_NEAR(MainDirectionFilter(40, &v), 45.0, kTol);
  EXPECT_EQ(v[0].rejected_by, "main_direction");
  EXPECT_EQ(v[1].rejected_by, "main_direction");
  EXPECT_TRUE(v[2].rejected_by.empty());
  EXPECT_EQ(v[3].rejected_by, "statistical");
  EXPECT_EQ(v[4].rejected_by, "main_direction");
  std::vector<TrackVelocity> none = {Kept(0, 0)};
  EXPECT_EQ(MainDirectionFilter(40, &none), 0.0);
}

TEST(GeoreferenceSteps, StatisticalFilterRejectsBeyondKSigma) {
  // Speeds 1, 1, 1, 1, 2: mean 1.2, population sigma 0.4; the 2 is 2 sigma off.
  auto make = [] {
    std::vector<TrackVelocity> v;
    for (double s : {1.0, 1.0, 1.0, 1.0, 2.0}) v.push_back(Kept(s, 0));
    return v;
  };
  auto v = make();
  StatisticalFilter(1.5, &v);
  EXPECT_EQ(v[4].rejected_by, "statistical");
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(v[i].rejected_by.empty());
  v = make();
  StatisticalFilter(2.5, &v);
  EXPECT_TRUE(v[4].rejected_by.empty());
  v = make();
  StatisticalFilter(0, &v);  // off
  EXPECT_TRUE(v[4].rejected_by.empty());
  v = make();
  v[0].rejected_by = v[1].rejected_by = v[2].rejected_by = "local";  // two kept: too few
  StatisticalFilter(0.1, &v);
  EXPECT_TRUE(v[3].rejected_by.empty());
  EXPECT_TRUE(v[4].rejected_by.empty());
}

TEST(GeoreferenceSteps, LocalFilterComparesWithTheNeighboursMedian) {
  TrackFilterOptions fo;
  fo.local_radius_m = 2.0;
  fo.local_min_neighbours = 2;
  fo.local_max_relative_deviation = 0.3;
  std::vector<TrackVelocity> v = {Kept(1.0, 0, 0, 0), Kept(1.1, 0, 1, 0), Kept(0.9, 0, 0, 1),
                                  Kept(2.0, 0, 0.5, 0.5), Kept(5.0, 0, 100, 0), Kept(9.0, 0, 0.2, 0.2)};
  v[5].rejected_by = "statistical";  // not a neighbour
  LocalFilter(fo, &v);
  // 2.0 against the median 1.0 of {1.0, 1.1, 0.9}: 100 % off. 1.0 against 1.1 of {1.1, 0.9, 2.0}: 9 %.
  EXPECT_EQ(v[3].rejected_by, "local");
  EXPECT_TRUE(v[0].rejected_by.empty());
  EXPECT_TRUE(v[1].rejected_by.empty());
  EXPECT_TRUE(v[2].rejected_by.empty());
  EXPECT_TRUE(v[4].rejected_by.empty());  // no neighbours: not judged
  EXPECT_EQ(v[5].rejected_by, "statistical");
}

TEST(GeoreferenceSteps, StatisticsOfKeptTracks) {
  std::vector<TrackVelocity> v;
  for (double s : {3.0, 1.0, 4.0, 2.0}) v.push_back(Kept(s, 0));
  v.push_back(Kept(10, 0));
  v.back().rejected_by = "local";
  v.push_back(Kept(20, 0));
  v.back().rejected_by = "statistical";
  v.push_back(Kept(30, 0));
  v.back().rejected_by = "statistical";
  PtvReport r;
  r.rejected_by["stale"] = 5;  // replaced
  TrackStatistics(v, &r);
  EXPECT_EQ(r.tracks_total, 7);
  EXPECT_EQ(r.tracks_kept, 4);
  EXPECT_EQ(r.rejected_by, (std::map<std::string, int64_t>{{"local", 1}, {"statistical", 2}}));
  EXPECT_DOUBLE_EQ(r.speed_mean_m_s, 2.5);
  EXPECT_DOUBLE_EQ(r.speed_std_m_s, std::sqrt(1.25));
  EXPECT_DOUBLE_EQ(r.speed_median_m_s, 2.5);
  EXPECT_NEAR(r.speed_p10_m_s, 1.3, kTol);
  EXPECT_NEAR(r.speed_p90_m_s, 3.7, kTol);
}

}  // namespace
}  // namespace rivermetry::ptv_internal
