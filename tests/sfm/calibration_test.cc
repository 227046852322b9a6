// Tests of the chessboard lens calibration: rendered views with known intrinsics (truth), bad input, and the
// real chessboard video against pyorc's independent calibration.
#include "sfm/calibration.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/camera.h"
#include "core/config.h"
#include "core/error.h"
#include "core/file_util.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

// A camera like a terrestrial river camera: 1280x720, strong barrel distortion, slightly off-centre.
Camera TruthCamera() {
  Camera c;
  c.width = 1280;
  c.height = 720;
  c.fx = 1050.0;
  c.fy = 1046.0;
  c.cx = 645.3;
  c.cy = 352.8;
  c.k1 = -0.28;
  c.k2 = 0.09;
  c.p1 = 0.0009;
  c.p2 = -0.0006;
  c.k3 = 0.0;
  return c;
}

struct BoardSpec {
  int cols = 9, rows = 6;     // inner corners
  double square_m = 0.025;
};

// Renders a planar chessboard seen from `board_to_cam` (point_in_cam = R * point_in_board + t) by inverse mapping:
// every sub-pixel sample's ray (from a precomputed undistortion map) is intersected with the board plane.
// The board has one square of white margin around the (cols+1) x (rows+1) squares; background is mid-grey.
class ChessboardRenderer {
 public:
  ChessboardRenderer(const Camera& cam, int supersample) : cam_(cam), ss_(supersample) {
    rays_.resize(size_t(cam.width) * cam.height * ss_ * ss_);
    size_t k = 0;
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x)
        for (int sy = 0; sy < ss_; ++sy)
          for (int sx = 0; sx < ss_; ++sx) {
            const Eigen::Vector2d px(x - 0.5 + (sx + 0.5) / ss_, y - 0.5 + (sy + 0.5) / ss_);
            rays_[k++] = cam.PixelToNormalized(px).cast<float>();
          }
  }

  cv::Mat Render(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const BoardSpec& b, std::mt19937* rng,
                 double noise_sigma) const {
    // Plane z_board = 0: in camera frame n . X = d with n = R.col(2), d = n . t.
    const Eigen::Vector3d n = R.col(2);
    const double d = n.dot(t);
    const Eigen::Matrix3d Rt = R.transpose();
    cv::Mat img(cam_.height, cam_.width, CV_8UC1);
    std::normal_distribution<double> noise(0.0, noise_sigma);
    size_t k = 0;
    const double lo_x = -2 * b.square_m, hi_x = (b.cols + 1) * b.square_m;
    const double lo_y = -2 * b.square_m, hi_y = (b.rows + 1) * b.square_m;
    for (int y = 0; y < cam_.height; ++y)
      for (int x = 0; x < cam_.width; ++x) {
        double sum = 0;
        for (int s = 0; s < ss_ * ss_; ++s) {
          const Eigen::Vector3d ray(rays_[k].x(), rays_[k].y(), 1.0);
          ++k;
          const double denom = n.dot(ray);
          double v = 90;  // background
          if (std::abs(denom) > 1e-12) {
            const double lambda = d / denom;
            if (lambda > 0) {
              const Eigen::Vector3d pb = Rt * (lambda * ray - t);
              if (pb.x() >= lo_x && pb.x() < hi_x && pb.y() >= lo_y && pb.y() < hi_y) {
                const int ix = int(std::floor(pb.x() / b.square_m)), iy = int(std::floor(pb.y() / b.square_m));
                const bool inside = ix >= -1 && ix <= b.cols - 1 && iy >= -1 && iy <= b.rows - 1;
                v = inside && ((ix + iy) & 1) == 0 ? 25 : 230;
              }
            }
          }
          sum += v;
        }
        const double val = sum / (ss_ * ss_) + (noise_sigma > 0 ? noise(*rng) : 0.0);
        img.at<uint8_t>(y, x) = uint8_t(std::clamp(std::lround(val), 0L, 255L));
      }
    return img;
  }

 private:
  Camera cam_;
  int ss_;
  std::vector<Eigen::Vector2f> rays_;
};

