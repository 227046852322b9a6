// LSPIV and STIV on the texture-only virtual river (simulation/water_texture.h): no particles, foam and ripples
// advected exactly by the true surface velocity, deformed by its shear and renewed every `renewal_s` (0.8 s here,
// under a second as issue 22 asks), standing ripples, glare, sensor noise, H.264. 1920x1080 at 25 fps, the fixed
// bank camera with its pose from a resection of the GCP pixels (0.3 px noise). Truth: VirtualRiver::SurfaceVelocity
// at each vector, the true section's discharge.
//
// TextureRiverShortClip runs always (a 1.6 s clip). The 4 s clips and the UAV are opt-in (RIVERMETRY_LONG_TESTS=1):
// ~1.5 CPU s per frame to render, several CPU minutes per suite, more than the CI budget allows.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/csv.h"
#include "core/file_util.h"
#include "core/error.h"
#include "core/stats.h"
#include "discharge/discharge.h"
#include "simulation/render.h"
#include "simulation/scene.h"
#include "simulation/survey.h"
#include "simulation/video.h"
#include "testing/discharge_synthetic.h"
#include "testing/virtual_river_mesh.h"
#include "tests/test_util.h"
#include "tests/velocimetry/speed_errors.h"
#include "velocimetry/lspiv.h"
#include "velocimetry/ptv.h"
#include "velocimetry/ptv_io.h"
#include "velocimetry/resection.h"
#include "velocimetry/search_mask.h"
#include "velocimetry/stiv.h"

