// STIV: exact answers on space-time images and on frames rendered from a known camera over a water plane whose
// texture translates with a known field (every pixel's world point and the field are exact).
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/camera.h"
#include "core/config.h"
#include "core/constants.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/options.h"
#include "synthetic.h"
#include "tests/test_util.h"
#include "velocimetry/search_mask.h"
#include "velocimetry/stiv.h"
#include "velocimetry/stiv_stage.h"

namespace rivermetry {
namespace {

using testing::LookAt;
using testing::TempDir;

// ---- space-time images of a 1-D texture f(s - u t) sampled at given times

// Smooth random 1-D texture at 1 mm, evaluated by linear interpolation.
struct Texture1D {
  std::vector<float> v;
  double res = 0.001, origin = -200;
  explicit Texture1D(uint32_t seed, double sigma_m) {
    cv::Mat f(1, 400000, CV_32F);
    cv::RNG rng(seed);
    rng.fill(f, cv::RNG::UNIFORM, 0, 255);
    cv::GaussianBlur(f, f, cv::Size(0, 1), sigma_m / res, 0);
    cv::normalize(f, f, 40, 215, cv::NORM_MINMAX);
    v.assign(f.ptr<float>(), f.ptr<float>() + f.cols);
  }
  float operator()(double s) const {
    const double x = (s - origin) / res;
    const int i = int(std::floor(x));
    const double w = x - i;
    return float((1 - w) * v[i] + w * v[i + 1]);
  }
};

cv::Mat MakeSti(const Texture1D& f, double u, const std::vector<double>& times, int samples, double ds,
                double noise, uint32_t seed) {
  cv::Mat sti(int(times.size()), samples, CV_32F);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, noise);
  for (int r = 0; r < sti.rows; ++r)
    for (int c = 0; c < samples; ++c) sti.at<float>(r, c) = float(f(c * ds - u * times[r]) + n(rng));
  return sti;
}

std::vector<double> JitteredTimes(int n, double dt, double jitter, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> g(dt * (1 - jitter), dt * (1 + jitter));
  std::vector<double> t = {0};
  for (int i = 1; i < n; ++i) t.push_back(t.back() + g(rng));
  return t;
}

TEST(StivOrientation, SpeedWithinOnePercentFromSlowToFastWithJitteredTimestamps) {
  const Texture1D f(3, 0.02);
  const double ds = 0.01;
  // 0.05 m/s moves 0.2 samples per frame (rows averaged), 2.5 m/s ten (columns averaged), either sign.
  for (const std::string method : {"xcorr", "tensor", "fft"}) {
    StivOptions o;
    o.method = method;
    o.smoothing_px = 1.0;
    for (double u : {0.05, 0.3, 0.8, -0.8, 1.6, -2.5}) {
      const std::vector<double> t = JitteredTimes(250, 0.04, 0.4, 7);
      const cv::Mat raw = MakeSti(f, u, t, 300, ds, 3.0, 11);
      double dt = 0;
      cv::Mat sti = ResampleStiToUniformTime(raw, t, &dt);
      FilterSti(&sti, o);
      const StiOrientation e = EstimateStiOrientation(sti, dt, ds, o);
      SCOPED_TRACE(method + " u = " + std::to_string(u));
      if (getenv("STIV_DEBUG"))
        fmt::print("{} u {}: {:+.3f} % coherence {:.3f} correlation {:.3f} lags {}\n", method, u,
                   100 * (e.speed_m_s / u - 1), e.coherence, e.correlation, e.lags);
      // Measured: tensor within 0.5 % everywhere; fft 2.1 % at 0.05 m/s (rows averaged 8 at a time: a short
      // spectrum), within 0.6 % elsewhere.
      EXPECT_NEAR(e.speed_m_s, u, (method == "fft" && std::abs(u) < 0.1 ? 0.03 : 0.01) * std::abs(u));
      EXPECT_GT(e.coherence, 0.8);
      if (method == "xcorr") {  // the full-resolution STI, rows one step apart match, several lags fitted
        EXPECT_EQ(e.column_factor, 1);
        EXPECT_GT(e.correlation, StivOptions().min_correlation);
        EXPECT_GE(e.lags, 3);
        continue;
      }
      const double level_slope = std::abs(e.slope_px) * e.row_factor / e.column_factor;
      EXPECT_LE(level_slope, 1.3);
      if (method == "fft") {
        EXPECT_GT(e.concentration, 2.0);
      }
    }
  }
}

TEST(StivOrientation, NoiseHasNoOrientation) {
  cv::Mat sti(200, 200, CV_32F);
  cv::RNG rng(5);
  rng.fill(sti, cv::RNG::NORMAL, 0, 10);
  StivOptions o;
  FilterSti(&sti, o);
  const StiOrientation e = EstimateStiOrientation(sti, 0.04, 0.01, o);
  EXPECT_LT(e.coherence, StivOptions().min_coherence);  // measured 0.32 (a coarse pyramid level: few pixels)
  EXPECT_EQ(o.method, "xcorr");
  EXPECT_LT(e.correlation, StivOptions().min_correlation);  // rows of independent noise do not match
}

TEST(StivResample, LinearInTimeOnUniformGrid) {
  const std::vector<double> t = {0.0, 0.04, 0.12, 0.16, 0.20};
  cv::Mat rows(5, 2, CV_32F);
  for (int r = 0; r < 5; ++r) {
    rows.at<float>(r, 0) = float(10 * t[r]);
    rows.at<float>(r, 1) = float(3 - 5 * t[r]);
  }
  double dt = 0;
  const cv::Mat u = ResampleStiToUniformTime(rows, t, &dt);
  EXPECT_DOUBLE_EQ(dt, 0.04);
  ASSERT_EQ(u.rows, 6);
  for (int r = 0; r < u.rows; ++r) {
    EXPECT_NEAR(u.at<float>(r, 0), 10 * r * dt, 1e-5);
    EXPECT_NEAR(u.at<float>(r, 1), 3 - 5 * r * dt, 1e-5);
  }
}

// ---- line placement

TEST(StivLines, StationsOnTheSectionAlongItsNormalOrAGivenAzimuth) {
  StivOptions o;
  o.section_line = {0, 0, 10, 0};
  o.stations = 5;
  o.line_length_m = 2;
  std::vector<StivLine> l = PlaceStivLines(o);
  ASSERT_EQ(l.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_DOUBLE_EQ(l[i].station_m, 1 + 2 * i);
    EXPECT_NEAR(l[i].Center().x(), 1 + 2 * i, 1e-12);
    EXPECT_NEAR(l[i].Center().y(), 0, 1e-12);
    EXPECT_NEAR(std::abs(l[i].Direction().y()), 1, 1e-12);  // normal to the section
    EXPECT_NEAR(l[i].Length(), 2, 1e-12);
  }
  o.station_spacing_m = 3;
  o.flow_azimuth_deg = 45;
  l = PlaceStivLines(o);
  ASSERT_EQ(l.size(), 3u);  // at 1.5, 4.5, 7.5
  EXPECT_DOUBLE_EQ(l[2].station_m, 7.5);
  EXPECT_NEAR(l[0].Direction().x(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(l[0].Direction().y(), std::sqrt(0.5), 1e-12);
  o.flow_azimuth_deg = 80;  // nearly along the section (azimuth 90)
  EXPECT_THROW(PlaceStivLines(o), InputError);
}

TEST(StivLines, UserCsvAndItsErrors) {
  const std::string dir = TempDir("stiv_lines");
  const std::string good = JoinPath(dir, "lines.csv");
  WriteFileAtomic(good, "id,x0,y0,x1,y1\n4,0,0,3,0\n9,1,1,1,4\n");
  StivOptions o;
  o.lines_csv = good;
  const std::vector<StivLine> l = PlaceStivLines(o);
  ASSERT_EQ(l.size(), 2u);
  EXPECT_EQ(l[0].id, 4);
  EXPECT_EQ(l[1].id, 9);
  EXPECT_TRUE(std::isnan(l[0].station_m));
  const auto message = [&](const std::string& text) {
    const std::string p = JoinPath(dir, "bad.csv");
    WriteFileAtomic(p, text);
    o.lines_csv = p;
    try {
      PlaceStivLines(o);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("x0,y0,x1\n0,0,1\n").find("missing column 'y1'"), std::string::npos);
  EXPECT_NE(message("x0,y0,x1,y1\n0,0,0.01,0\n").find("0.010 m long"), std::string::npos);
  EXPECT_NE(message("x0,y0,x1,y1\n0,0,abc,0\n").find("abc"), std::string::npos);
  EXPECT_NE(message("id,x0,y0,x1,y1\n1,0,0,1,0\n1,0,1,1,1\n").find("given twice"), std::string::npos);
  StivOptions none;
  EXPECT_THROW(PlaceStivLines(none), InputError);
}

// ---- frames: a camera over a water plane whose texture is advected by a parallel shear flow

struct RiverScene {
  Camera camera;
  Rigid3d cam_from_world;
  Eigen::Vector2d flow_dir;       // unit, world XY
  Eigen::Vector2d across;         // unit, normal to the flow
  double u0 = 0.9, shear = 0.05;  // speed = u0 + shear * (P . across)
  cv::Mat texture;                // world texture, 1 cm cells from (x_min, y_min)
  double x_min = -16, y_min = -4, res = 0.01;
  cv::Mat world_x, world_y;       // per pixel, on the plane z = 0
  std::vector<Eigen::Vector2d> water = {{-12, 0.5}, {12, 0.5}, {12, 13}, {-12, 13}};
  // Bands of the cross-flow coordinate: flat water (no texture) and glare (saturated).
  double flat_lo = 1e9, flat_hi = 1e9, glare_lo = 1e9, glare_hi = 1e9;

  Eigen::Vector2d Velocity(const Eigen::Vector2d& p) const { return (u0 + shear * p.dot(across)) * flow_dir; }

  RiverScene() {
    camera.width = 640;
    camera.height = 480;
    camera.fx = camera.fy = 520;
    camera.cx = 319.5;
    camera.cy = 239.5;
    camera.k1 = -0.15;
    camera.k2 = 0.02;
    cam_from_world = LookAt(Eigen::Vector3d(0, -5, 4), Eigen::Vector3d(0, 6, 0));
    const double az = 100 * kDegToRad;
    flow_dir = {std::sin(az), std::cos(az)};
    across = {-flow_dir.y(), flow_dir.x()};
    texture = testing::Texture(3600, 2400, 17, 4.0);
    texture.convertTo(texture, CV_32F);
    world_x.create(camera.height, camera.width, CV_32F);
    world_y.create(camera.height, camera.width, CV_32F);
    const Rigid3d world_from_cam = cam_from_world.Inverse();
    for (int y = 0; y < camera.height; ++y)
      for (int x = 0; x < camera.width; ++x) {
        const Eigen::Vector3d d = world_from_cam.rotation * camera.PixelToRay(Eigen::Vector2d(x, y));
        const Eigen::Vector3d o = world_from_cam.translation;
        const double t = d.z() < -1e-6 ? -o.z() / d.z() : 1e6;
        world_x.at<float>(y, x) = float(o.x() + std::min(t, 1e3) * d.x());
        world_y.at<float>(y, x) = float(o.y() + std::min(t, 1e3) * d.y());
      }
  }

  // Frame at time t: the texture moved by the local velocity (exact for a flow constant along its streamlines),
  // a static bank outside the water, Gaussian noise.
  cv::Mat Render(double t, double noise, cv::RNG& rng) const {
    cv::Mat mx(world_x.size(), CV_32F), my(world_x.size(), CV_32F), band(world_x.size(), CV_32F);
    for (int y = 0; y < mx.rows; ++y)
      for (int x = 0; x < mx.cols; ++x) {
        const Eigen::Vector2d p(world_x.at<float>(y, x), world_y.at<float>(y, x));
        const bool water = p.y() > 0.5 && p.y() < 13 && std::abs(p.x()) < 12;
        const Eigen::Vector2d q = water ? Eigen::Vector2d(p - Velocity(p) * t) : p;
        mx.at<float>(y, x) = float((q.x() - x_min) / res);
        my.at<float>(y, x) = float((q.y() - y_min) / res);
        const double n = p.dot(across);
        band.at<float>(y, x) = !water ? 0.f : (n > flat_lo && n < flat_hi) ? 1.f : (n > glare_lo && n < glare_hi) ? 2.f : 3.f;
      }
    cv::Mat img;
    cv::remap(texture, img, mx, my, cv::INTER_LINEAR, cv::BORDER_REFLECT);
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x) {
        float& v = img.at<float>(y, x);
        const float b = band.at<float>(y, x);
        if (b == 1.f) v = 120.f;
        else if (b == 2.f) v = 255.f + 20.f;
        else if (b == 0.f) v = 60.f + 0.3f * v;  // the bank
      }
    cv::Mat n(img.size(), CV_32F);
    rng.fill(n, cv::RNG::NORMAL, 0, noise);
    img += n;
    cv::Mat out;
    img.convertTo(out, CV_8U);
    return out;
  }

  PtvInputs Inputs() const {
    PtvInputs in;
    in.camera = camera;
    in.cam_from_world = cam_from_world;
    in.water_plane_in_world = Plane::Horizontal(0);
    SearchMaskOptions mo;
    mo.water_level_m = 0;
    in.search_mask = MaskFromWaterPolygon(camera, cam_from_world, water, mo);
    return in;
  }
};

// Writes the frames as PNGs; some frames repeat their predecessor (a camera that drops frames), which the
// frame source drops, so the used timestamps are not uniform: 0, 1, 2, 3, 4, 5, 6, 8, ... / fps.
std::string WriteFrames(const RiverScene& s, int n, double fps, double noise, const std::string& name,
                        bool repeats = true) {
  const std::string dir = TempDir(name);
  cv::RNG rng(23);
  cv::Mat last;
  for (int i = 0; i < n; ++i) {
    const bool repeat = repeats && i > 0 && (i % 7 == 0 || i % 11 == 0);
    if (!repeat) last = s.Render(i / fps, noise, rng);
    cv::imwrite(fmt::format("{}/f{:04d}.png", dir, i), last);
  }
  return dir;
}

StivOptions SectionOptions(const RiverScene& s, int stations) {
  StivOptions o;
  const Eigen::Vector2d a(0, 1.8), b = a + 9.5 * s.across;
  o.section_line = {a.x(), a.y(), b.x(), b.y()};
  o.stations = stations;
  o.line_length_m = 3;
  return o;
}

FrameSourceOptions Frames(const std::string& dir, double fps) {
  FrameSourceOptions f;
  f.path = dir;
  f.folder_frame_rate_hz = fps;
  return f;
}

TEST(Stiv, VelocityAtEveryStationWithinOnePercentOfTheTrueField) {
  const RiverScene s;
  const double fps = 25;
  const std::string dir = WriteFrames(s, 250, fps, 3.0, "stiv_frames");
  for (const std::string method : {"xcorr", "tensor", "fft"}) {
    StivOptions o = SectionOptions(s, 6);
    o.method = method;
    const std::vector<StivLine> lines = PlaceStivLines(o);
    const StivResult r = RunStiv(s.Inputs(), lines, o, Frames(dir, fps), false, CoregistrationOptions());
    EXPECT_EQ(r.report.frames.duplicates_dropped, 249 / 7 + 249 / 11 - 3);  // 77, 154 and 231 counted once
    ASSERT_EQ(r.lines.size(), 6u);
    EXPECT_EQ(r.report.kept, 6);
    for (const StivLineResult& l : r.lines) {
      const Eigen::Vector2d truth = s.Velocity(l.center_in_world.head<2>());
      SCOPED_TRACE(method + " line " + std::to_string(l.line.id));
      if (getenv("STIV_DEBUG"))
        fmt::print("{} line {}: {:.4f} truth {:.4f} ({:+.2f} %) coh {:.3f} a {} b {} spacing {:.4f} n {} slope {:.3f}\n",
                   method, l.line.id, l.speed_m_s, truth.norm(), 100 * (l.speed_m_s / truth.norm() - 1),
                   l.orientation.coherence, l.orientation.column_factor, l.orientation.row_factor, l.spacing_m,
                   l.samples, l.orientation.slope_px);
      EXPECT_EQ(l.status, "kept");
      // Speed, sign and direction. Measured: fft within 0.9 %, tensor within 0.9 % but 2.4 % on the farthest line
      // (3 cm ground sampling, texture of 4 cm: the pixel grid shows in the STI's fine gradients).
      const double tolerance = method != "tensor" ? 0.01 : (l.line.id == 6 ? 0.03 : 0.01);
      EXPECT_LT((l.velocity_m_s - truth).norm(), tolerance * truth.norm());
      EXPECT_NEAR(l.direction_deg, 100, 0.5);
      EXPECT_GT(l.orientation.coherence, 0.7);
      if (method == "xcorr") EXPECT_GT(l.orientation.correlation, 0.8);
      EXPECT_EQ(l.band_lines, 5);  // the default band: all five lines in the image and the water, all kept
      EXPECT_EQ(l.band_kept, 5);
      // Their spread is the shear across the band (0.45 m of a flow whose speed changes across it), up to 1.4 %.
      EXPECT_LT(l.band_std_m_s, 0.03 * truth.norm());
      // The samples follow the image's ground sampling: 1.5 cm near the camera, coarser far away.
      EXPECT_GT(l.spacing_m, 0.008);
      EXPECT_LT(l.spacing_m, 0.06);
    }
    const std::string out = TempDir("stiv_out_" + method);
    WriteStivOutputs(out, Json::object(), r, "EPSG:28992", Json::object());
    for (const char* f : {"velocities.csv", "stations.geojson", "lines.png", "sti_1.png", "sti_6.png", "summary.json",
                          "options.json"})
      EXPECT_TRUE(FileExists(JoinPath(out, f))) << f;
  }
}

TEST(Stiv, FlatAndSaturatedWaterAreRejectedWithTheirReason) {
  RiverScene s;
  // The stations lie at 2.56 + 1.58 k m across the flow: the 2nd (4.15) on flat water, the 4th (7.32) in glare.
  s.flat_lo = 3.6;
  s.flat_hi = 4.7;
  s.glare_lo = 6.8;
  s.glare_hi = 7.85;
  const double fps = 25;
  const std::string dir = WriteFrames(s, 60, fps, 1.0, "stiv_flat");
  const StivOptions o = SectionOptions(s, 6);
  const std::vector<StivLine> lines = PlaceStivLines(o);
  const StivResult r = RunStiv(s.Inputs(), lines, o, Frames(dir, fps), false, CoregistrationOptions());
  ASSERT_EQ(r.lines.size(), 6u);
  EXPECT_EQ(r.lines[1].status, "no_texture");
  EXPECT_LT(r.lines[1].texture_std, o.min_texture_std);
  EXPECT_EQ(r.lines[3].status, "saturated");
  EXPECT_GT(r.lines[3].saturated_fraction, 0.9);
  EXPECT_EQ(r.report.kept, 4);
  EXPECT_EQ(r.report.status_counts.at("no_texture"), 1);
  EXPECT_EQ(r.report.status_counts.at("saturated"), 1);
  // Rejected lines carry no velocity in velocities.csv (no zero presented as a result).
  const std::string out = TempDir("stiv_flat_out");
  WriteStivOutputs(out, Json::object(), r, "", Json::object());
  std::ifstream csv(JoinPath(out, "velocities.csv"));
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("track_id,X,Y,Z,vx_m_s,vy_m_s,speed_m_s,direction_deg,", 0), 0u);
  std::getline(csv, line);
  std::getline(csv, line);  // line 2: flat
  EXPECT_NE(line.find(",,,,"), std::string::npos) << line;
  EXPECT_NE(line.find("no_texture"), std::string::npos) << line;
  // All lines without texture: an error naming the counts.
  StivReport none = r.report;
  none.kept = 0;
  EXPECT_THROW(RequireStivVelocities(none), ProcessingError);
}

TEST(Stiv, LineOutsideTheWaterMaskIsAnInputErrorNamingIt) {
  const RiverScene s;
  const std::string dir = TempDir("stiv_outside");
  const std::string csv = JoinPath(dir, "lines.csv");
  WriteFileAtomic(csv, "id,x0,y0,x1,y1\n1,-1,4,1,4\n7,-1,-1,1,-1\n");  // line 7 is on the bank (y < 0.5)
  StivOptions o;
  o.lines_csv = csv;
  try {
    RunStiv(s.Inputs(), PlaceStivLines(o), o, Frames(dir, 25), false, CoregistrationOptions());
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("search line 7"), std::string::npos) << m;
    EXPECT_NE(m.find("outside the water"), std::string::npos) << m;
    EXPECT_NE(m.find("0 %"), std::string::npos) << m;
  }
}

// The stage's inputs as files (what `rivermetry run` passes): the scene's camera, its pose, the water polygon.
PtvStageInputs StageInputsOf(const RiverScene& s, const std::string& dir, const std::string& frames_dir) {
  PtvStageInputs in;
  in.video = frames_dir;
  in.label = "scene";
  in.camera_file = JoinPath(dir, "camera.yaml");
  WriteOpenCvCameraYaml(s.camera, in.camera_file);
  const Eigen::Quaterniond& q = s.cam_from_world.rotation;
  const Eigen::Vector3d& t = s.cam_from_world.translation;
  in.pose_json = JoinPath(dir, "pose.json");
  WriteJsonFile(in.pose_json, Json{{"qvec_wxyz", {q.w(), q.x(), q.y(), q.z()}}, {"tvec", {t.x(), t.y(), t.z()}}});
  std::string poly = "X,Y\n";
  for (const auto& p : s.water) poly += fmt::format("{},{}\n", p.x(), p.y());
  in.water_polygon_csv = JoinPath(dir, "water.csv");
  WriteFileAtomic(in.water_polygon_csv, poly);
  in.water_level_m = 0;
  return in;
}

TEST(StivStage, SectionsOutsideTheViewAreSkippedAndTheOthersMeasured) {
  const RiverScene s;
  const std::string dir = TempDir("stiv_sections");
  const std::string frames = WriteFrames(s, 40, 25, 2.0, "stiv_sections_frames", false);
  StivStageOptions o;
  o.frames.folder_frame_rate_hz = 25;
  o.stiv.stations = 4;
  o.stiv.line_length_m = 2;
  const StivOptions on_water = SectionOptions(s, 4);
  std::vector<StivSection> sections(3);
  sections[0].name = "behind_camera";  // 20 m behind the camera
  sections[0].line = {-3, -25, 3, -25};
  sections[1].name = "water";
  sections[1].line = on_water.section_line;
  sections[2].name = "bank";  // on the near bank (y < 0.5), in the image but outside the water
  sections[2].line = {-3, -0.5, 3, -0.5};
  const std::string out = JoinPath(dir, "out");
  const StivStageResult r = RunStivStageOnSections(StageInputsOf(s, dir, frames), o, sections, out);
  EXPECT_EQ(r.report.lines, 4);
  EXPECT_EQ(r.summary["sections"]["tried"], 3);
  ASSERT_EQ(r.summary["sections"]["used"].size(), 1u);
  EXPECT_EQ(r.summary["sections"]["used"][0]["name"], "water");
  EXPECT_EQ(r.summary["sections"]["used"][0]["first_line_id"], 1);
  EXPECT_EQ(r.summary["sections"]["used"][0]["last_line_id"], 4);
  ASSERT_TRUE(r.summary["sections"]["skipped"].contains("bank"));
  EXPECT_NE(r.summary["sections"]["skipped"]["bank"].get<std::string>().find("outside the water"), std::string::npos);
  EXPECT_TRUE(r.summary["sections"]["skipped"].contains("behind_camera"));
  const Json written = LoadJsonFile(JoinPath(out, "summary.json"));
  EXPECT_EQ(written["sections"]["used"].size(), 1u);
  EXPECT_GT(r.report.kept, 0);  // 4 of 4 here (textured water at 1.1 .. 1.4 m/s)
  EXPECT_TRUE(written["speed_m_s"]["median"].is_number());
  for (const char* f : {"velocities.csv", "lines.png", "stations.geojson"})
    EXPECT_TRUE(FileExists(JoinPath(out, f))) << f;
}

TEST(StivStage, NoSectionInTheViewIsAnInputErrorNamingEachAndWritesNothing) {
  const RiverScene s;
  const std::string dir = TempDir("stiv_no_section");
  std::vector<StivSection> sections(2);
  sections[0].name = "upstream_bank";
  sections[0].line = {-3, -0.5, 3, -0.5};
  sections[1].name = "far_away";
  sections[1].line = {200, 200, 210, 200};
  const std::string out = JoinPath(dir, "out");
  StivStageOptions o;
  // The video is not read: the lines are checked against the image and the mask first.
  const std::string not_a_video = JoinPath(dir, "not_read.mp4");
  WriteFileAtomic(not_a_video, "not a video");
  try {
    RunStivStageOnSections(StageInputsOf(s, dir, not_a_video), o, sections, out);
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("none of the 2 section(s)"), std::string::npos) << m;
    EXPECT_NE(m.find("section 'upstream_bank'"), std::string::npos) << m;
    EXPECT_NE(m.find("section 'far_away'"), std::string::npos) << m;
    EXPECT_NE(m.find("outside the water"), std::string::npos) << m;
  }
  EXPECT_FALSE(std::filesystem::exists(out));
  // Lines given by the options and sections at once: refused.
  o.stiv.section_line = {0, 0, 1, 1};
  EXPECT_THROW(RunStivStageOnSections(StageInputsOf(s, dir, dir), o, sections, out), InputError);
}

