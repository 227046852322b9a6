#include "core/camera.h"

#include <cmath>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

Camera DistortedCamera() {
  Camera c;
  c.width = 1920;
  c.height = 1080;
  c.fx = 1551.26;
  c.fy = 1549.80;
  c.cx = 961.3;
  c.cy = 538.7;
  c.k1 = -0.28;
  c.k2 = 0.061;
  c.k3 = -0.0021;
  c.p1 = 0.0007;
  c.p2 = -0.0004;
  return c;
}

std::vector<Eigen::Vector2d> PixelGrid(const Camera& c, int n = 15) {
  std::vector<Eigen::Vector2d> g;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      g.emplace_back((c.width - 1) * i / double(n - 1), (c.height - 1) * j / double(n - 1));
  return g;
}

TEST(Camera, ProjectionMatchesOpenCvProjectPoints) {
  const Camera cam = DistortedCamera();
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  std::vector<cv::Point3d> pts;
  for (int i = 0; i < 200; ++i) pts.emplace_back(u(rng) * 5, u(rng) * 3, 5.0 + 3 * std::abs(u(rng)));
  cv::Mat K = (cv::Mat_<double>(3, 3) << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  cv::Mat D = (cv::Mat_<double>(1, 5) << cam.k1, cam.k2, cam.p1, cam.p2, cam.k3);
  std::vector<cv::Point2d> ref;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D, ref);
  for (size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector2d p = cam.Project({pts[i].x, pts[i].y, pts[i].z});
    EXPECT_NEAR(p.x(), ref[i].x, 1e-9);
    EXPECT_NEAR(p.y(), ref[i].y, 1e-9);
  }
}

TEST(Camera, KnownPinholeProjection) {
  Camera c;
  c.width = 100; c.height = 80; c.fx = 50; c.fy = 40; c.cx = 49.5; c.cy = 39.5;
  const Eigen::Vector2d p = c.Project({1.0, -2.0, 4.0});
  EXPECT_DOUBLE_EQ(p.x(), 49.5 + 50 * 0.25);
  EXPECT_DOUBLE_EQ(p.y(), 39.5 - 40 * 0.5);
  EXPECT_TRUE(std::isnan(c.Project({0, 0, -1}).x())) << "points behind the camera must not project";
}

TEST(Camera, UnprojectInvertsProjectAcrossTheImage) {
  const Camera cam = DistortedCamera();
  for (const auto& px : PixelGrid(cam)) {
    const Eigen::Vector3d ray = cam.PixelToRay(px);
    EXPECT_NEAR(ray.norm(), 1.0, 1e-12);
    const Eigen::Vector2d back = cam.Project(3.7 * ray);
    EXPECT_NEAR((back - px).norm(), 0.0, 1e-9) << px.transpose();
  }
}

// The Geul camera's published coefficients (k1 = -0.3562, k2 = 0.0482): the radial polynomial peaks at a
// distorted radius of ~0.70 while the image corner lies at ~0.71, so the corners have no inverse. Undistort
// must say so instead of returning a wrong ray.
TEST(Camera, UndistortReportsPixelsOutsideTheInvertibleRegion) {
  Camera c;
  c.width = 1920; c.height = 1080; c.fx = c.fy = 1551.26; c.cx = 960; c.cy = 540; c.k1 = -0.3562; c.k2 = 0.0482;
  bool ok = true;
  c.PixelToRay({0, 0}, &ok);
  EXPECT_FALSE(ok);
  c.PixelToRay({960, 540}, &ok);
  EXPECT_TRUE(ok);
  const Eigen::Vector2d mid(300, 200);
  const Eigen::Vector3d r = c.PixelToRay(mid, &ok);
  EXPECT_TRUE(ok);
  EXPECT_NEAR((c.Project(r) - mid).norm(), 0, 1e-9);
}

TEST(Camera, UndistortPixelMatchesOpenCvUndistortPoints) {
  const Camera cam = DistortedCamera();
  cv::Mat K = (cv::Mat_<double>(3, 3) << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  cv::Mat D = (cv::Mat_<double>(1, 5) << cam.k1, cam.k2, cam.p1, cam.p2, cam.k3);
  std::vector<cv::Point2d> in, out;
  for (const auto& p : PixelGrid(cam, 9)) in.emplace_back(p.x() * 0.8 + 100, p.y() * 0.8 + 50);
  // OpenCV's iterative undistortion (more iterations than the default 5 for a tight reference)
  cv::undistortPoints(in, out, K, D, cv::noArray(), K,
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-15));
  for (size_t i = 0; i < in.size(); ++i) {
    const Eigen::Vector2d u = cam.UndistortPixel({in[i].x, in[i].y});
    EXPECT_NEAR(u.x(), out[i].x, 1e-6);
    EXPECT_NEAR(u.y(), out[i].y, 1e-6);
  }
}

