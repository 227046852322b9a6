// End-to-end SfM with the real COLMAP binary on the virtual river's `small` preset (CI), and on the real
// Lund photos (long: RIVERMETRY_LONG_TESTS=1).
#include "sfm/sfm_pipeline.h"

#include <cstdlib>
#include <iostream>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/config.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/ply.h"
#include "sfm/camera_network.h"
#include "sfm/colmap_model.h"
#include "sfm/evaluate.h"
#include "simulation/survey.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

bool HaveColmap() { return std::system("colmap help > /dev/null 2>&1") == 0; }

// scripts/install_deps.sh installs COLMAP: its absence fails the test (it would otherwise hide a missing
// install step), unless RIVERMETRY_SKIP_COLMAP is set.
#define RM_REQUIRE_COLMAP()                                                                \
  do {                                                                                   \
    if (!HaveColmap()) {                                                                 \
      if (std::getenv("RIVERMETRY_SKIP_COLMAP")) GTEST_SKIP() << "RIVERMETRY_SKIP_COLMAP is set, no colmap"; \
      FAIL() << "colmap is not on PATH: scripts/install_deps.sh installs it (RIVERMETRY_SKIP_COLMAP=1 skips)"; \
    }                                                                                    \
  } while (0)

// SfM of a virtual river survey folder (`GenerateSurvey`) with its GCPs, GNSS and the true interior orientation.
SfmOptions OptionsForSurvey(const std::string& survey, const std::string& out_dir) {
  SfmOptions o;
  o.images_dir = survey + "/photos";
  o.out_dir = out_dir;
  o.gcps = survey + "/gcps.csv";
  o.gcp_observations = survey + "/gcp_observations.csv";
  o.gnss_csv = survey + "/gnss.csv";
  o.camera_file = survey + "/cameras/survey_camera.yaml";
  o.crs = "EPSG:32633";
  return o;
}

// A photo-only virtual river survey of `preset` (no videos) in a fresh temporary folder; returns the folder.
std::string GeneratePhotoSurvey(const std::string& preset) {
  const std::string survey = testing::TempDir("sfm_" + preset + "_survey");
  SurveyOptions so = SurveyPreset(preset);
  so.videos = false;
  GenerateSurvey(so, survey);
  return survey;
}

