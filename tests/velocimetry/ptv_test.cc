#include <filesystem>
#include <iostream>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/config.h"
#include "core/constants.h"
#include "core/error.h"
#include "core/file_util.h"
#include "synthetic.h"
#include "tests/test_util.h"
#include "tests/velocimetry/speed_errors.h"
#include "velocimetry/coregistration.h"
#include "velocimetry/frame_source.h"
#include "velocimetry/ptv.h"
#include "velocimetry/search_mask.h"
#include "velocimetry/tracking.h"

namespace rivermetry {
namespace {

using testing::LookAt;
using testing::ParticleScene;
using testing::TempDir;
using testing::Texture;

ParticleScene MakeScene(uint32_t seed, int n_particles = 500) {
  ParticleScene s;
  s.camera.width = 640;
  s.camera.height = 480;
  s.camera.fx = s.camera.fy = 520;
  s.camera.cx = 319.5;
  s.camera.cy = 239.5;
  s.camera.k1 = -0.15;
  s.camera.k2 = 0.02;
  s.cam_from_world = LookAt(Eigen::Vector3d(0, -5, 4), Eigen::Vector3d(0, 6, 0));
  s.u0 = 0.8;
  s.shear = 0.04;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(-14, 7), uy(-1, 13);
  for (int i = 0; i < n_particles; ++i) s.particles.emplace_back(ux(rng), uy(rng));
  return s;
}

cv::Mat Background(int w, int h) {
  cv::Mat t = Texture(w, h, 99, 3.0);
  cv::Mat bg;
  t.convertTo(bg, CV_8U, 0.08, 30);  // dark water with faint texture
  return bg;
}

// Writes `n` frames of the scene at `fps` into a folder of PNGs.
std::string WriteFrames(const ParticleScene& s, int n, double fps, const std::string& name) {
  const std::string dir = TempDir(name);
  const cv::Mat bg = Background(s.camera.width, s.camera.height);
  for (int i = 0; i < n; ++i)
    cv::imwrite(fmt::format("{}/frame_{:04d}.png", dir, i), s.Render(i / fps, bg));
  return dir;
}

TEST(FrameSource, FolderTimestampsDuplicatesAndErrors) {
  const ParticleScene s = MakeScene(1, 100);
  const std::string dir = TempDir("frames_dup");
  const cv::Mat bg = Background(s.camera.width, s.camera.height);
  for (int i = 0; i < 6; ++i) {
    const int t = i == 3 ? 2 : i;  // frame 3 duplicates frame 2
    cv::imwrite(fmt::format("{}/f{:02d}.png", dir, i), s.Render(t / 10.0, bg));
  }
  FrameSourceOptions o;
  o.path = dir;
  o.folder_frame_rate_hz = 10;
  FrameSource src(o);
  Frame f;
  std::vector<int64_t> idx;
  std::vector<double> ts;
  while (src.Next(&f)) {
    idx.push_back(f.index);
    ts.push_back(f.time_s);
    EXPECT_EQ(f.gray.type(), CV_8UC1);
  }
  EXPECT_EQ(idx, (std::vector<int64_t>{0, 1, 2, 4, 5}));
  ASSERT_EQ(ts.size(), 5u);
  EXPECT_NEAR(ts[3], 0.4, 1e-12);
  EXPECT_EQ(src.report().duplicates_dropped, 1);
  EXPECT_NEAR(src.report().max_frame_gap_s, 0.2, 1e-12);

  o.folder_frame_rate_hz = 0;
  EXPECT_THROW(FrameSource{o}, InputError);  // a folder without a frame rate
  FrameSourceOptions bad;
  bad.path = dir + "/missing.mp4";
  EXPECT_THROW(FrameSource{bad}, InputError);
  const std::string junk = TempDir("frames_junk") + "/junk.mp4";
  WriteFileAtomic(junk, std::string(5000, 'x'));
  bad.path = junk;
  EXPECT_THROW({ FrameSource src2(bad); Frame g; src2.Next(&g); }, InputError);
}

TEST(FrameSource, VideoTimestampsRangeAndOverride) {
  const ParticleScene s = MakeScene(2, 100);
  const std::string path = TempDir("video") + "/clip.avi";
  {
    cv::VideoWriter w(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 20.0,
                      cv::Size(s.camera.width, s.camera.height), false);
    ASSERT_TRUE(w.isOpened());
    const cv::Mat bg = Background(s.camera.width, s.camera.height);
    for (int i = 0; i < 12; ++i) w.write(s.Render(i / 20.0, bg));
  }
  FrameSourceOptions o;
  o.path = path;
  o.first_frame = 2;
  o.max_frames = 8;
  FrameSource src(o);
  Frame f;
  std::vector<double> ts;
  std::vector<int64_t> idx;
  while (src.Next(&f)) {
    ts.push_back(f.time_s);
    idx.push_back(f.index);
  }
  ASSERT_EQ(ts.size(), 8u);
  EXPECT_EQ(idx.front(), 2);
  EXPECT_EQ(idx.back(), 9);
  for (size_t i = 0; i < ts.size(); ++i) EXPECT_NEAR(ts[i], i / 20.0, 1e-3);
  EXPECT_TRUE(src.report().timestamps_from_container);
  EXPECT_NEAR(src.report().container_frame_rate_hz, 20.0, 1e-6);
  o.frame_rate_override_hz = 50;
  FrameSource src2(o);
  ts.clear();
  while (src2.Next(&f)) ts.push_back(f.time_s);
  ASSERT_EQ(ts.size(), 8u);
  EXPECT_NEAR(ts.back(), 7 / 50.0, 1e-9);
}

TEST(SearchMask, PolygonMeshAndCloudAgree) {
  const ParticleScene s = MakeScene(3, 0);
  SearchMaskOptions o;
  o.water_level_m = 0;
  o.buffer_m = 0.05;
  SearchMaskReport rp, rm, rc;
  const cv::Mat poly = MaskFromWaterPolygon(s.camera, s.cam_from_world, {{-3, 2}, {3, 2}, {3, 8}, {-3, 8}}, o, &rp);
  // A bed mesh: a channel from x=-3..3 at -0.5 m with banks at +0.5 m outside (grid of 0.25 m triangles).
  TriangleMesh mesh;
  PointCloud cloud;
  const int nx = 61, ny = 41;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double x = -7.5 + 0.25 * i, y = 0.0 + 0.25 * j;
      const double z = (std::abs(x) <= 3 + 1e-9 && y >= 2 - 1e-9 && y <= 8 + 1e-9) ? -0.5 : 0.5;
      mesh.vertices.emplace_back(x, y, z);
      cloud.xyz.emplace_back(x, y, z);
    }
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      const int a = j * nx + i;
      mesh.faces.emplace_back(a, a + 1, a + nx + 1);
      mesh.faces.emplace_back(a, a + nx + 1, a + nx);
    }
  const cv::Mat from_mesh = MaskFromMesh(s.camera, s.cam_from_world, mesh, o, &rm);
  const cv::Mat from_cloud = MaskFromCloud(s.camera, s.cam_from_world, cloud, o, &rc);
  ASSERT_GT(rp.mask_pixels, 10000);
  // The channel's triangles cover exactly the polygon; the cloud's discs blur its outline a little.
  const double iou_mesh = double(cv::countNonZero(poly & from_mesh)) / cv::countNonZero(poly | from_mesh);
  const double iou_cloud = double(cv::countNonZero(poly & from_cloud)) / cv::countNonZero(poly | from_cloud);
  EXPECT_GT(iou_mesh, 0.95);
  EXPECT_GT(iou_cloud, 0.8);
  // Everything above the water: an empty mask, reported as an error.
  SearchMaskOptions high = o;
  high.water_level_m = -2;
  const cv::Mat none = MaskFromMesh(s.camera, s.cam_from_world, mesh, high);
  EXPECT_THROW(RequireNonEmptyMask(none, "test"), InputError);
}