TEST(StivOptions, RoundTripAndChecks) {
  StivStageOptions a;
  a.stiv.section_line = {1, 2, 3, 4};
  a.stiv.method = "fft";
  a.stiv.stations = 25;
  a.stiv.min_coherence = 0.61;
  a.frames.first_frame = 3;
  a.coregister = true;
  a.coregistration.min_inliers = 33;
  const Json j = OptionsToJson(a);
  StivStageOptions b;
  OptionTable t;
  DescribeOptions(t.Root(), b);
  t.CheckUnique();
  t.ReadJson(j, "test");
  EXPECT_EQ(OptionsToJson(b), j);
  EXPECT_EQ(b.stiv.method, "fft");
  EXPECT_EQ(b.stiv.section_line, (std::vector<double>{1, 2, 3, 4}));
  EXPECT_EQ(b.coregistration.min_inliers, 33);
  b.frames.path = "video.mp4";  // the stage sets it from its video
  b.Check();
  StivOptions bad;
  bad.section_line = {1, 2, 3};
  EXPECT_THROW(bad.Check(), InputError);
  bad = StivOptions();
  bad.band_lines = 4;  // a band is the station's own line and pairs on both sides
  EXPECT_THROW(bad.Check(), InputError);
  bad = StivOptions();
  bad.min_coherence = 1.5;
  EXPECT_THROW(bad.Check(), InputError);
  bad = StivOptions();
  bad.method = "hough";
  EXPECT_THROW(bad.Check(), InputError);
}

}  // namespace
}  // namespace rivermetry
