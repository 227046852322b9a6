#include "sfm/dense.h"

#include <cmath>
#include <iostream>
#include <random>
#include <set>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/constants.h"
#include "core/error.h"
#include "core/stats.h"
#include "tests/sfm/synthetic_scene.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

// Smooth non-repetitive texture (value noise, three octaves) as a function of world x, y (local metres).
double Hash(int64_t i, int64_t j) {
  uint64_t h = static_cast<uint64_t>(i) * 0x9E3779B97F4A7C15ull ^ (static_cast<uint64_t>(j) + 0x632BE59BD9B4E019ull);
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 32;
  return (h & 0xFFFF) / 65535.0;
}
double ValueNoise(double x, double y, double cell) {
  const double fx = x / cell, fy = y / cell;
  const int64_t i = static_cast<int64_t>(std::floor(fx)), j = static_cast<int64_t>(std::floor(fy));
  const double u = fx - i, v = fy - j;
  const double su = u * u * (3 - 2 * u), sv = v * v * (3 - 2 * v);
  return (1 - su) * (1 - sv) * Hash(i, j) + su * (1 - sv) * Hash(i + 1, j) + (1 - su) * sv * Hash(i, j + 1) +
         su * sv * Hash(i + 1, j + 1);
}
double Texture(double x, double y) {
  return 0.5 * ValueNoise(x, y, 0.09) + 0.3 * ValueNoise(x, y, 0.23) + 0.2 * ValueNoise(x, y, 0.7);
}

// Renders the synthetic survey's ground (GroundZ) into JPEG-free PNG files.
void RenderSurvey(const testing::SyntheticSurvey& s, const std::string& dir) {
  for (size_t i = 0; i < s.cam_from_world.size(); ++i) {
    cv::Mat im(s.camera.height, s.camera.width, CV_8UC3);
    for (int y = 0; y < im.rows; ++y)
      for (int x = 0; x < im.cols; ++x) {
        const Ray r = PixelRayInWorld(s.camera, s.cam_from_world[i], Eigen::Vector2d(x, y));
        const Eigen::Vector3d o = r.origin - s.offset;
        double t = (testing::GroundZ(o.x(), o.y()) - o.z()) / r.direction.z();
        for (int it = 0; it < 8; ++it) {
          const Eigen::Vector3d p = o + t * r.direction;
          t = (testing::GroundZ(p.x(), p.y()) - o.z()) / r.direction.z();
        }
        const Eigen::Vector3d p = o + t * r.direction;
        const double v = Texture(p.x(), p.y());
        const uint8_t g = static_cast<uint8_t>(std::clamp(30 + 200 * v, 0.0, 255.0));
        im.at<cv::Vec3b>(y, x) = cv::Vec3b(g, static_cast<uint8_t>(g * 0.9), static_cast<uint8_t>(g * 0.8));
      }
    cv::imwrite(dir + "/" + s.names[i], im);
  }
}

