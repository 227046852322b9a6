// The object-space track filters (statistical mean ± k σ, local) and the two velocity methods (least-squares fit,
// end points), through the public GeoreferenceTracks on hand-made tracks whose answers are known exactly: a nadir
// camera 10 m above the water plane z = 0 (1 px = 1 cm), tracks made from world positions projected into it.
#include <cmath>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "core/constants.h"

#include "synthetic.h"
#include "velocimetry/ptv.h"
#include "velocimetry/tracking.h"

namespace rivermetry {
namespace {

constexpr int kPoints = 20;      // points per track = TrackerOptions::track_length_frames (all "possible" points)
constexpr double kDt = 0.02;     // s between frames: 1 m/s is 2 px per step (inside the 0.1 .. 10 px step filter)

PtvInputs NadirCamera() {
  PtvInputs in;
  in.camera.width = in.camera.height = 1000;
  in.camera.fx = in.camera.fy = 1000;
  in.camera.cx = in.camera.cy = 500;
  in.cam_from_world = testing::LookAt(Eigen::Vector3d(0, 0, 10), Eigen::Vector3d(0, 0, 0));
  in.water_plane_in_world = Plane::Horizontal(0.0);
  return in;
}

// A track through the given world positions (on the water plane) at the given times.
Track TrackThrough(int id, const PtvInputs& in, const std::vector<Eigen::Vector2d>& xy, const std::vector<double>& t) {
  Track track;
  track.id = id;
  track.start_seq = 0;
  track.stop_reason = "completed";
  for (size_t i = 0; i < xy.size(); ++i) {
    TrackPoint p;
    p.frame_index = int64_t(i);
    p.seq = int(i);
    p.time_s = t[i];
    p.pixel = in.camera.Project(in.cam_from_world.Apply(Eigen::Vector3d(xy[i].x(), xy[i].y(), 0.0)));
    track.points.push_back(p);
  }
  return track;
}

// A straight track at constant velocity whose mean position is `center`.
Track UniformTrack(int id, const PtvInputs& in, const Eigen::Vector2d& center, const Eigen::Vector2d& velocity_m_s) {
  std::vector<Eigen::Vector2d> xy;
  std::vector<double> t;
  const double t_mid = 0.5 * (kPoints - 1) * kDt;
  for (int i = 0; i < kPoints; ++i) {
    t.push_back(i * kDt);
    xy.push_back(center + velocity_m_s * (i * kDt - t_mid));
  }
  return TrackThrough(id, in, xy, t);
}

std::vector<TrackVelocity> Georeference(const std::vector<Track>& tracks, const PtvOptions& o, PtvReport* rep) {
  return GeoreferenceTracks(tracks, kPoints, NadirCamera(), o, {}, rep);
}

std::set<int> Rejected(const std::vector<TrackVelocity>& v, const std::string& by) {
  std::set<int> ids;
  for (const auto& x : v)
    if (x.rejected_by == by) ids.insert(x.track_id);
  return ids;
}

// Mean and population standard deviation, as the filter computes them.
void MeanSd(const std::vector<double>& s, double* m, double* sd) {
  double a = 0, a2 = 0;
  for (double x : s) {
    a += x;
    a2 += x * x;
  }
  *m = a / s.size();
  *sd = std::sqrt(a2 / s.size() - *m * *m);
}

TEST(StatisticalTrackFilter, RemovesExactlyTheTracksOutsideMeanPlusMinusKSigma) {
  const PtvInputs in = NadirCamera();
  std::vector<Track> tracks;
  std::vector<double> speeds;
  for (int i = 0; i < 20; ++i) {  // 0.90 .. 1.09 m/s east
    speeds.push_back(0.90 + 0.01 * i);
    tracks.push_back(UniformTrack(i, in, {-1.0, -4.0 + 0.35 * i}, {speeds.back(), 0.0}));
  }
  for (int i = 20; i < 22; ++i) {  // two at 3 m/s
    speeds.push_back(3.0);
    tracks.push_back(UniformTrack(i, in, {1.0, -3.0 + 2.0 * (i - 20)}, {3.0, 0.0}));
  }
  // A fast track flowing north: removed earlier by the main-direction filter, so not counted as statistical.
  tracks.push_back(UniformTrack(22, in, {3.0, 0.0}, {0.0, 3.0}));

  PtvOptions o;  // statistical_k = 1.5 (the paper), local filter off
  ASSERT_EQ(o.filters.statistical_k, 1.5);
  PtvReport rep;
  const auto v = Georeference(tracks, o, &rep);
  ASSERT_EQ(v.size(), tracks.size());
  for (size_t i = 0; i < 22; ++i) EXPECT_NEAR(v[i].speed_m_s, speeds[i], 1e-9) << i;

  double m = 0, sd = 0;
  MeanSd(speeds, &m, &sd);
  std::set<int> expected;
  for (int i = 0; i < 22; ++i)
    if (std::abs(speeds[i] - m) > 1.5 * sd) expected.insert(i);
  ASSERT_EQ(expected, (std::set<int>{20, 21}));  // the case is far from the threshold (|1.09 - m| < 1.5 σ < |3 - m|)
  EXPECT_EQ(Rejected(v, "statistical"), expected);
  EXPECT_EQ(Rejected(v, "main_direction"), (std::set<int>{22}));
  EXPECT_EQ(rep.tracks_total, 23);
  EXPECT_EQ(rep.tracks_kept, 20);
  EXPECT_EQ(rep.rejected_by["statistical"], 2);
  // One pass: 0.90 and 1.09 lie outside mean ± 1.5 σ of the 20 kept tracks, yet stay.
  double m_kept = 0, sd_kept = 0;
  MeanSd(std::vector<double>(speeds.begin(), speeds.begin() + 20), &m_kept, &sd_kept);
  ASSERT_GT(std::abs(0.90 - m_kept), 1.5 * sd_kept);
  EXPECT_EQ(v[0].rejected_by, "");
  EXPECT_EQ(v[19].rejected_by, "");
  EXPECT_NEAR(rep.speed_mean_m_s, m_kept, 1e-9);

  o.filters.statistical_k = 0;  // off
  EXPECT_TRUE(Rejected(Georeference(tracks, o, nullptr), "statistical").empty());
  o.filters.statistical_k = 4;  // wider than 3 m/s is from the mean (|3 - m| = 3.2 σ)
  ASSERT_LT(std::abs(3.0 - m), 4 * sd);
  EXPECT_TRUE(Rejected(Georeference(tracks, o, nullptr), "statistical").empty());
}

TEST(StatisticalTrackFilter, NeedsThreeTracks) {
  const PtvInputs in = NadirCamera();
  // 1 and 3 m/s: mean 2, σ 1; with k = 0.5 both would be outliers, but two tracks are too few to judge.
  const std::vector<Track> tracks{UniformTrack(0, in, {0.0, -1.0}, {1.0, 0.0}),
                                  UniformTrack(1, in, {0.0, 1.0}, {3.0, 0.0})};
  PtvOptions o;
  o.filters.statistical_k = 0.5;
  const auto v = Georeference(tracks, o, nullptr);
  EXPECT_EQ(v[0].rejected_by, "");
  EXPECT_EQ(v[1].rejected_by, "");
}

TEST(LocalTrackFilter, RemovesATrackThatDisagreesWithItsNeighboursOnly) {
  const PtvInputs in = NadirCamera();
  std::vector<Track> tracks;
  int id = 0;
  // Slow water at the left bank (0.5 m/s), fast water in the middle (1.5 m/s): 3 x 3 tracks 0.4 m apart each,
  // the two groups 4 m apart (beyond local_radius_m = 1 m).
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) tracks.push_back(UniformTrack(id++, in, {-0.4 + 0.4 * c, -2.6 + 0.4 * r}, {0.5, 0.0}));
  int odd = -1;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      const bool centre = r == 1 && c == 1;
      if (centre) odd = id;  // a slow track amid the fast ones: globally unremarkable, locally wrong
      tracks.push_back(UniformTrack(id++, in, {-0.4 + 0.4 * c, 2.2 + 0.4 * r}, {centre ? 0.5 : 1.5, 0.0}));
    }
  const int lonely = id;  // no neighbour within 1 m: never judged
  tracks.push_back(UniformTrack(id++, in, {4.0, -4.0}, {1.0, 0.0}));

