#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/constants.h"
#include "core/error.h"
#include "synthetic.h"
#include "velocimetry/ncc.h"
#include "velocimetry/resection.h"

namespace rivermetry {
namespace {

using testing::LookAt;
using testing::Texture;

cv::Mat Shift(const cv::Mat& img, double dx, double dy) {
  cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
  cv::Mat out;
  cv::warpAffine(img, out, m, img.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
  return out;
}

class NccSubpixel : public ::testing::TestWithParam<const char*> {};

TEST_P(NccSubpixel, RecoversKnownSubpixelShift) {
  const SubpixelMethod method = ParseSubpixelMethod(GetParam());
  const cv::Mat a = Texture(200, 200, 7, 2.5);
  const double tol = method == SubpixelMethod::kCentroid ? 0.45 : (method == SubpixelMethod::kGaussian ? 0.13 : 0.1);
  for (const auto& d : {Eigen::Vector2d(2.3, -1.7), Eigen::Vector2d(-4.6, 3.25), Eigen::Vector2d(0.5, 0.5)}) {
    const cv::Mat b = Shift(a, d.x(), d.y());
    double err_sum = 0;
    int n = 0;
    for (int y = 60; y <= 140; y += 20)
      for (int x = 60; x <= 140; x += 20) {
        cv::Mat t;
        ASSERT_TRUE(ExtractTemplate(a, cv::Point2d(x, y), 11, &t));
        const NccMatch m = MatchTemplateNcc(b, t, cv::Point2d(x, y), 7, method);
        ASSERT_TRUE(m.ok);
        EXPECT_GT(m.score, 0.9);
        err_sum += std::hypot(m.center.x - (x + d.x()), m.center.y - (y + d.y()));
        ++n;
      }
    EXPECT_LT(err_sum / n, tol) << GetParam() << " shift " << d.transpose();
  }
}
INSTANTIATE_TEST_SUITE_P(Methods, NccSubpixel, ::testing::Values("parabola", "gaussian", "centroid"));

TEST(Ncc, BorderPeakAndUniformTemplate) {
  const cv::Mat a = Texture(200, 200, 3);
  const cv::Mat b = Shift(a, 12, 0);  // beyond the +-7 px search
  cv::Mat t;
  ASSERT_TRUE(ExtractTemplate(a, cv::Point2d(100, 100), 11, &t));
  const NccMatch m = MatchTemplateNcc(b, t, cv::Point2d(100, 100), 7, SubpixelMethod::kParabola);
  EXPECT_FALSE(m.ok && std::abs(m.center.x - 112) < 0.5);
  const cv::Mat flat(50, 50, CV_8U, cv::Scalar(128));
  ASSERT_TRUE(ExtractTemplate(flat, cv::Point2d(25, 25), 11, &t));
  EXPECT_LT(TemplateStdDev(t), 1e-9);
  EXPECT_FALSE(ExtractTemplate(flat, cv::Point2d(2, 25), 11, &t));
  EXPECT_THROW(ParseSubpixelMethod("cubic"), InputError);
}

struct ResectionScene {
  Camera camera;
  Rigid3d truth;
  std::vector<GcpPixel> gcps;
};

ResectionScene MakeResectionScene(double noise_px, uint32_t seed, bool low_relief) {
  ResectionScene s;
  s.camera.width = 1920;
  s.camera.height = 1080;
  s.camera.fx = s.camera.fy = 1550;
  s.camera.cx = 960;
  s.camera.cy = 540;
  s.camera.k1 = -0.35;
  s.camera.k2 = 0.05;
  const Eigen::Vector3d origin(192100, 313150, 138);  // RD-like large coordinates
  s.truth = LookAt(origin + Eigen::Vector3d(-2, -8, 5), origin + Eigen::Vector3d(4, 8, 0));
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, noise_px);
  std::uniform_real_distribution<double> ux(-4, 12), uy(2, 16), uz(0, low_relief ? 0.3 : 1.5);
  int id = 0;
  while (s.gcps.size() < 8) {
    const Eigen::Vector3d X = origin + Eigen::Vector3d(ux(rng), uy(rng), uz(rng));
    const Eigen::Vector2d p = s.camera.Project(s.truth.Apply(X));
    if (!p.allFinite() || !s.camera.IsInImage(p, 20)) continue;
    s.gcps.push_back({"g" + std::to_string(id++), X, p + Eigen::Vector2d(n(rng), n(rng))});
  }
  return s;
}

TEST(Resection, RecoversPoseWithinCentimetresAndRejectsABadGcp) {
  for (bool low_relief : {false, true}) {
    ResectionScene s = MakeResectionScene(0.3, 11, low_relief);
    s.gcps[3].pixel += Eigen::Vector2d(25, -18);  // a mis-clicked GCP
    const ResectionReport r = ResectCamera(s.camera, s.gcps);
    const Eigen::Vector3d truth_center = CameraCenterInWorld(s.truth);
    EXPECT_LT((r.center_in_world - truth_center).norm(), 0.05) << "low relief " << low_relief;
    EXPECT_FALSE(r.inlier[3]);
    EXPECT_EQ(r.num_inliers, 7);
    EXPECT_LT(r.rms_px, 0.6);
    EXPECT_GT(r.residual_px[3], 20);
    // The reported precision is of the order of the real error and non-zero.
    EXPECT_GT(r.center_std_m.norm(), 1e-4);
    EXPECT_LT(r.center_std_m.norm(), 0.1);
    const double angle = r.cam_from_world.rotation.angularDistance(s.truth.rotation) * 180 / kPi;
    EXPECT_LT(angle, 0.1);
  }
}

TEST(Resection, ExactDataGivesExactPose) {
  ResectionScene s = MakeResectionScene(0.0, 5, false);
  const ResectionReport r = ResectCamera(s.camera, s.gcps);
  EXPECT_LT((r.center_in_world - CameraCenterInWorld(s.truth)).norm(), 1e-5);
  EXPECT_LT(r.rms_px, 1e-4);
  EXPECT_EQ(r.num_inliers, 8);
  EXPECT_EQ(r.redundancy, 10);
}

TEST(Resection, BadGeometryIsAnInputError) {
  ResectionScene s = MakeResectionScene(0.3, 2, false);
  std::vector<GcpPixel> three(s.gcps.begin(), s.gcps.begin() + 3);
  EXPECT_THROW(ResectCamera(s.camera, three), InputError);
  // Collinear GCPs along a line in the world.
  std::vector<GcpPixel> line;
  const Eigen::Vector3d a = s.gcps[0].point_in_world, b = s.gcps[1].point_in_world;
  for (int i = 0; i < 6; ++i) {
    const Eigen::Vector3d X = a + (b - a) * (i / 5.0);
    line.push_back({"l" + std::to_string(i), X, s.camera.Project(s.truth.Apply(X))});
  }
  EXPECT_THROW(ResectCamera(s.camera, line), InputError);
  // Pixels that fit no pose: ProcessingError from the RMS gate.
  std::vector<GcpPixel> garbage = s.gcps;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0, 1000);
  for (auto& g : garbage) g.pixel = Eigen::Vector2d(u(rng) + 100, u(rng) * 0.9);
  EXPECT_THROW(ResectCamera(s.camera, garbage), ProcessingError);
}

}  // namespace
}  // namespace rivermetry