TEST(Coregistration, RecoversKnownHomographyAndRejectsRandomFrames) {
  Camera cam;
  cam.width = 640;
  cam.height = 480;
  cam.fx = cam.fy = 600;
  cam.cx = 319.5;
  cam.cy = 239.5;  // no distortion: the warp below is an exact homography of the pixels
  cv::Mat ref = Texture(640, 480, 5, 1.5);
  cv::Mat water(480, 640, CV_8U, cv::Scalar(0));
  water(cv::Rect(200, 150, 240, 180)).setTo(255);
  CoregistrationOptions o;
  o.check_every_n_frames = 1;
  Coregistration coreg(o, cam, ref, water);
  const CoregistrationFrame self = coreg.Register(0, ref);
  ASSERT_TRUE(self.ok) << self.failure;
  EXPECT_LT((self.ref_from_frame - Eigen::Matrix3d::Identity()).norm(), 1e-3);
  // Frame = reference warped by a small rotation + shift (UAV jitter): frame(x) = ref(ref_from_frame x).
  const double a = 0.6 * kPi / 180;
  Eigen::Matrix3d ref_from_frame;
  ref_from_frame << std::cos(a), -std::sin(a), 4.3, std::sin(a), std::cos(a), -2.7, 1e-6, -2e-6, 1;
  cv::Mat H(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) H.at<double>(r, c) = ref_from_frame(r, c);
  cv::Mat frame;
  cv::warpPerspective(ref, frame, H, ref.size(), cv::INTER_CUBIC | cv::WARP_INVERSE_MAP, cv::BORDER_REFLECT);
  const CoregistrationFrame f = coreg.Register(1, frame);
  ASSERT_TRUE(f.ok) << f.failure;
  double max_err = 0;
  for (const auto& p : {Eigen::Vector2d(50, 50), Eigen::Vector2d(600, 60), Eigen::Vector2d(320, 240),
                        Eigen::Vector2d(30, 450)})
    max_err = std::max(max_err, (ApplyHomography(f.ref_from_frame, p) - ApplyHomography(ref_from_frame, p)).norm());
  EXPECT_LT(max_err, 0.3);
  EXPECT_GT(f.inliers, 100);
  EXPECT_GE(f.templates_used, 10);
  EXPECT_LT(f.template_error_px, 0.3);
  // An unrelated frame: must fail with a reason, not return a homography.
  const CoregistrationFrame g = coreg.Register(2, Texture(640, 480, 77, 1.5));
  EXPECT_FALSE(g.ok);
  EXPECT_FALSE(g.failure.empty());
  const CoregistrationSummary sum = coreg.Summary();
  EXPECT_EQ(sum.registered, 2);
  EXPECT_EQ(sum.failed, 1);
}

