// Real data: the Geul bank-camera video with six surveyed GCPs (pyorc example, ../shared/data/geul).
#include <algorithm>
#include <cmath>
#include <iostream>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/videoio.hpp>

#include "core/constants.h"
#include "core/geometry.h"
#include "core/stats.h"

#include "core/config.h"
#include "tests/test_util.h"
#include "velocimetry/ptv.h"
#include "velocimetry/pyorc_config.h"
#include "velocimetry/resection.h"
#include "velocimetry/search_mask.h"

namespace rivermetry {
namespace {

TEST(Geul, ResectionFromSixGcpsWithTheGivenIntrinsics) {
  RM_REQUIRE_SHARED_DATA("geul");
  const PyorcCameraConfig cfg = ReadPyorcCameraConfig(shared_data_dir + "/geul/dk_cam_config.json");
  ASSERT_EQ(cfg.gcps.size(), 6u);
  EXPECT_NEAR(cfg.camera.fx, 1551.26, 0.01);
  EXPECT_NEAR(cfg.camera.k1, -0.3562, 1e-4);
  EXPECT_NEAR(cfg.water_level_m, 138.27, 1e-9);
  EXPECT_EQ(cfg.crs, "EPSG:28992");
  ASSERT_EQ(cfg.bbox_polygon.size(), 4u);
  ResectionOptions all;
  all.reject_outliers = false;
  all.max_rms_px = 20;
  const ResectionReport r_all = ResectCamera(cfg.camera, cfg.gcps, all);
  const ResectionReport r = ResectCamera(cfg.camera, cfg.gcps);
  for (const auto* rep : {&r_all, &r}) {
    std::cout << "geul resection (" << rep->num_inliers << " of 6 GCPs, start " << rep->start_solver << "): RMS "
              << rep->rms_px << " px, centre " << rep->center_in_world.transpose() << " +- "
              << rep->center_std_m.transpose() << " m, residuals px:";
    for (double v : rep->residual_px) std::cout << " " << v;
    std::cout << "\n";
  }
  // The camera stands on the bank above the water, a few metres from the GCPs.
  EXPECT_GT(r.center_in_world.z(), cfg.water_level_m + 1.0);
  EXPECT_LT(r.center_in_world.z(), cfg.water_level_m + 20.0);
  EXPECT_LT(r.rms_px, 5.0);  // hand-clicked GCPs on a 1080p frame with pyorc's fitted lens
  EXPECT_LT((r.center_in_world - r_all.center_in_world).norm(), 1.0);
}

}  // namespace
}  // namespace rivermetry