  PtvOptions o;
  ASSERT_FALSE(o.filters.local_filter);  // off by default: every track survives (the statistical filter too)
  PtvReport rep;
  auto v = Georeference(tracks, o, &rep);
  EXPECT_EQ(rep.tracks_kept, int64_t(tracks.size()));

  o.filters.local_filter = true;  // radius 1 m, |speed - median of neighbours| / median > 0.5, >= 3 neighbours
  v = Georeference(tracks, o, &rep);
  // The odd track has 8 neighbours at 1.5 m/s: |0.5 - 1.5| / 1.5 = 0.67. Each fast track has the odd one among
  // its 7 or 8 neighbours, whose median stays 1.5.
  EXPECT_EQ(Rejected(v, "local"), (std::set<int>{odd}));
  EXPECT_EQ(rep.tracks_kept, int64_t(tracks.size()) - 1);
  EXPECT_EQ(rep.rejected_by["local"], 1);
  EXPECT_EQ(v[lonely].rejected_by, "");

  o.filters.local_max_relative_deviation = 0.7;  // 0.67 is within
  EXPECT_TRUE(Rejected(Georeference(tracks, o, nullptr), "local").empty());
  o.filters.local_max_relative_deviation = 0.5;
  o.filters.local_min_neighbours = 9;  // the odd track has 8
  EXPECT_TRUE(Rejected(Georeference(tracks, o, nullptr), "local").empty());
  o.filters.local_min_neighbours = 3;
  o.filters.local_radius_m = 0.3;  // nobody has a neighbour any more
  EXPECT_TRUE(Rejected(Georeference(tracks, o, nullptr), "local").empty());
}

