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
  o.tracker.search_margin_px = std::getenv("RM_MARGIN") ? std::atoi(std::getenv("RM_MARGIN")) : 7;
  if (std::getenv("RM_SCORE")) o.tracker.min_score = std::atof(std::getenv("RM_SCORE"));
  if (std::getenv("RM_TEMPLATE")) o.tracker.template_size_px = std::atoi(std::getenv("RM_TEMPLATE"));
  if (std::getenv("RM_TRACKER")) o.tracker.method = std::getenv("RM_TRACKER");
  o.fail_when_no_track = false;
  const PtvResult r = RunPtv(in, o);
  std::cout << r.report.ToJson().dump(1) << "\n";
  WritePtvOutputs(::rivermetry::testing::TempDir("geul_ptv"), o, r, cfg.crs, Json::object());
}

}  // namespace
}  // namespace rivermetry