TEST(TrackFilters, PaperFiltersOnHandMadeTracks) {
  TrackFilterOptions o;
  auto make = [](const std::vector<Eigen::Vector2d>& steps) {
    Track t;
    Eigen::Vector2d p(100, 100);
    TrackPoint tp;
    tp.pixel = p;
    t.points.push_back(tp);
    for (const auto& s : steps) {
      p += s;
      tp.pixel = p;
      t.points.push_back(tp);
    }
    return t;
  };
  std::vector<Eigen::Vector2d> straight(19, Eigen::Vector2d(2, 1));
  EXPECT_EQ(ImageTrackFilter(make(straight), 20, o), "");
  EXPECT_EQ(ImageTrackFilter(make(std::vector<Eigen::Vector2d>(10, {2, 1})), 20, o), "min_tracked_fraction");
  auto jump = straight;
  jump[5] = {11, 0};
  EXPECT_EQ(ImageTrackFilter(make(jump), 20, o), "step_length");
  auto still = straight;
  still[7] = {0.05, 0};
  EXPECT_EQ(ImageTrackFilter(make(still), 20, o), "step_length");
  std::vector<Eigen::Vector2d> zigzag;
  for (int i = 0; i < 19; ++i) zigzag.emplace_back(2, i % 2 ? 2.5 : -2.5);  // +-51 deg
  EXPECT_EQ(ImageTrackFilter(make(zigzag), 20, o), "steadiness");
  std::vector<Eigen::Vector2d> one_turn(19, Eigen::Vector2d(2, 0));
  one_turn[9] = Eigen::Vector2d(-1.5, 0.3);  // one step backwards: range > 120 deg, std small
  const ImageTrackStats st = ComputeImageTrackStats(make(one_turn));
  EXPECT_GT(st.direction_range_deg, 120);
  EXPECT_LT(st.direction_std_deg, 30 + 20);
  o.max_direction_std_deg = 60;
  EXPECT_EQ(ImageTrackFilter(make(one_turn), 20, o), "direction_range");
}