TEST(Camera, OpenCvYamlRoundTripIsExact) {
  const std::string dir = testing::TempDir("camera_yaml");
  const Camera cam = DistortedCamera();
  WriteOpenCvCameraYaml(cam, dir + "/cam.yaml");
  const Camera back = ReadOpenCvCameraYaml(dir + "/cam.yaml");
  EXPECT_EQ(back.width, cam.width);
  EXPECT_EQ(back.height, cam.height);
  for (const auto& px : PixelGrid(cam)) {
    const Eigen::Vector3d r = cam.PixelToRay(px);
    EXPECT_NEAR((back.Project(r) - px).norm(), 0.0, 1e-9);
  }
  EXPECT_DOUBLE_EQ(back.k1, cam.k1);
  EXPECT_DOUBLE_EQ(back.k3, cam.k3);
}

TEST(Camera, ReadsOpenCvYamlWrittenByOpenCvWithFourCoefficients) {
  const std::string dir = testing::TempDir("camera_yaml4");
  {
    cv::FileStorage fs(dir + "/c.yml", cv::FileStorage::WRITE);
    fs << "image_width" << 1280 << "image_height" << 720;
    fs << "camera_matrix" << (cv::Mat_<double>(3, 3) << 944.44, 0, 632.79, 0, 943.94, 333.35, 0, 0, 1);
    fs << "distortion_coefficients" << (cv::Mat_<double>(1, 4) << 0.0426, -0.1495, -0.0079, 0.0005);
  }
  const Camera c = ReadOpenCvCameraYaml(dir + "/c.yml");
  EXPECT_DOUBLE_EQ(c.fx, 944.44);
  EXPECT_DOUBLE_EQ(c.cy, 333.35);
  EXPECT_DOUBLE_EQ(c.p1, -0.0079);
  EXPECT_DOUBLE_EQ(c.k3, 0.0);
}