TEST(SfmPipeline, SmallPresetReconstructsAndAdjustsWithRealColmap) {
  RM_REQUIRE_COLMAP();
  const std::string survey = GeneratePhotoSurvey("small");
  SfmOptions o = OptionsForSurvey(survey, testing::TempDir("sfm_small_out"));
  o.colmap.nice_increment = 0;
  // As on a survey of hundreds of photos: the GNSS CSV's positions go into COLMAP's database and each photo
  // is matched with its 5 nearest neighbours only (COLMAP's spatial matcher) instead of all 11 others.
  o.colmap.exhaustive_max_images = 6;
  o.colmap.spatial_max_neighbors = 5;
  const SfmReport r = RunSfm(o);
  EXPECT_EQ(r.colmap.matcher, "spatial (GNSS positions)");
  // At most 12 x 5 pairs, at least 30 distinct ones matched; a few (oblique against nadir) fail verification.
  EXPECT_LE(r.colmap.verified_pairs, 12u * 5u);
  EXPECT_GE(r.colmap.verified_pairs, 24u);
  EXPECT_EQ(r.registered_images, 12u);
  // Each COLMAP step's own peak memory is measured (its ru_maxrss), and the report's peak covers them.
  EXPECT_GT(r.memory_extraction_mib, 10.0);
  EXPECT_GT(r.memory_mapping_mib, 10.0);
  EXPECT_GE(r.peak_memory_mib, r.memory_matching_mib);
  EXPECT_GE(r.georef.control_points_used, 3u);
  ASSERT_GE(r.georef.check_points, 1u);
  const double gsd = r.dense.median_gsd_m;
  EXPECT_NEAR(gsd, 25.0 / 520.0, 0.015);  // flight height 25 m, f 520 px
  EXPECT_LE(r.georef.check_rmse_xy_m, 1.5 * gsd);
  EXPECT_LE(r.georef.check_rmse_z_m, 2.5 * gsd);
  EXPECT_LT(r.georef.camera_rmse_xy_m, 0.15);  // GNSS noise 3 cm

  // Outputs later stages read.
  const CameraNetwork net = ReadCameraNetwork(r.cameras_json);
  EXPECT_EQ(net.images.size(), 12u);
  EXPECT_EQ(net.crs, "EPSG:32633");
  const ColmapModel model = ReadColmapModelText(r.model_dir);
  EXPECT_EQ(model.images.size(), 12u);
  const PointCloud cloud = ReadPlyPointCloud(r.dense_ply);
  ASSERT_GT(cloud.size(), 10000u);
  ASSERT_TRUE(cloud.HasObservations());
  // Observations are the original pixels: each projects back within a pixel.
  double worst = 0;
  for (size_t i = 0; i < cloud.size(); i += 97)
    for (const auto& ob : cloud.observations[i]) {
      const NetworkImage* im = net.Find(ob.image_id);
      ASSERT_NE(im, nullptr);
      const Eigen::Vector2d uv = im->camera.Project(im->cam_from_world.Apply(cloud.xyz[i]));
      worst = std::max(worst, (uv - Eigen::Vector2d(ob.x, ob.y)).norm());
    }
  EXPECT_LT(worst, 0.01);
  // Dry ground against the true DEM.
  const DenseEvaluation ev = EvaluateSfmOnVirtualRiver(r, o, survey).dense;
  EXPECT_GT(ev.points_evaluated, 5000u);
  EXPECT_LE(ev.median_abs_dz_m, 2.0 * gsd);
  EXPECT_GE(ev.coverage, 0.7);
  EXPECT_TRUE(FileExists(o.out_dir + "/georef_report.txt"));
  EXPECT_TRUE(FileExists(o.out_dir + "/options.json"));
  EXPECT_TRUE(FileExists(o.out_dir + "/sfm_report.json"));
}

// The targets on the `reach` preset (34 photos 1600x1200, GSD 1 cm; ~4 min: RIVERMETRY_LONG_TESTS=1).
// Measured here (session 12, the demo's SIFT settings): check points 0.16 / 0.22 GSD (xy / z), dense dry ground
// median |dz| 1.02 GSD, coverage 86.3 % (COLMAP's defaults: 0.22 / 0.30 GSD, 0.99 GSD, 86 %).
TEST(SfmPipeline, ReachPresetMeetsTheSurveyTargets) {
  if (!std::getenv("RIVERMETRY_LONG_TESTS")) GTEST_SKIP() << "set RIVERMETRY_LONG_TESTS=1 (reach preset, ~4 min)";
  RM_REQUIRE_COLMAP();
  const std::string survey = GeneratePhotoSurvey("reach");
  SfmOptions o = OptionsForSurvey(survey, testing::TempDir("sfm_reach_out"));
  o.waterline_observations = survey + "/waterline_observations.csv";
  // As `rivermetry demo` runs it (apps/demo.cc, WriteVirtualRiverProject).
  o.colmap.matcher = "sequential";
  o.colmap.max_num_features = 2500;
  o.colmap.sift_first_octave = 0;
  o.colmap.sift_max_orientations = 1;
  const SfmReport r = RunSfm(o);
  EXPECT_EQ(r.registered_images, 34u);
  const SurveyTruthEvaluation e = EvaluateSfmOnVirtualRiver(r, o, survey, JoinPath(o.out_dir, "coverage.png"));
  std::cout << fmt::format("reach: GSD {:.4f} m; check points {}: {:.2f} / {:.2f} GSD; dense median |dz| {:.2f} GSD; "
                           "coverage {:.1f} % ({:.1f} % near-nadir)\n",
                           e.gsd_m, e.check_points, e.check_rmse_xy_m / e.gsd_m, e.check_rmse_z_m / e.gsd_m,
                           e.dense.median_abs_dz_m / e.gsd_m, 100 * e.dense.coverage, 100 * e.dense.coverage_nadir);
  EXPECT_NEAR(e.gsd_m, 0.0102, 0.001);
  ASSERT_GE(e.check_points, 2u);
  EXPECT_LE(e.check_rmse_xy_m, 1.5 * e.gsd_m);
  EXPECT_LE(e.check_rmse_z_m, 2.5 * e.gsd_m);
  EXPECT_LE(e.dense.median_abs_dz_m, 2.0 * e.gsd_m);
  EXPECT_GE(e.dense.coverage, 0.8);
}

