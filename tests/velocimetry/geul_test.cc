// Real data: the Geul bank-camera video with six surveyed GCPs (pyorc example, ../shared/data/geul).
#include <iostream>

#include <gtest/gtest.h>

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
  WritePtvOutputs(::rivermetry::testing::TempDir("geul_ptv"), o, r, cfg.crs, Json::object());
}

}  // namespace
}  // namespace rivermetry