TEST(Camera, BadOpenCvYamlNamesTheProblem) {
  const std::string dir = testing::TempDir("camera_yaml_bad");
  WriteFileAtomic(dir + "/nok.yml", "%YAML:1.0\n---\nimage_width: 10\nimage_height: 10\n");
  try {
    ReadOpenCvCameraYaml(dir + "/nok.yml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("camera_matrix"), std::string::npos) << e.what();
  }
  WriteFileAtomic(dir + "/neg.yml",
                  "%YAML:1.0\n---\nimage_width: 10\nimage_height: 10\ncamera_matrix: !!opencv-matrix\n"
                  "   rows: 3\n   cols: 3\n   dt: d\n   data: [ -5., 0., 5., 0., 5., 5., 0., 0., 1. ]\n");
  try {
    ReadOpenCvCameraYaml(dir + "/neg.yml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("fx"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadOpenCvCameraYaml(dir + "/missing.yml"), InputError);
}

TEST(Camera, ColmapModelsRoundTrip) {
  struct Case { std::string model; std::vector<double> params; };
  const std::vector<Case> cases = {
      {"SIMPLE_PINHOLE", {1200.5, 640.5, 360.5}},
      {"PINHOLE", {1200.5, 1199.25, 640.25, 360.75}},
      {"SIMPLE_RADIAL", {1200.5, 640.5, 360.5, -0.05}},
      {"RADIAL", {1200.5, 640.5, 360.5, -0.05, 0.01}},
      {"OPENCV", {1200.5, 1199.0, 640.5, 360.5, -0.05, 0.01, 0.001, -0.0005}},
  };
  for (const auto& c : cases) {
    const Camera cam = CameraFromColmap(c.model, 1280, 720, c.params);
    std::string model;
    std::vector<double> params;
    CameraToColmap(cam, &model, &params);
    EXPECT_EQ(model, c.model);
    ASSERT_EQ(params.size(), c.params.size());
    for (size_t i = 0; i < params.size(); ++i) EXPECT_NEAR(params[i], c.params[i], 1e-12) << c.model << " #" << i;
    const Camera again = ParseColmapCameraLine(FormatColmapCameraLine(cam, 3));
    for (const auto& px : PixelGrid(cam, 7))
      EXPECT_NEAR((again.Project(cam.PixelToRay(px)) - px).norm(), 0.0, 1e-9);
  }
}

TEST(Camera, ColmapPixelConventionIsShiftedByHalfAPixel) {
  // COLMAP: principal point of a centred 1280x720 camera is (640, 360); rivermetry: (639.5, 359.5).
  const Camera c = CameraFromColmap("SIMPLE_PINHOLE", 1280, 720, {1000, 640, 360});
  EXPECT_DOUBLE_EQ(c.cx, 639.5);
  EXPECT_DOUBLE_EQ(c.cy, 359.5);
}

TEST(Camera, ColmapRejectsWhatItCannotRepresent) {
  Camera c = DistortedCamera();  // has k3
  std::string m;
  std::vector<double> p;
  EXPECT_THROW(CameraToColmap(c, &m, &p), InputError);
  EXPECT_THROW(CameraFromColmap("FISHEYE_MAGIC", 10, 10, {1, 2, 3}), InputError);
  EXPECT_THROW(CameraFromColmap("PINHOLE", 10, 10, {1, 2, 3}), InputError);
  EXPECT_THROW(ParseColmapCameraLine("1 PINHOLE 640 480 500 abc 320 240"), InputError);
}

TEST(Camera, InteriorOrientationConversionsRoundTripWithin1e9Px) {
  InteriorOrientation io;
  io.principal_distance_mm = 8.5;
  io.xp_mm = 0.031;
  io.yp_mm = -0.017;
  io.sensor_width_mm = 13.2;
  io.sensor_height_mm = 8.8;
  io.width_px = 5472;
  io.height_px = 3648;
  io.a1 = -2.1e-3;
  io.a2 = 1.3e-5;
  io.a3 = -4.0e-8;
  io.r0_mm = 5.0;
  io.b1 = 1.2e-5;
  io.b2 = -3.4e-5;
  io.c1 = 2.0e-4;
  io.c2 = -1.5e-4;
  const Camera cam = CameraFromInteriorOrientation(io);
  // Independent forward evaluation of the mm model for points across the image.
  const double px = io.sensor_width_mm / io.width_px, py = io.sensor_height_mm / io.height_px;
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d P(-0.7 + 0.03 * i, 0.45 - 0.018 * i, 1.0);
    const double c = io.principal_distance_mm;
    const double x = c * P.x() / P.z(), y = -c * P.y() / P.z();
    const double r2 = x * x + y * y, r02 = io.r0_mm * io.r0_mm;
    const double drr = io.a1 * (r2 - r02) + io.a2 * (r2 * r2 - r02 * r02) + io.a3 * (r2 * r2 * r2 - r02 * r02 * r02);
    const double x1 = x + x * drr + io.b1 * (r2 + 2 * x * x) + 2 * io.b2 * x * y;
    const double y1 = y + y * drr + io.b2 * (r2 + 2 * y * y) + 2 * io.b1 * x * y;
    const double x2 = x1 + io.c1 * x1 + io.c2 * y1, y2 = y1;
    const double u = 0.5 * (io.width_px - 1) + (io.xp_mm + x2) / px;
    const double v = 0.5 * (io.height_px - 1) - (io.yp_mm + y2) / py;
    const Eigen::Vector2d p = cam.Project(P);
    EXPECT_NEAR(p.x(), u, 1e-9);
    EXPECT_NEAR(p.y(), v, 1e-9);
  }
  const InteriorOrientation back = InteriorOrientationFromCamera(cam, io.sensor_width_mm, io.sensor_height_mm, io.r0_mm);
  EXPECT_NEAR(back.principal_distance_mm, io.principal_distance_mm, 1e-12);
  EXPECT_NEAR(back.a1, io.a1, 1e-15);
  EXPECT_NEAR(back.a2, io.a2, 1e-17);
  EXPECT_NEAR(back.a3, io.a3, 1e-19);
  EXPECT_NEAR(back.b1, io.b1, 1e-16);
  EXPECT_NEAR(back.b2, io.b2, 1e-16);
  EXPECT_NEAR(back.c1, io.c1, 1e-14);
  EXPECT_NEAR(back.c2, io.c2, 1e-14);
  EXPECT_NEAR(back.xp_mm, io.xp_mm, 1e-12);
  EXPECT_NEAR(back.yp_mm, io.yp_mm, 1e-12);
  // File round trip, then projections agree within 1e-9 px.
  const std::string dir = testing::TempDir("io_yaml");
  WriteInteriorOrientationYaml(back, dir + "/io.yaml");
  const Camera again = ReadCameraFile(dir + "/io.yaml");
  for (const auto& pxl : PixelGrid(cam, 11))
    EXPECT_NEAR((again.Project(cam.PixelToRay(pxl)) - pxl).norm(), 0.0, 1e-9);
}

TEST(Camera, OpenCvCameraToInteriorOrientationAndBackIsExact) {
  Camera cam = DistortedCamera();
  const InteriorOrientation io = InteriorOrientationFromCamera(cam, 6.17, 3.47, 1.5);
  const Camera back = CameraFromInteriorOrientation(io);
  for (const auto& px : PixelGrid(cam)) EXPECT_NEAR((back.Project(cam.PixelToRay(px)) - px).norm(), 0.0, 1e-9);
}

TEST(Camera, InteriorOrientationYamlWrongTypeIsNamed) {
  const std::string dir = testing::TempDir("io_bad");
  WriteFileAtomic(dir + "/io.yaml", "principal_distance_mm: eight\nsensor_width_mm: 6\nsensor_height_mm: 4\nwidth_px: 600\nheight_px: 400\n");
  try {
    ReadInteriorOrientationYaml(dir + "/io.yaml");
    FAIL();
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("principal_distance_mm"), std::string::npos) << m;
    EXPECT_NE(m.find("eight"), std::string::npos) << m;
  }
}

}  // namespace
}  // namespace rivermetry