namespace rivermetry {
namespace {

bool LongTests() {
  const char* v = std::getenv("RIVERMETRY_LONG_TESTS");
  return v != nullptr && std::string(v) == "1";
}


struct VideoSet {
  std::string dir;
  VideoReport report;
  const VideoViewTruth& View(const std::string& name) const {
    for (const auto& v : report.views)
      if (v.name == name) return v;
    throw std::runtime_error("no view " + name);
  }
};

// Renders the texture-only clips of the views named in `names` (fixed, uav). `lossless_dir` non-empty: every
// frame is also written there as a PNG (f_NNNN.png), the same frames before the H.264 encoder.
VideoSet Render(const VirtualRiver& river, double renewal_s, double duration_s, const std::vector<std::string>& names,
                const std::string& label, double scale = 1.0, const std::string& lossless_dir = "") {
  SurveyOptions so = SurveyPreset("texture");
  // scale < 1: the same view at a lower resolution (same field of view: width, height and focal scaled).
  so.video_width = int(std::lround(so.video_width * scale));
  so.video_height = int(std::lround(so.video_height * scale));
  so.video_focal_px *= scale;
  so.video.duration_s = duration_s;
  so.video.texture.renewal_s = renewal_s;
  std::vector<VideoViewOptions> views;
  for (const auto& v : DefaultVideoViews(river, so))
    if (std::find(names.begin(), names.end(), v.name) != names.end()) views.push_back(v);
  VideoSet s;
  s.dir = testing::TempDir(label);
  const Appearance appearance(river, AppearanceOptions{});
  std::function<void(int, int, const cv::Mat&)> keep;
  if (!lossless_dir.empty()) {
    EnsureDirectory(lossless_dir);
    keep = [&](int, int frame, const cv::Mat& bgr) {
      cv::imwrite(JoinPath(lossless_dir, fmt::format("f_{:04d}.png", frame)), bgr, {cv::IMWRITE_PNG_COMPRESSION, 1});
    };
  }
  s.report = RenderVideos(river, appearance, views, so.video, s.dir, keep);
  return s;
}

// The fixed view's inputs: pose from the resection of its GCP pixels (0.3 px noise), mask from the bed mesh.
PtvInputs FixedInputs(const VirtualRiver& river, const VideoSet& s) {
  const VideoViewTruth& view = s.View("fixed");
  std::map<std::string, Eigen::Vector3d> world;
  for (const auto& g : river.Gcps()) world[g.id] = g.point_in_world;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.3);
  std::vector<GcpPixel> gcps;
  for (const auto& o : ReadImageObservations(s.dir + "/video_fixed_gcp_observations.csv"))
    gcps.push_back({o.id, world.at(o.id), o.pixel + Eigen::Vector2d(noise(rng), noise(rng))});
  PtvInputs in;
  in.camera = view.camera;
  in.cam_from_world = ResectCamera(view.camera, gcps).cam_from_world;
  in.water_plane_in_world = river.WaterPlane();
  SearchMaskOptions mo;
  mo.water_level_m = river.WaterLevel();
  mo.erode_px = 3;
  in.search_mask = MaskFromMesh(view.camera, in.cam_from_world, testing::VirtualRiverBedMesh(river), mo);
  return in;
}

// The truth section nearest to where the camera's optical axis meets the water.
SectionLine SectionInView(const VirtualRiver& river, const PtvInputs& in) {
  const Ray axis = PixelRayInWorld(in.camera, in.cam_from_world, {in.camera.cx, in.camera.cy});
  const Eigen::Vector2d c = axis.At((river.WaterLevel() - axis.origin.z()) / axis.direction.z()).head<2>();
  SectionLine best;
  double d = 1e300;
  for (const SectionLine& l : river.TruthSections()) {
    const double dl = (0.5 * (l.a + l.b) - c).norm();
    if (dl < d) d = dl, best = l;
  }
  return best;
}

struct FieldErrors {
  int n = 0;
  double median = 1, p90 = 1;      // |speed - true| / true
  double vector_median = 1;        // |v - v_true| / |v_true|
};

FieldErrors Evaluate(const VirtualRiver& river, const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& pv) {
  std::vector<double> e, ev;
  for (const auto& [p, v] : pv) {
    const Eigen::Vector2d t = river.SurfaceVelocity(p.x(), p.y());
    if (t.norm() < 1e-6) continue;
    e.push_back(std::abs(v.norm() - t.norm()) / t.norm());
    ev.push_back((v - t).norm() / t.norm());
  }
  FieldErrors f;
  f.n = int(e.size());
  if (f.n) f.median = Quantile(e, 0.5), f.p90 = Quantile(e, 0.9), f.vector_median = Quantile(ev, 0.5);
  return f;
}

std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> Kept(const LspivResult& r) {
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> out;
  for (const LspivVector& v : r.vectors)
    if (v.status == "kept") out.emplace_back(v.position_in_world.head<2>(), v.velocity_m_s);
  return out;
}

// Fraction of the section's wetted width with a kept vector within `radius_m` (sampled every 5 cm).
double WidthCoverage(const VirtualRiver& river, const SectionLine& line,
                     const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& pv, double radius_m) {
  int wet = 0, covered = 0;
  const double len = (line.b - line.a).norm();
  for (double s = 0; s <= len; s += 0.05) {
    const Eigen::Vector2d p = line.a + (line.b - line.a) * (s / len);
    if (!river.IsWet(p.x(), p.y())) continue;
    ++wet;
    for (const auto& [q, v] : pv)
      if ((q - p).norm() <= radius_m) {
        ++covered;
        break;
      }
  }
  return wet ? double(covered) / wet : 0;
}

// Discharge at the section from measured surface velocities, the true profile (5 cm, 5 mm bed noise), the true
// level with 1 cm uncertainty and the true velocity coefficient (±0.01): what the velocities alone cost.
// `min_tracks_per_station` 1 for STIV (one velocity per search line).
discharge::DischargeReport DischargeFrom(const VirtualRiver& river, const SectionLine& line,
                                         const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& pv,
                                         int min_tracks_per_station = 3) {
  discharge::DischargeOptions o;
  o.min_tracks_per_station = min_tracks_per_station;
  o.coefficient.constant = river.VelocityCoefficient();
  o.coefficient.standard_uncertainty = 0.01;
  o.monte_carlo_draws = 1000;
  o.uncertainty_budget = false;
  o.bed_std_m = 0.01;
  std::vector<discharge::SurfaceTrack> tracks;
  for (const auto& [p, v] : pv) tracks.push_back({p, v});
  return discharge::ComputeDischarge(discharge::ProfileFromVirtualRiver(river, line, 0.05, 0.005), tracks,
                                     {river.WaterLevel(), 0.01}, o);
}

// The figures issue 22 asks of an LSPIV field on the section in view.
struct LspivFigures {
  FieldErrors e;
  double coverage = 0, q_m3s = 0, q_p025 = 0, q_p975 = 0, q_true = 0, q_err = 1;
};
LspivFigures Figures(const VirtualRiver& river, const PtvInputs& in, const LspivResult& r, const std::string& label) {
  const auto kept = Kept(r);
  LspivFigures f;
  f.e = Evaluate(river, kept);
  const SectionLine line = SectionInView(river, in);
  f.coverage = WidthCoverage(river, line, kept, r.grid_step_px * r.grid.cell_size_m);
  const discharge::DischargeReport q = DischargeFrom(river, line, kept);
  f.q_m3s = q.discharge_m3s;
  f.q_p025 = q.uncertainty.p025_m3s;
  f.q_p975 = q.uncertainty.p975_m3s;
  f.q_true = river.TrueSection(line).discharge_m3s;
  f.q_err = (f.q_m3s - f.q_true) / f.q_true;
  std::cout << label << ": ortho " << r.grid.cols << "x" << r.grid.rows << " cells of " << r.grid.cell_size_m
            << " m, step " << r.report.frame_step << " (up to " << r.report.frame_step_max << " for "
            << r.report.windows_longer_step << " slow windows), " << f.e.n << " of " << r.report.windows_water
            << " water windows kept; speed error median " << f.e.median * 100 << " %, p90 " << f.e.p90 * 100
            << " % (vector " << f.e.vector_median * 100 << " %); section " << line.id << " width covered "
            << f.coverage * 100 << " %; Q " << f.q_m3s << " vs " << f.q_true << " (" << f.q_err * 100 << " %), 95 % ["
            << f.q_p025 << ", " << f.q_p975 << "]; " << r.report.frames_per_second << " frames/s\n";
  return f;
}

class TextureRiver : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!LongTests()) GTEST_SKIP() << "set RIVERMETRY_LONG_TESTS=1 (renders a 4 s 1920x1080 texture-only clip)";
  }
  static void SetUpTestSuite() {
    if (!LongTests()) return;
    river_ = new VirtualRiver(SceneOptions{});
    const std::string dir = testing::TempDir("texture_river_fixed_lossless");
    fixed_ = new VideoSet(Render(*river_, 0.8, 4.0, {"fixed"}, "texture_river_fixed", 1.0, dir));
    lossless_ = new std::string(dir);
    inputs_ = new PtvInputs(FixedInputs(*river_, *fixed_));
  }
  static void TearDownTestSuite() {
    delete river_;
    delete fixed_;
    delete inputs_;
    if (lossless_) std::filesystem::remove_all(*lossless_);  // ~300 MB of PNGs
    delete lossless_;
  }
  static std::string Video() { return fixed_->dir + "/video_fixed.mp4"; }
  static VirtualRiver* river_;
  static VideoSet* fixed_;
  static PtvInputs* inputs_;
  static std::string* lossless_;  // the same frames as PNGs, before the encoder
};
VirtualRiver* TextureRiver::river_ = nullptr;
VideoSet* TextureRiver::fixed_ = nullptr;
PtvInputs* TextureRiver::inputs_ = nullptr;
std::string* TextureRiver::lossless_ = nullptr;

