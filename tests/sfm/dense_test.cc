#include "sfm/dense.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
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