namespace rivermetry {
namespace {

TEST(Geul, PtvOnTheRealVideo) {
  RM_REQUIRE_SHARED_DATA("geul");
  const PyorcCameraConfig cfg = ReadPyorcCameraConfig(shared_data_dir + "/geul/dk_cam_config.json");
  PtvInputs in;
  in.camera = cfg.camera;
  in.cam_from_world = ResectCamera(cfg.camera, cfg.gcps).cam_from_world;
  in.water_plane_in_world = Plane::Horizontal(cfg.water_level_m);
  SearchMaskOptions mo;
  mo.water_level_m = cfg.water_level_m;
  in.search_mask = MaskFromWaterPolygon(cfg.camera, in.cam_from_world, cfg.bbox_polygon, mo);
  PtvOptions o;
  o.frames.path = shared_data_dir + "/geul/dk_control.mp4";
  // Rippled shallow water at 10 fps changes quickly: a larger template, a wider search and a lower
  // score threshold than the paper's defaults (which keep ~1 track on this 1 s clip).
  o.tracker.template_size_px = 21;
  o.tracker.search_margin_px = 10;
  o.tracker.min_score = 0.4;
  // The surface pattern itself is tracked here (no floating particles): it changes frame to frame, so
  // templates follow it (paper style), and a 10-frame median is no static background.
  o.tracker.template_update = "previous";
  o.background = "off";
  const PtvResult r = RunPtv(in, o);
  const PtvReport& rep = r.report;
  std::cout << "geul PTV: " << rep.frames.frames_delivered << " frames, " << rep.tracks_total << " tracks, "
            << rep.tracks_kept << " kept, speed median " << rep.speed_median_m_s << " m/s (p10 " << rep.speed_p10_m_s
            << ", p90 " << rep.speed_p90_m_s << "), main direction " << rep.main_direction_deg << " deg\n";
  EXPECT_EQ(rep.frames.frames_delivered, 10);
  EXPECT_GE(rep.tracks_kept, 5);
  // Plausible for this small stream: decimetres per second.
  EXPECT_GT(rep.speed_median_m_s, 0.05);
  EXPECT_LT(rep.speed_median_m_s, 1.5);

  // Independent check of what the tracker follows: OpenCV's dense Farneback flow between consecutive
  // frames, sampled along every kept track and georeferenced on the same water plane, must give the same
  // velocity. (It does: the texture here is ripples without floating tracers, and both methods see it
  // move at ~0.2 m/s towards 10-25 deg azimuth, 40-50 deg off the bank line at 332 deg; docs/velocimetry.md.)
  // Measured: speed ratio 1.12, direction difference 14.5 deg (median over the 10 kept tracks).
  std::vector<cv::Mat> gray;
  {
    cv::VideoCapture cap(o.frames.path);
    cv::Mat f;
    while (cap.read(f)) {
      cv::Mat g;
      cv::cvtColor(f, g, cv::COLOR_BGR2GRAY);
      gray.push_back(g);
    }
  }
  ASSERT_EQ(gray.size(), 10u);
  std::vector<cv::Mat> flows(gray.size() - 1);
  for (size_t i = 0; i + 1 < gray.size(); ++i)
    cv::calcOpticalFlowFarneback(gray[i], gray[i + 1], flows[i], 0.5, 4, 21, 5, 7, 1.5, 0);
  auto on_water = [&](const Eigen::Vector2d& px) {
    return IntersectRayPlane(PixelRayInWorld(in.camera, in.cam_from_world, px), in.water_plane_in_world).point;
  };
  std::vector<double> speed_ratio, direction_diff;
  for (size_t t = 0; t < r.tracks.size(); ++t) {
    const TrackVelocity& v = r.velocities[t];
    if (!v.rejected_by.empty()) continue;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    int steps = 0;
    for (const TrackPoint& p : r.tracks[t].points) {
      if (p.seq + 1 >= int(gray.size())) continue;
      const int x = int(std::lround(p.pixel.x())), y = int(std::lround(p.pixel.y()));
      std::vector<double> fx, fy;  // median flow in a 9x9 window around the track point
      for (int dy = -4; dy <= 4; ++dy)
        for (int dx = -4; dx <= 4; ++dx) {
          const cv::Vec2f f = flows[p.seq].at<cv::Vec2f>(std::clamp(y + dy, 0, 1079), std::clamp(x + dx, 0, 1919));
          fx.push_back(f[0]);
          fy.push_back(f[1]);
        }
      const Eigen::Vector2d flow(Median(fx), Median(fy));
      const Eigen::Vector3d a = on_water(p.pixel), b = on_water(p.pixel + flow);
      sum += (b - a).head<2>() * rep.frames.effective_frame_rate_hz;
      ++steps;
    }
    ASSERT_GT(steps, 0);
    const Eigen::Vector2d dense = sum / steps;
    speed_ratio.push_back(dense.norm() / v.speed_m_s);
    const double az = std::atan2(dense.x(), dense.y()) * 180 / kPi;
    direction_diff.push_back(std::abs(std::remainder(az - v.direction_deg, 360.0)));
  }
  const double ratio = Median(speed_ratio), ddir = Median(direction_diff);
  std::cout << "geul dense-flow check over " << speed_ratio.size() << " kept tracks: speed ratio (Farneback / PTV) "
            << "median " << ratio << ", direction difference median " << ddir << " deg\n";
  EXPECT_NEAR(ratio, 1.0, 0.25);
  EXPECT_LT(ddir, 20.0);
  WritePtvOutputs(::rivermetry::testing::TempDir("geul_ptv"), o.ToJson(), r, cfg.crs, Json::object());
}

}  // namespace
}  // namespace rivermetry