TEST_F(TextureRiver, LspivFixedBankCamera) {
  LspivOptions o;
  o.frames.path = Video();
  const LspivResult r = RunLspiv(*inputs_, o);
  const LspivFigures f = Figures(*river_, *inputs_, r, "texture fixed LSPIV (H.264)");
  EXPECT_GT(f.e.n, 100);
  EXPECT_LT(f.e.median, 0.03);  // issue 22's target; measured 1.9 % (2.9 % before the per-window step)
  // Issue 22's p90 <= 8 %: measured 7.3 % (18 % before slow windows got their own longer step and the
  // zero-displacement exclusion; 8.4 % with those but every pair at each step, before pass 2 took a pair per
  // step). What is left is the slow, faint water at the far bank: the encoder's coding of its texture pulls it
  // towards zero (the same frames before the encoder, LspivFixedBankCameraLosslessFrames below: 6.1 %), not the
  // median background (a background that cancels the static scene exactly, each frame minus the frame half the
  // clip away, left the far-bank bias as it was).
  EXPECT_LT(f.e.p90, 0.08);
  EXPECT_GT(f.coverage, 0.8);
  EXPECT_LT(std::abs(f.q_err), 0.05);
  EXPECT_LE(f.q_p025, f.q_true);
  EXPECT_GE(f.q_p975, f.q_true);
}