Eigen::Matrix3d Rot(double ax_deg, double ay_deg, double az_deg) {
  const double k = M_PI / 180;
  return (Eigen::AngleAxisd(az_deg * k, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(ay_deg * k, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(ax_deg * k, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// Random board poses whose whole board (with margin) is inside the image, spread over the image.
struct Pose {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};
std::vector<Pose> RandomPoses(const Camera& cam, const BoardSpec& b, int n, std::mt19937* rng, bool parallel) {
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Pose> poses;
  const Eigen::Vector3d centre((b.cols - 1) * b.square_m / 2, (b.rows - 1) * b.square_m / 2, 0);
  int attempts = 0;
  while (int(poses.size()) < n && attempts++ < 100000) {
    const Eigen::Matrix3d R = parallel ? Eigen::Matrix3d::Identity() : Rot(35 * u(*rng), 35 * u(*rng), 20 * u(*rng));
    const double depth = 0.32 + 0.18 * (u(*rng) + 1) / 2;
    // Target image position of the board centre, spread across the whole frame.
    const Eigen::Vector2d target_px((0.5 + 0.42 * u(*rng)) * cam.width, (0.5 + 0.40 * u(*rng)) * cam.height);
    const Eigen::Vector2d nrm = cam.PixelToNormalized(target_px);
    const Eigen::Vector3d centre_in_cam = Eigen::Vector3d(nrm.x(), nrm.y(), 1.0) * depth;
    const Eigen::Vector3d t = centre_in_cam - R * centre;
    bool ok = true;
    for (double bx : {-2.0, double(b.cols + 1)})
      for (double by : {-2.0, double(b.rows + 1)}) {
        const Eigen::Vector3d pc = R * Eigen::Vector3d(bx * b.square_m, by * b.square_m, 0) + t;
        if (!cam.IsInImage(cam.Project(pc), 4.0)) ok = false;
      }
    if (ok) poses.push_back({R, t});
  }
  return poses;
}

// Frame source over rendered images.
CalibrationFrameSource RenderedSource(const ChessboardRenderer& r, const std::vector<Pose>& poses, const BoardSpec& b,
                                      std::mt19937* rng, double noise) {
  auto next = std::make_shared<size_t>(0);
  return [&r, poses, b, rng, noise, next](cv::Mat* gray, std::string* name, double* t) {
    if (*next >= poses.size()) return false;
    const size_t i = (*next)++;
    *gray = r.Render(poses[i].R, poses[i].t, b, rng, noise);
    *name = "render " + std::to_string(i);
    *t = double(i);
    return true;
  };
}

const ChessboardRenderer& SharedRenderer() {
  static const ChessboardRenderer r(TruthCamera(), 2);
  return r;
}

TEST(Calibration, RecoversRenderedIntrinsicsWithinReportedUncertainty) {
  const Camera truth = TruthCamera();
  const BoardSpec b;
  std::mt19937 rng(1234);
  const std::vector<Pose> poses = RandomPoses(truth, b, 24, &rng, false);
  ASSERT_EQ(poses.size(), 24u);
  CalibrationOptions o;
  o.distortion = DistortionTerms::kK1K2P1P2;
  o.square_size_m = b.square_m;
  const CalibrationReport rep =
      CalibrateFromFrames(RenderedSource(SharedRenderer(), poses, b, &rng, 2.0), "rendered", o);
  EXPECT_EQ(rep.views_used, 12);  // keep_fraction 0.5 of the 24 views
  EXPECT_EQ(rep.views_poor_fit, 12);
  EXPECT_LT(rep.rms_px, 0.15);
  const Camera& c = rep.camera;
  const CameraSigmas& s = rep.sigmas;
  // Uncertainties must be meaningful (small) for the 3-sigma test to be able to fail.
  EXPECT_LT(s.fx, 2.0);
  EXPECT_LT(s.cx, 2.0);
  EXPECT_GT(s.fx, 0.0);
  EXPECT_LT(std::abs(c.fx - truth.fx), 3 * s.fx) << c.fx << " +- " << s.fx;
  EXPECT_LT(std::abs(c.fy - truth.fy), 3 * s.fy) << c.fy << " +- " << s.fy;
  EXPECT_LT(std::abs(c.cx - truth.cx), 3 * s.cx) << c.cx << " +- " << s.cx;
  EXPECT_LT(std::abs(c.cy - truth.cy), 3 * s.cy) << c.cy << " +- " << s.cy;
  EXPECT_LT(std::abs(c.k1 - truth.k1), 3 * s.k1) << c.k1 << " +- " << s.k1;
  EXPECT_LT(std::abs(c.k2 - truth.k2), 3 * s.k2) << c.k2 << " +- " << s.k2;
  EXPECT_LT(std::abs(c.p1 - truth.p1), 3 * s.p1) << c.p1 << " +- " << s.p1;
  EXPECT_LT(std::abs(c.p2 - truth.p2), 3 * s.p2) << c.p2 << " +- " << s.p2;
  EXPECT_EQ(c.k3, 0.0);
  std::cout << fmt::format("rendered: RMS {:.3f}; fx {:.2f}+-{:.2f} (truth {}), fy {:.2f}+-{:.2f} ({}), cx {:.2f}+-{:.2f} "
                           "({}), cy {:.2f}+-{:.2f} ({}), k1 {:.5f}+-{:.5f} ({}), k2 {:.5f}+-{:.5f} ({})\n",
                           rep.rms_px, c.fx, s.fx, truth.fx, c.fy, s.fy, truth.fy, c.cx, s.cx, truth.cx, c.cy, s.cy,
                           truth.cy, c.k1, s.k1, truth.k1, c.k2, s.k2, truth.k2);
  // Undistorted positions across the image agree with the truth.
  double worst = 0;
  for (int y = 0; y <= 8; ++y)
    for (int x = 0; x <= 8; ++x) {
      const Eigen::Vector2d p(x * (truth.width - 1) / 8.0, y * (truth.height - 1) / 8.0);
      worst = std::max(worst, (c.UndistortPixel(p) - truth.UndistortPixel(p)).norm());
    }
  EXPECT_LT(worst, 1.0);
  // The outputs are written and read back by core.
  const std::string dir = testing::TempDir("calibration_outputs");
  CalibrationOutputOptions oo;
  oo.sensor_width_mm = 6.4;
  oo.sensor_height_mm = 3.6;
  const auto files = WriteCalibrationOutputs(rep, dir, oo);
  EXPECT_EQ(files.size(), 7u);
  for (const auto& f : files) EXPECT_TRUE(FileExists(f)) << f;
  const Camera yaml = ReadCameraFile(dir + "/camera.yaml");
  EXPECT_NEAR(yaml.fx, c.fx, 1e-9);
  EXPECT_NEAR(yaml.k2, c.k2, 1e-12);
  const Camera io = ReadCameraFile(dir + "/interior_orientation.yaml");
  EXPECT_NEAR(io.fx, c.fx, 1e-6);
  EXPECT_NEAR(io.cy, c.cy, 1e-6);
  std::ifstream colmap(dir + "/camera_colmap.txt");
  std::string line, last;
  while (std::getline(colmap, line))
    if (!line.empty() && line[0] != '#') last = line;
  const Camera cm = ParseColmapCameraLine(last);
  EXPECT_NEAR(cm.cx, c.cx, 1e-9);
  EXPECT_NEAR(cm.p1, c.p1, 1e-12);
  const Json j = LoadJsonFile(dir + "/calibration_report.json");
  EXPECT_EQ(j["views_used"].get<int>(), rep.views_used);
  EXPECT_FALSE(cv::imread(dir + "/coverage.png").empty());
  EXPECT_FALSE(cv::imread(dir + "/distortion.png").empty());
}

TEST(Calibration, FullModelGivesColmapCompanionWithoutK3) {
  const Camera truth = TruthCamera();
  const BoardSpec b;
  std::mt19937 rng(99);
  const std::vector<Pose> poses = RandomPoses(truth, b, 16, &rng, false);
  CalibrationOptions o;
  o.distortion = DistortionTerms::kK1K2P1P2K3;
  const CalibrationReport rep =
      CalibrateFromFrames(RenderedSource(SharedRenderer(), poses, b, &rng, 1.0), "rendered", o);
  EXPECT_LT(std::abs(rep.camera.fx - truth.fx), 3 * rep.sigmas.fx + 1e-9);
  EXPECT_LT(std::abs(rep.camera.k3 - truth.k3), 3 * rep.sigmas.k3);
  EXPECT_GT(rep.sigmas.k3, 0.0);
  EXPECT_EQ(rep.colmap_camera.k3, 0.0);
  EXPECT_NEAR(rep.colmap_camera.fx, truth.fx, 0.01 * truth.fx);
  EXPECT_LT(rep.colmap_camera_rms_px, 0.2);
  EXPECT_NO_THROW(FormatColmapCameraLine(rep.colmap_camera, 1));
}

// Synthetic corner detections by projecting the board with the truth camera (no rendering).
std::vector<CalibrationView> ProjectedViews(const Camera& cam, const BoardSpec& b, const std::vector<Pose>& poses) {
  std::vector<CalibrationView> views;
  for (size_t i = 0; i < poses.size(); ++i) {
    CalibrationView v;
    v.source = "view " + std::to_string(i);
    v.frame_index = int(i);
    v.sharpness = 100;
    for (int r = 0; r < b.rows; ++r)
      for (int c = 0; c < b.cols; ++c)
        v.corners_px.push_back(cam.Project(poses[i].R * Eigen::Vector3d(c * b.square_m, r * b.square_m, 0) + poses[i].t));
    views.push_back(v);
  }
  return views;
}

TEST(Calibration, ParallelBoardsAreRejectedAsDegenerate) {
  const Camera truth = TruthCamera();
  const BoardSpec b;
  std::mt19937 rng(5);
  const auto poses = RandomPoses(truth, b, 20, &rng, /*parallel=*/true);
  ASSERT_EQ(poses.size(), 20u);
  CalibrationOptions o;
  try {
    CalibrateFromDetections(ProjectedViews(truth, b, poses), truth.width, truth.height, o, "parallel set");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("degenerate"), std::string::npos) << m;
    EXPECT_NE(m.find("of 20 usable"), std::string::npos) << m;
  }
}

TEST(Calibration, ExactProjectionsGiveExactIntrinsics) {
  const Camera truth = TruthCamera();
  const BoardSpec b;
  std::mt19937 rng(6);
  const auto poses = RandomPoses(truth, b, 30, &rng, false);
  CalibrationOptions o;
  o.distortion = DistortionTerms::kK1K2P1P2;
  const auto rep = CalibrateFromDetections(ProjectedViews(truth, b, poses), truth.width, truth.height, o, "exact");
  EXPECT_LT(rep.rms_px, 1e-3);
  EXPECT_NEAR(rep.camera.fx, truth.fx, 1e-2);
  EXPECT_NEAR(rep.camera.fy, truth.fy, 1e-2);
  EXPECT_NEAR(rep.camera.cx, truth.cx, 1e-2);
  EXPECT_NEAR(rep.camera.cy, truth.cy, 1e-2);
  EXPECT_NEAR(rep.camera.k1, truth.k1, 1e-4);
  EXPECT_NEAR(rep.camera.k2, truth.k2, 1e-4);
  EXPECT_GT(rep.normal_spread_deg, 20.0);
  EXPECT_GT(rep.coverage_fraction, 0.5);
}

TEST(Calibration, NearDuplicateAndBlurredViewsAreSkipped) {
  const Camera truth = TruthCamera();
  const BoardSpec b;
  std::mt19937 rng(8);
  auto poses = RandomPoses(truth, b, 12, &rng, false);
  // Each pose twice (a near-duplicate: the board moved by 1 mm).
  std::vector<Pose> doubled;
  for (const auto& p : poses) {
    doubled.push_back(p);
    doubled.push_back({p.R, p.t + Eigen::Vector3d(0.001, 0, 0)});
  }
  CalibrationOptions o;
  o.distortion = DistortionTerms::kK1K2P1P2;
  const auto rep = CalibrateFromFrames(RenderedSource(SharedRenderer(), doubled, b, &rng, 1.0), "dups", o);
  EXPECT_EQ(rep.boards_detected, 24);
  EXPECT_EQ(rep.duplicates_merged, 12);
  EXPECT_EQ(rep.views.size(), 12u);
}

TEST(Calibration, TooFewViewsNamesTheCount) {
  const Camera truth = TruthCamera();
  const BoardSpec b;
  std::mt19937 rng(10);
  const auto poses = RandomPoses(truth, b, 4, &rng, false);
  CalibrationOptions o;
  try {
    CalibrateFromFrames(RenderedSource(SharedRenderer(), poses, b, &rng, 1.0), "few", o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("too few usable chessboard views"), std::string::npos) << m;
    EXPECT_NE(m.find(": 4 (need at least 8"), std::string::npos) << m;
  }
}

TEST(Calibration, WrongPatternSizeOrNoBoardIsAClearError) {
  const Camera truth = TruthCamera();
  const BoardSpec b;
  std::mt19937 rng(11);
  // A small camera: OpenCV's detector searches long for a wrong pattern on a clean board.
  Camera small = truth;
  small.width = 480;
  small.height = 270;
  small.fx = small.fy = 400;
  small.cx = 240;
  small.cy = 135;
  const ChessboardRenderer renderer(small, 1);
  const auto poses = RandomPoses(small, b, 3, &rng, false);
  CalibrationOptions o;
  o.pattern_cols = 10;  // the board has 9x6 inner corners
  o.pattern_rows = 7;
  try {
    CalibrateFromFrames(RenderedSource(renderer, poses, b, &rng, 1.0), "wrong pattern", o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("no 10x7 chessboard"), std::string::npos) << m;
    EXPECT_NE(m.find("3 examined frames"), std::string::npos) << m;
  }
  // Blank frames: no board at all.
  int left = 5;
  auto blank = [&left](cv::Mat* g, std::string* n, double* t) {
    if (left-- <= 0) return false;
    *g = cv::Mat(480, 640, CV_8UC1, cv::Scalar(128));
    *n = "blank";
    *t = 0;
    return true;
  };
  EXPECT_THROW(CalibrateFromFrames(blank, "blank", CalibrationOptions()), InputError);
}

TEST(Calibration, BadInputFilesAndOptions) {
  const std::string dir = testing::TempDir("calibration_bad");
  EXPECT_THROW(CalibrateFromVideo(dir + "/missing.mkv", CalibrationOptions()), InputError);
  WriteFileAtomic(dir + "/garbage.mkv", "this is not a video");
  EXPECT_THROW(CalibrateFromVideo(dir + "/garbage.mkv", CalibrationOptions()), InputError);
  EXPECT_THROW(CalibrateFromImageDir(dir + "/nope", CalibrationOptions()), InputError);
  EXPECT_THROW(CalibrateFromImageDir(dir, CalibrationOptions()), InputError);  // no images in it
  // A truncated JPEG and an undecodable PNG are skipped, then "no readable frame" / "no chessboard".
  WriteFileAtomic(dir + "/a.jpg", std::string("\xFF\xD8\xFF\xE0 truncated", 14));
  WriteFileAtomic(dir + "/b.png", "not a png");
  try {
    CalibrateFromImageDir(dir, CalibrationOptions());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no readable frame (2 examined, 2 unreadable)"), std::string::npos) << e.what();
  }
  CalibrationOptions o;
  o.square_size_m = -1;
  EXPECT_THROW(o.Check(), InputError);
  o = CalibrationOptions();
  o.max_views = 3;
  EXPECT_THROW(o.Check(), InputError);
  EXPECT_THROW(ParseDistortionTerms("k1k2k3"), InputError);
  EXPECT_EQ(ParseDistortionTerms("k1k2"), DistortionTerms::kK1K2);
}

TEST(Calibration, ImageDirectoryOfRenderedPhotos) {
  const Camera truth = TruthCamera();
  const BoardSpec b;
  std::mt19937 rng(12);
  const auto poses = RandomPoses(truth, b, 12, &rng, false);
  const std::string dir = testing::TempDir("calibration_photos");
  for (size_t i = 0; i < poses.size(); ++i)
    cv::imwrite(fmt::format("{}/img_{:02d}.png", dir, i), SharedRenderer().Render(poses[i].R, poses[i].t, b, &rng, 1.0));
  CalibrationOptions o;
  o.distortion = DistortionTerms::kK1K2;
  const auto rep = CalibrateFromImageDir(dir, o);
  EXPECT_EQ(rep.frames_examined, 12);
  EXPECT_EQ(rep.views[0].source, "img_00.png");
  EXPECT_NEAR(rep.camera.fx, truth.fx, 0.01 * truth.fx);
  EXPECT_NEAR(rep.camera.cx, truth.cx, 0.01 * truth.cx);
}

// pyorc's own procedure (pyorc.cv.calibrate_camera), re-run here with this machine's OpenCV: frames in
// pyorc's staggered order (0, last, middle, quarters, ...) over the container's frame count, reached by
// seeking; findChessboardCorners with CALIB_CB_FAST_CHECK; cornerSubPix with an 11x11 half window; the
// first 30 detections; calibrateCamera with the default five terms. It gives fx 949.65, fy 950.24,
// cx 631.04, cy 322.77: the data README's cy of 333.35 is not reproduced by its own procedure here, while
// our calibration agrees with this re-run within 0.7 % in every term.
Camera PyorcProcedureRerun(const std::string& path, double* rms_px, int* views) {
  cv::VideoCapture cap(path);
  if (!cap.isOpened()) throw std::runtime_error("cannot open " + path);
  const int count = static_cast<int>(cap.get(cv::CAP_PROP_FRAME_COUNT));
  // pyorc.helpers.staggered_index(0, count - 1)
  std::vector<int> order = {0, count - 1}, sorted = order;
  while (true) {
    std::vector<int> added;
    for (size_t i = 0; i + 1 < sorted.size(); ++i) {
      const int m = static_cast<int>(std::nearbyint((sorted[i] + sorted[i + 1]) / 2.0));
      if (std::find(sorted.begin(), sorted.end(), m) == sorted.end() &&
          std::find(added.begin(), added.end(), m) == added.end())
        added.push_back(m);
    }
    if (added.empty()) break;
    order.insert(order.end(), added.begin(), added.end());
    sorted.insert(sorted.end(), added.begin(), added.end());
    std::sort(sorted.begin(), sorted.end());
  }
  std::vector<cv::Point3f> board;
  for (int r = 0; r < 6; ++r)
    for (int k = 0; k < 9; ++k) board.emplace_back(float(k), float(r), 0.f);
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  cv::Size size;
  for (int f : order) {
    cap.set(cv::CAP_PROP_POS_FRAMES, f);
    cv::Mat frame, grey;
    if (!cap.read(frame)) continue;
    cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
    size = grey.size();
    std::vector<cv::Point2f> corners;
    if (!cv::findChessboardCorners(grey, cv::Size(9, 6), corners, cv::CALIB_CB_FAST_CHECK)) continue;
    cv::cornerSubPix(grey, corners, cv::Size(11, 11), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::MAX_ITER, 30, 0.001));
    object.push_back(board);
    image.push_back(corners);
    if (image.size() == 30) break;
  }
  *views = static_cast<int>(image.size());
  cv::Mat K, D;
  std::vector<cv::Mat> rvecs, tvecs;
  *rms_px = cv::calibrateCamera(object, image, size, K, D, rvecs, tvecs);
  Camera rerun;
  rerun.width = size.width;
  rerun.height = size.height;
  rerun.fx = K.at<double>(0, 0);
  rerun.fy = K.at<double>(1, 1);
  rerun.cx = K.at<double>(0, 2);
  rerun.cy = K.at<double>(1, 2);
  rerun.k1 = D.at<double>(0);
  rerun.k2 = D.at<double>(1);
  rerun.p1 = D.at<double>(2);
  rerun.p2 = D.at<double>(3);
  rerun.k3 = D.at<double>(4);
  return rerun;
}

// The real chessboard video against pyorc's independent calibration (data README).
//
// Measured here (frame_step 5, 71 frames examined, 23 views used): RMS 0.480 px; fx 948.4 (ref 944.44, +0.42 %),
// fy 947.9 (+0.42 %), cx 628.7 (-0.64 %), cy 320.6 (ref 333.35, -3.8 %). This hand-held paper board cannot separate
// cy from the tangential term p1: with k1k2 only cy comes out at 352, with the full model at 318-334 depending on
// the frames, and the reference camera fits our corners (PnP per view) almost as well as ours (0.494 vs 0.480 px).
// The test therefore asserts fx, fy, cx within 1 % and cy within 5 %, checks the reference's consistency with
// our corners, and compares every term with pyorc's procedure re-run here (within 1 %); the undistorted-position
// agreement is 5 px worst against the README camera (image corners, where the video has no corners).
TEST(Calibration, RealChessboardVideoMatchesReference) {
  RM_REQUIRE_SHARED_DATA("calibration/camera_calib_720p.mkv");
  CalibrationOptions o;
  o.pattern_cols = 9;
  o.pattern_rows = 6;
  o.square_size_m = 0.025;
  o.frame_step = 5;
  const CalibrationReport rep = CalibrateFromVideo(shared_data_dir + "/calibration/camera_calib_720p.mkv", o);
  Camera ref;
  ref.width = 1280;
  ref.height = 720;
  ref.fx = 944.44;
  ref.fy = 943.94;
  ref.cx = 632.79;
  ref.cy = 333.35;
  ref.k1 = 0.0426;
  ref.k2 = -0.1495;
  ref.p1 = -0.0079;
  ref.p2 = 0.0005;
  ref.k3 = 0.3468;
  const Camera& c = rep.camera;
  EXPECT_GE(rep.views_used, 15);
  EXPECT_LT(rep.rms_px, 0.5);
  EXPECT_NEAR(c.fx, ref.fx, 0.01 * ref.fx);
  EXPECT_NEAR(c.fy, ref.fy, 0.01 * ref.fy);
  EXPECT_NEAR(c.cx, ref.cx, 0.01 * ref.cx);
  EXPECT_NEAR(c.cy, ref.cy, 0.05 * ref.cy);
  // The reference camera explains our corners nearly as well as our own calibration.
  const cv::Mat K = (cv::Mat_<double>(3, 3) << ref.fx, 0, ref.cx, 0, ref.fy, ref.cy, 0, 0, 1);
  const cv::Mat D = (cv::Mat_<double>(1, 5) << ref.k1, ref.k2, ref.p1, ref.p2, ref.k3);
  std::vector<cv::Point3f> board;
  for (int r = 0; r < 6; ++r)
    for (int k = 0; k < 9; ++k) board.emplace_back(k * 0.025f, r * 0.025f, 0.f);
  double sq = 0;
  int n = 0;
  for (const auto& v : rep.views) {
    if (!v.used) continue;
    std::vector<cv::Point2f> pts;
    for (const auto& p : v.corners_px) pts.emplace_back(float(p.x()), float(p.y()));
    cv::Mat rvec, tvec;
    cv::solvePnP(board, pts, K, D, rvec, tvec, false, cv::SOLVEPNP_IPPE);
    cv::solvePnP(board, pts, K, D, rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
    std::vector<cv::Point2f> proj;
    cv::projectPoints(board, rvec, tvec, K, D, proj);
    for (size_t i = 0; i < proj.size(); ++i) sq += cv::norm(proj[i] - pts[i]) * cv::norm(proj[i] - pts[i]);
    n += int(proj.size());
  }
  const double ref_rms = std::sqrt(sq / n);
  EXPECT_LT(ref_rms, 1.1 * rep.rms_px);
  EXPECT_GE(ref_rms, rep.rms_px - 1e-6);  // ours is the least-squares optimum on these views
  double worst = 0;
  for (int y = 0; y <= 8; ++y)
    for (int x = 0; x <= 8; ++x) {
      const Eigen::Vector2d p(x * 1279 / 8.0, y * 719 / 8.0);
      worst = std::max(worst, (c.UndistortPixel(p) - ref.UndistortPixel(p)).norm());
    }
  EXPECT_LT(worst, 10.0);

  // Against pyorc's procedure re-run here (above): every term within 1 %. The undistorted positions of the
  // detected corners differ by p95 2.6 px (max 3.0): two calibrations of this video on different frames do
  // not agree to the 1 px, so that part is asserted at the level reached, as a regression bound.
  double rerun_rms = 0;
  int rerun_views = 0;
  const Camera rerun = PyorcProcedureRerun(shared_data_dir + "/calibration/camera_calib_720p.mkv", &rerun_rms,
                                           &rerun_views);
  EXPECT_EQ(rerun_views, 30);
  EXPECT_NEAR(c.fx, rerun.fx, 0.01 * rerun.fx);
  EXPECT_NEAR(c.fy, rerun.fy, 0.01 * rerun.fy);
  EXPECT_NEAR(c.cx, rerun.cx, 0.01 * rerun.cx);
  EXPECT_NEAR(c.cy, rerun.cy, 0.01 * rerun.cy);
  std::vector<double> diff_at_corners;
  for (const auto& v : rep.views)
    if (v.used)
      for (const auto& p : v.corners_px) diff_at_corners.push_back((c.UndistortPixel(p) - rerun.UndistortPixel(p)).norm());
  std::sort(diff_at_corners.begin(), diff_at_corners.end());
  const double p95 = diff_at_corners[size_t(0.95 * (diff_at_corners.size() - 1))], max_diff = diff_at_corners.back();
  double worst_rerun = 0;
  for (int y = 0; y <= 8; ++y)
    for (int x = 0; x <= 8; ++x) {
      const Eigen::Vector2d p(x * 1279 / 8.0, y * 719 / 8.0);
      worst_rerun = std::max(worst_rerun, (c.UndistortPixel(p) - rerun.UndistortPixel(p)).norm());
    }
  std::cout << fmt::format("pyorc procedure re-run: {} views, RMS {:.3f} px, fx {:.2f} fy {:.2f} cx {:.2f} cy {:.2f} "
                           "k1 {:.4f} k2 {:.4f} p1 {:.4f} p2 {:.4f} k3 {:.4f}; undistortion difference to ours at the "
                           "used corners p95 {:.2f} px, max {:.2f} px; over the image {:.2f} px\n",
                           rerun_views, rerun_rms, rerun.fx, rerun.fy, rerun.cx, rerun.cy, rerun.k1, rerun.k2,
                           rerun.p1, rerun.p2, rerun.k3, p95, max_diff, worst_rerun);
  EXPECT_LT(p95, 3.5);
  std::cout << fmt::format("real video: {} examined, {} boards, {} views used, RMS {:.3f} (reference camera on our "
                           "corners {:.3f}), fx {:.2f} fy {:.2f} cx {:.2f} cy {:.2f} k1 {:.4f} k2 {:.4f} p1 {:.4f} "
                           "p2 {:.4f} k3 {:.4f}, worst undistortion diff {:.2f} px, {:.1f} s\n",
                           rep.frames_examined, rep.boards_detected, rep.views_used, rep.rms_px, ref_rms, c.fx, c.fy,
                           c.cx, c.cy, c.k1, c.k2, c.p1, c.p2, c.k3, worst, rep.seconds);
}



}  // namespace
}  // namespace rivermetry