TEST(Dense, RecoversRenderedSurfaceWithObservations) {
  auto s = testing::MakeSyntheticSurvey(400, 0.0, 21, 0.6);
  for (auto& n : s.names) n = n.substr(0, n.size() - 4) + ".png";
  int k = 0;
  for (auto& [id, im] : s.model_true.images) im.name = s.names[k++];
  const std::string dir = testing::TempDir("sfm_dense");
  RenderSurvey(s, dir);
  const CameraNetwork net = CameraNetworkFromModel(s.model_true, "EPSG:32633", s.offset);
  DenseOptions o;
  o.downscale = 1.0;
  o.sample_step_px = 2;
  DenseReport rep;
  const PointCloud cloud = DenseReconstruct(net, s.model_true, dir, o, &rep);
  ASSERT_GT(cloud.size(), 5000u);
  ASSERT_EQ(cloud.observations.size(), cloud.size());
  ASSERT_EQ(cloud.rgb.size(), cloud.size());
  const double gsd = rep.median_gsd_m;
  EXPECT_NEAR(gsd, 40.0 / 510.0, 0.01);
  std::cerr << fmt::format("dense: {} pairs, {} candidates, {} rejected, {} points, matching {:.2f} s, fusion {:.2f} s\n", rep.pairs.size(), rep.candidate_points, rep.rejected_inconsistent, rep.fused_points, rep.seconds_matching, rep.seconds_fusion);
  std::vector<double> dz;
  double worst_reproj = 0;
  size_t multi = 0;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = cloud.xyz[i] - s.offset;
    dz.push_back(std::fabs(p.z() - testing::GroundZ(p.x(), p.y())));
    ASSERT_GE(cloud.observations[i].size(), 2u);
    multi += cloud.observations[i].size() >= 3;
    for (const auto& ob : cloud.observations[i]) {
      const NetworkImage* im = net.Find(ob.image_id);
      ASSERT_NE(im, nullptr);
      const Eigen::Vector2d uv = im->camera.Project(im->cam_from_world.Apply(cloud.xyz[i]));
      worst_reproj = std::max(worst_reproj, (uv - Eigen::Vector2d(ob.x, ob.y)).norm());
    }
  }
  std::nth_element(dz.begin(), dz.begin() + dz.size() / 2, dz.end());
  const double median_dz = dz[dz.size() / 2];
  EXPECT_LT(median_dz, 1.0 * gsd) << "median |dz| " << median_dz << " m, GSD " << gsd;
  EXPECT_LT(worst_reproj, 3.0);  // observations are the original distorted pixels of the rays
  EXPECT_GT(double(multi) / cloud.size(), 0.3);
  // Coverage: 0.5 m cells of the central area (seen by >= 2 images) that hold a point.
  int cells = 0, hit = 0;
  std::set<std::pair<int, int>> occupied;
  for (const auto& p : cloud.xyz)
    occupied.insert({static_cast<int>(std::floor((p.x() - s.offset.x()) / 0.5)),
                     static_cast<int>(std::floor((p.y() - s.offset.y()) / 0.5))});
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 36; ++j) {
      ++cells;
      hit += occupied.count({i, j});
    }
  EXPECT_GT(double(hit) / cells, 0.9);
}