// The same frames as PNGs, before the H.264 encoder: what LSPIV reaches when the codec does not blur the slow
// water's faint texture. Issue 22's targets are asserted here.
TEST_F(TextureRiver, LspivFixedBankCameraLosslessFrames) {
  LspivOptions o;
  o.frames.path = *lossless_;
  o.frames.folder_frame_rate_hz = 25;
  const LspivResult r = RunLspiv(*inputs_, o);
  const LspivFigures f = Figures(*river_, *inputs_, r, "texture fixed LSPIV (lossless frames)");
  EXPECT_GT(f.e.n, 100);
  EXPECT_LT(f.e.median, 0.03);  // measured 1.7 %
  EXPECT_LT(f.e.p90, 0.08);     // measured 6.1 % (7.8 % before the per-window step)
  EXPECT_GT(f.coverage, 0.8);   // measured 88 %
  EXPECT_LT(std::abs(f.q_err), 0.05);  // measured −0.5 %
  EXPECT_LE(f.q_p025, f.q_true);
  EXPECT_GE(f.q_p975, f.q_true);
}

// STIV at 12 stations on the wetted part of the section in view (0.6 m inside its wet edges: a station whose
// line leaves the water is an input error for the whole run, so a user places them on the water), 3 m lines
// along the section's normal, the default band of 5 lines; errors of the component along the line against
// the true field, and the discharge from the stations.
struct StivFigures {
  int kept = 0, within_5 = 0, lines = 0;
  double median = 1, worst = 1, q_err = 1, q_p025 = 0, q_p975 = 0, q_true = 0;
};
StivFigures StivAtTheSection(const VirtualRiver& river, const PtvInputs& in, const std::string& video, int band_lines,
                             const std::string& label) {
  const SectionLine line = SectionInView(river, in);
  const std::vector<SectionSample> samples = river.SampleSection(line, 0.05);
  double s0 = 1e9, s1 = -1e9;
  for (const auto& s : samples)
    if (s.depth_m > 0.05) s0 = std::min(s0, s.station_m), s1 = std::max(s1, s.station_m);
  const double len = (line.b - line.a).norm();
  const Eigen::Vector2d a = line.a + (line.b - line.a) * (s0 + 0.6) / len, b = line.a + (line.b - line.a) * (s1 - 0.6) / len;
  StivOptions so;
  so.section_line = {a.x(), a.y(), b.x(), b.y()};
  so.stations = 12;
  so.band_lines = band_lines;
  FrameSourceOptions fo;
  fo.path = video;
  const StivResult r = RunStiv(in, PlaceStivLines(so), so, fo, false, CoregistrationOptions{});
  std::vector<double> errors;
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> kept;
  StivFigures f;
  f.lines = int(r.lines.size());
  f.worst = 0;
  std::string per_station;
  for (const StivLineResult& l : r.lines) {
    const Eigen::Vector2d t = river.SurfaceVelocity(l.line.Center().x(), l.line.Center().y());
    const double err = std::abs(l.along_m_s - t.dot(l.line.Direction())) / t.norm();
    per_station += fmt::format(" {:.1f}{}", err * 100, l.status == "kept" ? "" : "(" + l.status + ")");
    if (l.status != "kept") continue;
    f.worst = std::max(f.worst, err);
    f.within_5 += err <= 0.05;
    errors.push_back(err);
    kept.emplace_back(l.center_in_world.head<2>(), l.velocity_m_s);
  }
  f.kept = int(errors.size());
  f.median = errors.empty() ? 1.0 : Quantile(errors, 0.5);
  const discharge::DischargeReport q = DischargeFrom(river, line, kept, 1);
  f.q_true = river.TrueSection(line).discharge_m3s;
  f.q_err = (q.discharge_m3s - f.q_true) / f.q_true;
  f.q_p025 = q.uncertainty.p025_m3s;
  f.q_p975 = q.uncertainty.p975_m3s;
  std::cout << label << " STIV, band of " << band_lines << ": " << f.kept << " of " << f.lines
            << " stations kept, error per station (%):" << per_station << "; median " << f.median * 100 << " %, worst "
            << f.worst * 100 << " %, " << f.within_5 << " within 5 %; Q " << q.discharge_m3s << " vs " << f.q_true
            << " (" << f.q_err * 100 << " %), 95 % [" << f.q_p025 << ", " << f.q_p975 << "]; "
            << r.report.frames_per_second << " frames/s\n";
  return f;
}