// A fresh folder of `n` uniform-noise images n0.png, n1.png, ... (nothing in common between them).
std::string NoiseImages(const std::string& name, int n, int width, int height, uint64_t seed) {
  const std::string dir = testing::TempDir(name);
  cv::RNG rng(seed);
  for (int i = 0; i < n; ++i) {
    cv::Mat im(height, width, CV_8UC1);
    rng.fill(im, cv::RNG::UNIFORM, 0, 255);
    cv::imwrite(dir + "/n" + std::to_string(i) + ".png", im);
  }
  return dir;
}

TEST(SfmPipeline, ImagesThatDoNotOverlapAreAProcessingError) {
  RM_REQUIRE_COLMAP();
  const std::string dir = NoiseImages("sfm_nooverlap", 2, 320, 240, 3);
  ColmapOptions o;
  o.nice_increment = 0;
  o.max_num_features = 500;
  try {
    RunColmapReconstruction(dir, testing::TempDir("sfm_nooverlap_work"), o);
    FAIL() << "no error";
  } catch (const ProcessingError& e) {
    const std::string m = e.what();
    EXPECT_TRUE(m.find("matching") != std::string::npos || m.find("mapping") != std::string::npos) << m;
  }
}

TEST(SfmPipeline, SpatialMatcherWithoutPositionsIsAnInputErrorBeforeColmapRuns) {
  const std::string dir = NoiseImages("sfm_spatial_nogps", 3, 160, 120, 5);
  ColmapOptions o;
  o.colmap_binary = "/nonexistent/colmap";  // proves that nothing was started
  o.matcher = "spatial";
  try {
    RunColmapReconstruction(dir, testing::TempDir("sfm_spatial_nogps_work"), o, {{"n0.png", {1, 2, 3}}});
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("spatial"), std::string::npos) << m;
    EXPECT_NE(m.find("1 of 3"), std::string::npos) << m;
  }
}

TEST(SfmPipeline, MissingReferenceIsAnInputErrorBeforeColmapRuns) {
  SfmOptions o;
  o.images_dir = "x";
  o.out_dir = testing::TempDir("sfm_noref");
  EXPECT_THROW(o.Check(), InputError);
  o.gcps = "g.csv";
  EXPECT_THROW(o.Check(), InputError);  // no observation file
}

TEST(SfmPipeline, LundRealPhotosGeoreferencedFromExif) {
  RM_REQUIRE_SHARED_DATA("lund");
  if (!std::getenv("RIVERMETRY_LONG_TESTS")) GTEST_SKIP() << "set RIVERMETRY_LONG_TESTS=1 (COLMAP on 29 photos)";
  RM_REQUIRE_COLMAP();
  SfmOptions o;
  o.images_dir = shared_data_dir + "/lund/images";
  o.out_dir = testing::TempDir("sfm_lund");
  o.gnss_from_exif = true;
  o.dense = false;
  const SfmReport r = RunSfm(o);
  EXPECT_GE(r.registered_images, 27u);  // >= 90 % of 29
  EXPECT_EQ(r.georef.reference, "gnss");
  EXPECT_EQ(r.georef.cameras.size(), r.registered_images);
  EXPECT_LT(r.georef.camera_rmse_xy_m, 10.0);  // consumer GPS
}

}  // namespace
}  // namespace rivermetry