TEST(TrackVelocityMethod, EndpointsIsLastMinusFirstOverTheirTimeAndFitIsTheLeastSquaresSlope) {
  const PtvInputs in = NadirCamera();
  // True velocity (1.0, 0.2) m/s, positions with known noise (up to 2 mm, the first and last ones opposite),
  // timestamps of a variable-frame-rate video (not index / fps).
  const Eigen::Vector2d velocity(1.0, 0.2), start(-1.0, 0.5);
  std::vector<Eigen::Vector2d> xy;
  std::vector<double> t;
  for (int i = 0; i < kPoints; ++i) {
    t.push_back(i * kDt + 0.004 * ((i * 7) % 3 - 1));
    const Eigen::Vector2d noise(0.002 * std::sin(1.7 * i), 0.002 * std::cos(2.3 * i));
    xy.push_back(start + velocity * t.back() + noise);
  }
  xy.front() += Eigen::Vector2d(0.002, -0.001);
  xy.back() -= Eigen::Vector2d(0.002, -0.001);
  const std::vector<Track> tracks{TrackThrough(7, in, xy, t)};

  const Eigen::Vector2d endpoints = (xy.back() - xy.front()) / (t.back() - t.front());
  double tm = 0;
  Eigen::Vector2d xm = Eigen::Vector2d::Zero();
  for (int i = 0; i < kPoints; ++i) {
    tm += t[i] / kPoints;
    xm += xy[i] / kPoints;
  }
  double stt = 0;
  Eigen::Vector2d stx = Eigen::Vector2d::Zero();
  for (int i = 0; i < kPoints; ++i) {
    stt += (t[i] - tm) * (t[i] - tm);
    stx += (t[i] - tm) * (xy[i] - xm);
  }
  const Eigen::Vector2d fit = stx / stt;
  ASSERT_GT((endpoints - fit).norm(), 3e-3);  // the two methods differ measurably on this track (4.7 mm/s)

  PtvOptions o;
  ASSERT_EQ(o.velocity_method, "fit");
  const TrackVelocity f = Georeference(tracks, o, nullptr)[0];
  o.velocity_method = "endpoints";
  const TrackVelocity e = Georeference(tracks, o, nullptr)[0];
  for (const TrackVelocity* v : {&f, &e}) {
    EXPECT_EQ(v->rejected_by, "");
    EXPECT_EQ(v->track_id, 7);
    EXPECT_EQ(v->points, kPoints);
    EXPECT_NEAR(v->duration_s, t.back() - t.front(), 1e-12);
    EXPECT_NEAR((v->center_in_world.head<2>() - xm).norm(), 0, 1e-9);
    EXPECT_NEAR(v->speed_m_s, v->velocity_m_s.norm(), 1e-12);
    // azimuth: degrees clockwise from north
    EXPECT_NEAR(v->direction_deg, std::atan2(v->velocity_m_s.x(), v->velocity_m_s.y()) * kRadToDeg, 1e-9);
    ASSERT_EQ(v->points_in_world.size(), size_t(kPoints));
    EXPECT_NEAR((v->points_in_world.back().head<2>() - xy.back()).norm(), 0, 1e-9);
  }
  EXPECT_NEAR((f.velocity_m_s - fit).norm(), 0, 1e-9);
  EXPECT_NEAR((e.velocity_m_s - endpoints).norm(), 0, 1e-9);
}

}  // namespace
}  // namespace rivermetry