void ExpectStivTargets(const StivFigures& f) {
  EXPECT_EQ(f.kept, f.lines);         // every station has texture
  EXPECT_EQ(f.within_5, f.kept);      // issue 22: <= 5 % at each station
  EXPECT_LT(f.median, 0.03);
  EXPECT_LT(std::abs(f.q_err), 0.05);
  EXPECT_LE(f.q_p025, f.q_true);
  EXPECT_GE(f.q_p975, f.q_true);
}

TEST_F(TextureRiver, StivFixedBankCamera) {
  // Measured (xcorr, the default band of 5 lines over 0.45 m): median 0.71 %, worst 2.6 %, Q -0.26 %. One 3 m
  // line per station: median 1.5 %, worst 6.7 % (one 2 m line, before the band: worst 5.5 %).
  const StivFigures f = StivAtTheSection(*river_, *inputs_, Video(), StivOptions{}.band_lines, "texture fixed (draw 1)");
  ExpectStivTargets(f);
  StivAtTheSection(*river_, *inputs_, Video(), 1, "texture fixed (draw 1)");  // for the record
}

TEST_F(TextureRiver, PtvKeepsFewTracksOnTextureOnlyWater) {
  PtvOptions o;
  o.frames.path = Video();
  const PtvResult r = RunPtv(*inputs_, o);
  const testing::SpeedErrors e = testing::RelativeSpeedErrors(
      r, [](const Eigen::Vector2d& xy) { return river_->SurfaceVelocity(xy.x(), xy.y()); });
  std::cout << "texture fixed PTV: " << r.report.tracks_total << " tracks, " << e.n << " kept, median error "
            << e.median * 100 << " %\n";
  // What issue 22 says of this water: PTV keeps almost no track (measured 8 of 4,158).
  EXPECT_LT(e.n, 0.02 * r.report.tracks_total);
}