using testing::SpeedErrors;

SpeedErrors Evaluate(const ParticleScene& s, const PtvResult& r) {
  return testing::RelativeSpeedErrors(r, [&](const Eigen::Vector2d& xy) { return s.Velocity(xy); });
}

class PtvSynthetic : public ::testing::TestWithParam<const char*> {};

TEST_P(PtvSynthetic, FixedObliqueViewMeetsSpeedTargets) {
  const ParticleScene s = MakeScene(4);
  const std::string frames = WriteFrames(s, 40, 25.0, std::string("ptv_frames_") + GetParam());
  PtvInputs in;
  in.camera = s.camera;
  in.cam_from_world = s.cam_from_world;
  in.water_plane_in_world = Plane::Horizontal(0.0);
  SearchMaskOptions mo;
  mo.water_level_m = 0;
  in.search_mask = MaskFromWaterPolygon(s.camera, s.cam_from_world, {{-6, 0}, {6, 0}, {6, 12}, {-6, 12}}, mo);
  PtvOptions o;
  o.frames.path = frames;
  o.frames.folder_frame_rate_hz = 25;
  o.tracker.method = GetParam();
  const PtvResult r = RunPtv(in, o);
  const SpeedErrors e = Evaluate(s, r);
  std::cout << GetParam() << ": " << e.n << " tracks kept of " << r.report.tracks_total << ", median rel. speed error "
            << e.median * 100 << " %, p90 " << e.p90 * 100 << " %\n";
  EXPECT_GT(e.n, 60) << GetParam();
  EXPECT_LT(e.median, 0.02) << GetParam();
  EXPECT_LT(e.p90, 0.06) << GetParam();
  EXPECT_EQ(r.report.frames.frames_delivered, 40);
  EXPECT_EQ(r.report.tracks_total, int64_t(r.tracks.size()));
  EXPECT_GT(r.report.tracking.detection_rounds, 2);
  EXPECT_NEAR(r.report.main_direction_deg, 90.0, 3.0);  // flow to the east
  // Outputs.
  const std::string out = TempDir(std::string("ptv_out_") + GetParam());
  WritePtvOutputs(out, o.ToJson(), r, "EPSG:28992", Json{{"test", true}});
  for (const char* f : {"tracks_raw.csv", "tracks_filtered.csv", "velocities.csv", "tracks.geojson", "summary.json",
                        "tracks_raw.png", "tracks_filtered.png", "velocity_plan.svg", "options.json"})
    EXPECT_TRUE(FileExists(JoinPath(out, f))) << f;
  const Json g = LoadJsonFile(JoinPath(out, "tracks.geojson"));
  EXPECT_EQ(int64_t(g["features"].size()), r.report.tracks_kept);
  const Json sum = LoadJsonFile(JoinPath(out, "summary.json"));
  EXPECT_EQ(sum["filters"]["tracks_kept"].get<int64_t>(), r.report.tracks_kept);
}
INSTANTIATE_TEST_SUITE_P(Trackers, PtvSynthetic, ::testing::Values("ncc", "lk"));

TEST(Ptv, WaterBehindTheCameraAndEmptyMaskAreInputErrors) {
  const ParticleScene s = MakeScene(5, 50);
  const std::string frames = WriteFrames(s, 3, 25.0, "ptv_bad");
  PtvInputs in;
  in.camera = s.camera;
  in.cam_from_world = s.cam_from_world;
  in.water_plane_in_world = Plane::Horizontal(10.0);  // water above the camera: every ray misses forward
  in.search_mask = cv::Mat(480, 640, CV_8U, cv::Scalar(0));
  in.search_mask(cv::Rect(100, 300, 400, 150)).setTo(255);
  PtvOptions o;
  o.frames.path = frames;
  o.frames.folder_frame_rate_hz = 25;
  EXPECT_THROW(RunPtv(in, o), InputError);
  in.water_plane_in_world = Plane::Horizontal(0.0);
  in.search_mask.setTo(0);
  EXPECT_THROW(RunPtv(in, o), InputError);
  o.tracker.template_size_px = 10;  // even
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace rivermetry