namespace rivermetry {
namespace {

TEST(Ncc, DirectSurfaceMatchesOpenCv) {
  // MatchTemplateNcc uses its own NCC for small windows; it must agree with cv::matchTemplate.
  const cv::Mat a = testing::Texture(120, 120, 21, 1.2);
  cv::Mat t;
  ASSERT_TRUE(ExtractTemplate(a, cv::Point2d(60.3, 58.7), 11, &t));
  for (int margin : {7, 30}) {  // 7: direct path, 30: OpenCV path
    const NccMatch m = MatchTemplateNcc(a, t, cv::Point2d(60, 59), margin, SubpixelMethod::kParabola);
    ASSERT_TRUE(m.ok);
    EXPECT_NEAR(m.center.x, 60.3, 0.1);
    EXPECT_NEAR(m.center.y, 58.7, 0.1);
    cv::Mat ref;
    const int x0 = 60 - 5 - margin, y0 = 59 - 5 - margin, w = 11 + 2 * margin;
    cv::matchTemplate(a(cv::Rect(x0, y0, w, w)), t, ref, cv::TM_CCOEFF_NORMED);
    double mx;
    cv::minMaxLoc(ref, nullptr, &mx);
    EXPECT_NEAR(m.score, mx, 1e-4);
  }
}

}  // namespace
}  // namespace rivermetry