// Always run (CI, ~1 min): the fixed view at full resolution but only 1.6 s (40 frames), renewal 0.8 s, so that
// LSPIV on texture-only water is checked on every run, not only with RIVERMETRY_LONG_TESTS. (At half resolution,
// 960x540, the texture falls below the pixel footprint: measured median 7.5 %, 12 % of the width covered.)
TEST(TextureRiverShortClip, LspivFixedBankCamera) {
  const VirtualRiver river{SceneOptions{}};
  const VideoSet s = Render(river, 0.8, 1.6, {"fixed"}, "texture_river_short");  // 1920x1080
  const PtvInputs in = FixedInputs(river, s);
  LspivOptions o;
  o.frames.path = s.dir + "/video_fixed.mp4";
  const LspivResult r = RunLspiv(in, o);
  const auto kept = Kept(r);
  const FieldErrors e = Evaluate(river, kept);
  const SectionLine line = SectionInView(river, in);
  const double coverage = WidthCoverage(river, line, kept, r.grid_step_px * r.grid.cell_size_m);
  const discharge::DischargeReport q = DischargeFrom(river, line, kept);
  const double truth = river.TrueSection(line).discharge_m3s;
  std::cout << "texture fixed LSPIV, 1.6 s: " << e.n << " kept, speed error median " << e.median * 100 << " %, p90 "
            << e.p90 * 100 << " %; width covered " << coverage * 100 << " %; Q " << q.discharge_m3s << " vs " << truth
            << ", 95 % [" << q.uncertainty.p025_m3s << ", " << q.uncertainty.p975_m3s << "]\n";
  // Measured: 3,229 kept, median 2.8 %, p90 11 %, 69 % of the width, Q −0.2 % with the truth inside the interval
  // (before the per-window step: 4,206 kept, 3.6 % / 20 % / 79 % / −2.1 %: the slow far-bank windows that now
  // find no peak at their longer step were kept then, 10-35 % low; measured at the common step after all they
  // bring that bias back; a pair every common step at the longer steps too gave 71 % for 30 % more CPU). The 4 s
  // clip of the opt-in test reaches 1.9 % / 7.3 % / 86 %. Asserted at the level reached.
  EXPECT_GT(e.n, 3000);
  EXPECT_LT(e.median, 0.04);
  EXPECT_LT(e.p90, 0.14);
  EXPECT_GT(coverage, 0.65);
  EXPECT_LT(std::abs(q.discharge_m3s - truth) / truth, 0.05);
  EXPECT_LE(q.uncertainty.p025_m3s, truth);
  EXPECT_GE(q.uncertainty.p975_m3s, truth);

  // STIV on the same 1.6 s clip, every run (the 4 s clips and their 5 % per station are opt-in), with the default
  // band and with one line per station. Measured: band median 1.38 %, worst 7.9 % (the station 0.6 m inside the
  // far wet edge), Q -1.3 %; one line median 2.36 %, worst 5.8 %. Two renewals of the texture are too few for 5 %
  // at every station; the 4 s clips reach it (worst 2.6-4.0 %).
  const StivFigures band = StivAtTheSection(river, in, o.frames.path, StivOptions{}.band_lines, "texture fixed, 1.6 s");
  const StivFigures one = StivAtTheSection(river, in, o.frames.path, 1, "texture fixed, 1.6 s");
  EXPECT_EQ(band.kept, band.lines);
  EXPECT_LT(band.median, 0.02);
  EXPECT_LT(band.worst, 0.10);
  EXPECT_LT(std::abs(band.q_err), 0.05);
  EXPECT_LE(band.q_p025, band.q_true);
  EXPECT_GE(band.q_p975, band.q_true);
  EXPECT_LT(band.median, one.median);  // the band averages the single lines' scatter
}

TEST(TextureRiverLong, LspivHoveringUavWithCoregistration) {
  if (!LongTests()) GTEST_SKIP() << "set RIVERMETRY_LONG_TESTS=1 (renders a 1920x1080 UAV clip, several CPU minutes)";
  const VirtualRiver river{SceneOptions{}};
  const VideoSet s = Render(river, 0.8, 4.0, {"uav"}, "texture_river_uav");
  const VideoViewTruth& view = s.View("uav");
  PtvInputs in;
  in.camera = view.camera;
  in.cam_from_world = view.cam_from_world.front();
  in.water_plane_in_world = river.WaterPlane();
  SearchMaskOptions mo;
  mo.water_level_m = river.WaterLevel();
  mo.erode_px = 3;
  in.search_mask = MaskFromMesh(view.camera, in.cam_from_world, testing::VirtualRiverBedMesh(river), mo);
  LspivOptions o;
  o.frames.path = s.dir + "/video_uav.mp4";
  o.coregister = true;
  const LspivResult r = RunLspiv(in, o);
  const FieldErrors e = Evaluate(river, Kept(r));
  std::cout << "texture UAV LSPIV: " << r.report.coregistration.registered << "/" << r.report.coregistration.frames
            << " registered, " << e.n << " kept, speed error median " << e.median * 100 << " %, p90 " << e.p90 * 100
            << " %\n";
  // Measured: 1,999 kept, median 2.3 %, p90 7.2 % (before the background was removed for co-registered frames too: median 78 %, the
  // bed seen through the water correlated at zero displacement).
  EXPECT_GT(e.n, 1000);
  EXPECT_LT(e.median, 0.04);  // issue 22's target
}

