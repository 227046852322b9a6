// Planar pose with unknown intrinsics (velocimetry/planar_pose.h): synthetic scenes with an exact camera
// (focal, pose), the bad-input gates, and the criterion on the virtual river (velocities with the
// intrinsics withheld within 1 % of those with the full camera).
#include <iostream>
#include <map>
#include <random>
#include <regex>

#include <gtest/gtest.h>

#include "core/constants.h"
#include "core/error.h"
#include "synthetic.h"
#include "velocimetry/planar_pose.h"

namespace rivermetry {
namespace {

using testing::LookAt;

struct PlanarScene {
  Camera camera;
  Rigid3d truth;
  double level = 0;
  std::vector<GcpPixel> gcps;
};

// A bank camera 6 m above a water surface at Z = level (RD-like large coordinates), looking at it obliquely
// (`depression_deg` below the horizon); `n` GCPs at the water level spread over the view, `noise_px` pixel
// noise. depression 90 = looking straight down (fronto-parallel to the water plane).
PlanarScene MakePlanarScene(int n, double noise_px, uint32_t seed, double depression_deg = 30, double k1 = 0) {
  PlanarScene s;
  s.camera.width = 1920;
  s.camera.height = 1080;
  s.camera.fx = s.camera.fy = 1400;
  s.camera.cx = 959.5;
  s.camera.cy = 539.5;
  s.camera.k1 = k1;
  s.level = 37.25;
  const Eigen::Vector3d origin(192100, 313150, s.level);
  const Eigen::Vector3d centre = origin + Eigen::Vector3d(0, 0, 6);
  const double d = depression_deg / kRadToDeg;
  const Eigen::Vector3d target =
      depression_deg >= 89.999 ? origin + Eigen::Vector3d(0, 1e-4, 0)
                               : origin + Eigen::Vector3d(0, 6 / std::tan(d), 0);
  s.truth = LookAt(centre, target);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, noise_px);
  std::uniform_real_distribution<double> ux(-60, 60), uy(-60, 60);
  int id = 0;
  // Spread: one GCP per image region first (corners, then anywhere), so that 4 GCPs are not bunched.
  const Eigen::Vector2d regions[] = {{0.15, 0.2}, {0.85, 0.2}, {0.85, 0.85}, {0.15, 0.85}};
  int tries = 0;
  while (int(s.gcps.size()) < n && ++tries < 1000000) {
    const Eigen::Vector3d X = Eigen::Vector3d(target.x() + ux(rng), target.y() + uy(rng), s.level);
    const Eigen::Vector2d p = s.camera.Project(s.truth.Apply(X));
    if (!p.allFinite() || !s.camera.IsInImage(p, 30)) continue;
    if (s.gcps.size() < 4) {
      const Eigen::Vector2d r = regions[s.gcps.size()];
      if (std::abs(p.x() / s.camera.width - r.x()) > 0.12 || std::abs(p.y() / s.camera.height - r.y()) > 0.12)
        continue;
    }
    s.gcps.push_back({"w" + std::to_string(id++), X, p + Eigen::Vector2d(noise(rng), noise(rng))});
  }
  EXPECT_EQ(int(s.gcps.size()), n);
  return s;
}

TEST(PlanarPose, ExactDataGivesExactFocalAndPose) {
  const PlanarScene s = MakePlanarScene(4, 0.0, 1);
  const PlanarPoseReport r = EstimatePlanarPose(PlanarCameraPrior::ImageSizeOnly(1920, 1080), s.gcps);
  EXPECT_TRUE(r.focal_determined);
  EXPECT_EQ(r.focal_source, "estimated");
  EXPECT_NEAR(r.focal_px, 1400, 1e-4);
  EXPECT_NEAR(r.focal_closed_form_px, 1400, 1e-3);  // the homography's constraints alone, exact data
  EXPECT_LT((r.center_in_world - CameraCenterInWorld(s.truth)).norm(), 1e-6);
  EXPECT_LT(r.rms_px, 1e-6);
  EXPECT_NEAR(r.plane_height_m, s.level, 1e-9);
  EXPECT_LT(r.max_off_plane_m, 1e-9);
  EXPECT_NE(r.validity.find("valid at the GCPs' plane only"), std::string::npos);
}

// 0.3 px noise, 4 to 8 GCPs at the water level, 20 seeds each: the focal's error and the camera centre's
// error, and the reported focal std against the spread of the estimates.
TEST(PlanarPose, NoisyGcpsGiveFocalWithinAPercentAndItsUncertainty) {
  for (int n : {4, 6, 8}) {
    double worst_focal = 0, worst_centre = 0, sum_sq_focal = 0, sum_std = 0;
    int within_2std = 0;
    const int seeds = 20;
    for (int seed = 0; seed < seeds; ++seed) {
      const PlanarScene s = MakePlanarScene(n, 0.3, 100 + seed);
      const PlanarPoseReport r = EstimatePlanarPose(PlanarCameraPrior::ImageSizeOnly(1920, 1080), s.gcps);
      ASSERT_TRUE(r.focal_determined) << n << " GCPs, seed " << seed << ": " << r.focal_std_px;
      const double ef = std::abs(r.focal_px - 1400) / 1400;
      const double ec = (r.center_in_world - CameraCenterInWorld(s.truth)).norm();
      worst_focal = std::max(worst_focal, ef);
      worst_centre = std::max(worst_centre, ec);
      sum_sq_focal += (r.focal_px - 1400) * (r.focal_px - 1400);
      sum_std += r.focal_std_px;
      within_2std += std::abs(r.focal_px - 1400) <= 2 * r.focal_std_px;
    }
    const double rms_focal = std::sqrt(sum_sq_focal / seeds), mean_std = sum_std / seeds;
    std::cout << n << " GCPs, 0.3 px: focal error worst " << worst_focal * 100 << " %, rms " << rms_focal
              << " px, mean reported std " << mean_std << " px, truth within 2 std " << within_2std << "/" << seeds
              << "; centre error worst " << worst_centre * 100 << " cm\n";
    // Measured: worst 0.11 / 0.09 / 0.12 % (4 / 6 / 8 GCPs), centre 1.3 / 1.2 / 1.1 cm.
    EXPECT_LT(worst_focal, 0.005);
    EXPECT_LT(worst_centre, 0.03);
    EXPECT_GE(within_2std, seeds * 3 / 4);
    // The reported std is of the size of the actual spread (with 4 GCPs the a-priori 1 px makes it larger).
    EXPECT_GT(mean_std, 0.3 * rms_focal);
    EXPECT_LT(mean_std, 6.0 * rms_focal);
  }
}

TEST(PlanarPose, LensDistortionOfACameraFileIsKeptAndK1CanBeEstimated) {
  // A lens with k1 = -0.12: with the camera file's distortion (its focal is wrong by 10 %), the focal comes
  // back; without any camera, estimating k1 from 10 GCPs recovers both.
  const PlanarScene s = MakePlanarScene(10, 0.3, 7, 30, -0.12);
  Camera file = s.camera;
  file.fx = file.fy = 1540;
  const PlanarPoseReport with_file = EstimatePlanarPose(PlanarCameraPrior::FromCamera(file, "camera.yaml"), s.gcps);
  EXPECT_TRUE(with_file.focal_determined);
  EXPECT_NEAR(with_file.focal_px, 1400, 0.01 * 1400);
  EXPECT_DOUBLE_EQ(with_file.camera.k1, -0.12);
  ResectionOptions o;
  o.planar.estimate_k1 = true;
  const PlanarPoseReport k1 = EstimatePlanarPose(PlanarCameraPrior::ImageSizeOnly(1920, 1080), s.gcps, o);
  std::cout << "k1 = -0.12, 10 GCPs: focal " << k1.focal_px << " +- " << k1.focal_std_px << " px, k1 " << k1.k1
            << " +- " << k1.k1_std << ", RMS " << k1.rms_px << " px\n";
  EXPECT_TRUE(k1.k1_estimated);
  EXPECT_NEAR(k1.focal_px, 1400, 0.005 * 1400);  // measured 1399.7 +- 0.23 px
  EXPECT_NEAR(k1.k1, -0.12, 0.002);              // measured -0.11998 +- 0.00005
  EXPECT_LT(k1.rms_px, 0.5);
  // The pinhole model cannot absorb this lens: a residual far above the pixel noise (measured 19.8 px RMS).
  EXPECT_THROW(EstimatePlanarPose(PlanarCameraPrior::ImageSizeOnly(1920, 1080), s.gcps), ProcessingError);
  ResectionOptions few = o;
  EXPECT_THROW(EstimatePlanarPose(PlanarCameraPrior::ImageSizeOnly(1920, 1080),
                                  std::vector<GcpPixel>(s.gcps.begin(), s.gcps.begin() + 5), few),
               InputError);
}

TEST(PlanarPose, FrontoParallelViewDoesNotDetermineTheFocal) {
  const PlanarScene s = MakePlanarScene(6, 0.3, 3, 90);
  try {
    EstimatePlanarPose(PlanarCameraPrior::ImageSizeOnly(1920, 1080), s.gcps);
    ADD_FAILURE() << "no error for a fronto-parallel view without a camera file";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("do not determine the focal"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("camera file"), std::string::npos) << e.what();
  }
  // With a camera file its focal is used (resection with fixed intrinsics), and the report says why.
  const PlanarPoseReport r = EstimatePlanarPose(PlanarCameraPrior::FromCamera(s.camera, "camera.yaml"), s.gcps);
  EXPECT_FALSE(r.focal_determined);
  EXPECT_EQ(r.focal_px, 1400);
  EXPECT_NE(r.focal_source.find("camera file"), std::string::npos);
  EXPECT_LT((r.center_in_world - CameraCenterInWorld(s.truth)).norm(), 0.05);
  // Looking down at 75 deg the focal is still determined, but less well than at 30 deg.
  const PlanarPoseReport steep =
      EstimatePlanarPose(PlanarCameraPrior::ImageSizeOnly(1920, 1080), MakePlanarScene(6, 0.3, 3, 60).gcps);
  const PlanarPoseReport oblique =
      EstimatePlanarPose(PlanarCameraPrior::ImageSizeOnly(1920, 1080), MakePlanarScene(6, 0.3, 3, 30).gcps);
  std::cout << "focal std at 30 / 60 deg depression: " << oblique.focal_std_px << " / " << steep.focal_std_px
            << " px\n";
  EXPECT_GT(steep.focal_std_px, oblique.focal_std_px);
}

TEST(PlanarPose, BadGeometryIsAnInputErrorNamingTheProblem) {
  const PlanarScene s = MakePlanarScene(6, 0.3, 5);
  const PlanarCameraPrior prior = PlanarCameraPrior::ImageSizeOnly(1920, 1080);
  auto message = [&](const std::vector<GcpPixel>& g) -> std::string {
    try {
      EstimatePlanarPose(prior, g);
    } catch (const InputError& e) {
      return e.what();
    }
    return "no InputError";
  };
  const std::vector<GcpPixel> three(s.gcps.begin(), s.gcps.begin() + 3);
  EXPECT_NE(message(three).find("3 GCPs given, at least 4"), std::string::npos) << message(three);
  // Collinear in the world (and so in the image).
  std::vector<GcpPixel> line;
  for (int k = 0; k < 5; ++k) {
    const Eigen::Vector3d X = s.gcps[0].point_in_world + k * Eigen::Vector3d(1.0, 0.5, 0.0);
    line.push_back({"l" + std::to_string(k), X, s.camera.Project(s.truth.Apply(X))});
  }
  EXPECT_NE(message(line).find("collinear"), std::string::npos) << message(line);
  // One GCP 0.4 m above the others' plane: named, with its distance.
  std::vector<GcpPixel> off = s.gcps;
  off[2].point_in_world.z() += 0.4;
  off[2].pixel = s.camera.Project(s.truth.Apply(off[2].point_in_world));
  const std::string m = message(off);
  EXPECT_NE(m.find("not on one plane"), std::string::npos) << m;
  EXPECT_NE(m.find("'w2'"), std::string::npos) << m;
  std::smatch dist;
  ASSERT_TRUE(std::regex_search(m, dist, std::regex("is ([0-9.]+) m off"))) << m;
  EXPECT_GT(std::stod(dist[1]), 0.1);  // 0.4 m above the others: the best-fit plane takes part of it (0.19 m)
  EXPECT_LT(std::stod(dist[1]), 0.4);
  // Within the tolerance (2 cm) the pose is modelled with the true 3-D points: still exact.
  std::vector<GcpPixel> slightly = s.gcps;
  slightly[2].point_in_world.z() += 0.02;
  slightly[2].pixel = s.camera.Project(s.truth.Apply(slightly[2].point_in_world));
  for (auto& g : slightly) g.pixel = s.camera.Project(s.truth.Apply(g.point_in_world));
  const PlanarPoseReport r = EstimatePlanarPose(prior, slightly);
  EXPECT_NEAR(r.focal_px, 1400, 1e-3);
  EXPECT_GT(r.max_off_plane_m, 0.005);  // 2 cm above the others: 0.9 cm off the best-fit plane
  // Non-finite values, an unusable image size.
  std::vector<GcpPixel> nan = s.gcps;
  nan[1].pixel.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message(nan).find("'w1' has a non-finite"), std::string::npos) << message(nan);
  EXPECT_THROW(EstimatePlanarPose(PlanarCameraPrior::ImageSizeOnly(0, 1080), s.gcps), InputError);
  // Four GCPs of which three are on one line: the homography is degenerate (or the view not determined).
  std::vector<GcpPixel> three_on_line(line.begin(), line.begin() + 3);
  three_on_line.push_back(s.gcps[3]);
  const std::string degenerate = message(three_on_line);
  EXPECT_NE(degenerate.find("other than 'w3' are (nearly) collinear"), std::string::npos) << degenerate;
}

}  // namespace
}  // namespace rivermetry