// Two oblique photos side by side (12 m apart, looking the same way, 40 degrees down, 22-70 m from the
// ground): the disparity falls from ~280 px at the bottom of the image to ~90 px at the top, while the ground
// stays near a plane. Matched against the plane of their shared sparse points, the pair covers the ground
// they both see, at the accuracy of a nadir pair; without the plane prior (the whole range searched) it
// covers much less.
TEST(Dense, ObliquePairMatchedAgainstThePlaneOfItsSparsePoints) {
  auto s = testing::MakeSyntheticSurvey(600, 0.0, 4, 0.6);
  s.cam_from_world.clear();
  s.names.clear();
  for (double x : {9.0, 21.0}) {
    const Eigen::Vector3d c = s.offset + Eigen::Vector3d(x, -25.0, 20.0);
    const Eigen::Vector3d z = Eigen::Vector3d(0.0, 1.0, -std::tan(40.0 * kPi / 180.0)).normalized();
    const Eigen::Vector3d xa = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    Eigen::Matrix3d R;
    R.row(0) = xa;
    R.row(1) = z.cross(xa);
    R.row(2) = z;
    s.cam_from_world.push_back(Rigid3d::FromMatrix(R, -R * c));
    s.names.push_back("oblique_" + std::to_string(s.names.size()) + ".png");
  }
  std::mt19937 rng(4);
  testing::BuildTrueModel(&s, 0.0, &rng);
  ASSERT_GT(s.model_true.points3d.size(), 100u);
  const std::string dir = testing::TempDir("sfm_dense_oblique");
  RenderSurvey(s, dir);
  const CameraNetwork net = CameraNetworkFromModel(s.model_true, "EPSG:32633", s.offset);
  // Ground cells (0.5 m) both photos see, and the cloud's coverage and accuracy over them.
  auto evaluate = [&](const PointCloud& cloud, double* coverage, double* median_dz) {
    std::set<std::pair<int, int>> occupied;
    std::vector<double> dz;
    for (const auto& p : cloud.xyz) {
      const Eigen::Vector3d q = p - s.offset;
      occupied.insert({static_cast<int>(std::floor(q.x() / 0.5)), static_cast<int>(std::floor(q.y() / 0.5))});
      dz.push_back(std::fabs(q.z() - testing::GroundZ(q.x(), q.y())));
    }
    int seen = 0, hit = 0;
    for (int i = -40; i < 120; ++i)
      for (int j = -60; j < 160; ++j) {
        const double x = (i + 0.5) * 0.5, y = (j + 0.5) * 0.5;
        const Eigen::Vector3d w = s.offset + Eigen::Vector3d(x, y, testing::GroundZ(x, y));
        bool both = true;
        for (const auto& pose : s.cam_from_world) {
          const Eigen::Vector3d pc = pose.Apply(w);
          const Eigen::Vector2d px = s.camera.Project(pc);
          both = both && pc.z() > 0 && px.allFinite() && s.camera.IsInImage(px, 10.0);
        }
        if (!both) continue;
        ++seen;
        hit += occupied.count({i, j});
      }
    *coverage = seen ? double(hit) / seen : 0.0;
    *median_dz = dz.empty() ? 1e9 : Median(dz);
  };
  DenseOptions o;
  o.downscale = 1.0;
  DenseReport rep;
  const PointCloud cloud = DenseReconstruct(net, s.model_true, dir, o, &rep);
  ASSERT_EQ(rep.pairs.size(), 1u);
  EXPECT_TRUE(rep.pairs[0].plane_prior);
  double coverage = 0, median_dz = 0;
  evaluate(cloud, &coverage, &median_dz);
  DenseOptions flat = o;
  flat.plane_prior = false;
  DenseReport rep_flat;
  const PointCloud cloud_flat = DenseReconstruct(net, s.model_true, dir, flat, &rep_flat);
  ASSERT_EQ(rep_flat.pairs.size(), 1u);
  EXPECT_FALSE(rep_flat.pairs[0].plane_prior);
  double coverage_flat = 0, median_dz_flat = 0;
  evaluate(cloud_flat, &coverage_flat, &median_dz_flat);
  std::cout << fmt::format("oblique pair: plane prior {} points, coverage {:.1f} %, median |dz| {:.3f} m; whole range "
                           "{} points, coverage {:.1f} %, median |dz| {:.3f} m (GSD {:.3f} m)\n",
                           cloud.size(), 100 * coverage, median_dz, cloud_flat.size(), 100 * coverage_flat,
                           median_dz_flat, rep.median_gsd_m);
  // Measured: 86.3 % at median |dz| 0.025 m (GSD 0.087 m); without the plane prior 68.5 % at 0.034 m.
  EXPECT_GT(coverage, 0.8);
  EXPECT_LT(median_dz, 0.5 * rep.median_gsd_m);
  EXPECT_LT(coverage_flat, coverage - 0.1);
}

TEST(Dense, BadOptionsAndMissingImagesAreErrors) {
  DenseOptions o;
  o.downscale = 0;
  EXPECT_THROW(o.Check(), InputError);
  o = DenseOptions();
  o.block_size = 4;
  EXPECT_THROW(o.Check(), InputError);
  auto s = testing::MakeSyntheticSurvey(200, 0.0, 3);
  const CameraNetwork net = CameraNetworkFromModel(s.model_true, "", s.offset);
  EXPECT_THROW(DenseReconstruct(net, s.model_true, testing::TempDir("sfm_dense_empty"), DenseOptions(), nullptr),
               InputError);
}

}  // namespace
}  // namespace rivermetry