// Issue 22: at which renewal time does LSPIV stop working? 1.6 s clips (40 frames) of the fixed view at full
// resolution, the texture renewed every 0.2 / 0.4 / 0.8 / 1.6 s, default options; figures printed (and in
// docs/velocimetry.md). Opt-in: four renders.
TEST(TextureRiverLong, LspivRenewalSweep) {
  if (!LongTests()) GTEST_SKIP() << "set RIVERMETRY_LONG_TESTS=1 (renders four 1.6 s 1920x1080 clips)";
  const VirtualRiver river{SceneOptions{}};
  std::map<double, LspivFigures> by_renewal;
  for (const double renewal : {0.2, 0.4, 0.8, 1.6}) {
    const VideoSet s = Render(river, renewal, 1.6, {"fixed"}, fmt::format("texture_river_renewal_{}", renewal));
    const PtvInputs in = FixedInputs(river, s);
    LspivOptions o;
    o.frames.path = s.dir + "/video_fixed.mp4";
    try {
      const LspivResult r = RunLspiv(in, o);
      by_renewal[renewal] = Figures(river, in, r, fmt::format("LSPIV renewal {} s, 1.6 s clip", renewal));
    } catch (const ProcessingError& e) {
      std::cout << "LSPIV renewal " << renewal << " s: " << e.what() << "\n";
    }
  }
  // Measured (median / p90, width covered, Q and whether the truth is inside its 95 % interval): 0.2 s 28 % / 58 %,
  // 22 %, -30 % (outside); 0.4 s 14 % / 44 %, 29 %, -14 % (outside); 0.8 s 2.8 % / 11 %, 69 %, -0.2 % (inside);
  // 1.6 s 2.4 % / 11 %, 78 %, -1.1 % (inside). LSPIV works from 0.8 s on and has stopped working at 0.4 s (with a
  // pair every frame step; before that, with every pair, 0.4 s still gave 5.1 %). The test asserts both sides, so
  // that a change that moves the limit shows here and in docs/velocimetry.md.
  for (const double renewal : {0.8, 1.6}) {
    ASSERT_TRUE(by_renewal.count(renewal)) << renewal;
    const LspivFigures& f = by_renewal[renewal];
    EXPECT_LT(f.e.median, 0.04) << renewal;
    EXPECT_LT(f.e.p90, 0.14) << renewal;
    EXPECT_GT(f.coverage, 0.65) << renewal;
    EXPECT_LT(std::abs(f.q_err), 0.05) << renewal;
    EXPECT_LE(f.q_p025, f.q_true) << renewal;
    EXPECT_GE(f.q_p975, f.q_true) << renewal;
  }
  for (const double renewal : {0.2, 0.4})
    if (by_renewal.count(renewal)) {  // or a ProcessingError: no vector at all
      EXPECT_GT(by_renewal[renewal].e.median, 0.1) << renewal;
      EXPECT_LT(by_renewal[renewal].coverage, 0.4) << renewal;
    }
}

// The same at two more draws of the texture (patterns, foam, noise): the per-station figure is the scatter of 4 s
// of texture renewed every 0.8 s. Measured with the default band: median 0.87 / 1.13 %, worst 2.6 / 4.0 %, Q +0.03 /
// -0.40 % (draws 2 / 3); one 3 m line per station: worst 7.4 / 10.1 %.
TEST(TextureRiverLong, StivEveryStationWithinFivePercentOverTextureDraws) {
  if (!LongTests()) GTEST_SKIP() << "set RIVERMETRY_LONG_TESTS=1 (renders two 4 s 1920x1080 clips)";
  const VirtualRiver river{SceneOptions{}};
  for (uint64_t draw : {2, 3}) {
    SurveyOptions so = SurveyPreset("texture");
    so.video.duration_s = 4.0;
    so.video.texture.renewal_s = 0.8;
    so.video.texture.seed = draw;
    std::vector<VideoViewOptions> views;
    for (const auto& v : DefaultVideoViews(river, so))
      if (v.name == "fixed") views.push_back(v);
    VideoSet s;
    s.dir = testing::TempDir(fmt::format("texture_river_stiv_draw_{}", draw));
    s.report = RenderVideos(river, Appearance(river, AppearanceOptions{}), views, so.video, s.dir);
    const PtvInputs in = FixedInputs(river, s);
    const std::string label = fmt::format("texture fixed (draw {})", draw);
    ExpectStivTargets(StivAtTheSection(river, in, s.dir + "/video_fixed.mp4", StivOptions{}.band_lines, label));
    StivAtTheSection(river, in, s.dir + "/video_fixed.mp4", 1, label);
  }
}

}  // namespace
}  // namespace rivermetry

