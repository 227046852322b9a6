// Real data: the Geul bank-camera video with six surveyed GCPs (pyorc example, ../shared/data/geul).
#include <algorithm>
#include <cmath>
#include <iostream>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/videoio.hpp>

#include "core/constants.h"
#include "core/geometry.h"
#include "core/stats.h"

#include "core/config.h"
#include "tests/test_util.h"
#include "velocimetry/lspiv.h"
#include "velocimetry/ortho.h"
#include "velocimetry/ptv.h"
#include "velocimetry/pyorc_config.h"
#include "velocimetry/resection.h"
#include "velocimetry/search_mask.h"
#include "velocimetry/stiv.h"

namespace rivermetry {
namespace {

TEST(Geul, ResectionFromSixGcpsWithTheGivenIntrinsics) {
  RM_REQUIRE_SHARED_DATA("geul");
  const PyorcCameraConfig cfg = ReadPyorcCameraConfig(shared_data_dir + "/geul/dk_cam_config.json");
  ASSERT_EQ(cfg.gcps.size(), 6u);
  EXPECT_NEAR(cfg.camera.fx, 1551.26, 0.01);
  EXPECT_NEAR(cfg.camera.k1, -0.3562, 1e-4);
  EXPECT_NEAR(cfg.water_level_m, 138.27, 1e-9);
  EXPECT_EQ(cfg.crs, "EPSG:28992");
  ASSERT_EQ(cfg.bbox_polygon.size(), 4u);
  ResectionOptions all;
  all.reject_outliers = false;
  all.max_rms_px = 20;
  const ResectionReport r_all = ResectCamera(cfg.camera, cfg.gcps, all);
  const ResectionReport r = ResectCamera(cfg.camera, cfg.gcps);
  for (const auto* rep : {&r_all, &r}) {
    std::cout << "geul resection (" << rep->num_inliers << " of 6 GCPs, start " << rep->start_solver << "): RMS "
              << rep->rms_px << " px, centre " << rep->center_in_world.transpose() << " +- "
              << rep->center_std_m.transpose() << " m, residuals px:";
    for (double v : rep->residual_px) std::cout << " " << v;
    std::cout << "\n";
  }
  // The camera stands on the bank above the water, a few metres from the GCPs.
  EXPECT_GT(r.center_in_world.z(), cfg.water_level_m + 1.0);
  EXPECT_LT(r.center_in_world.z(), cfg.water_level_m + 20.0);
  EXPECT_LT(r.rms_px, 5.0);  // hand-clicked GCPs on a 1080p frame with pyorc's fitted lens
  EXPECT_LT((r.center_in_world - r_all.center_in_world).norm(), 1.0);
}

}  // namespace
}  // namespace rivermetry

namespace rivermetry {
namespace {

// The clip's camera, pose (resection from the 6 GCPs) and water mask (pyorc's bbox).
PtvInputs GeulInputs(const PyorcCameraConfig& cfg) {
  PtvInputs in;
  in.camera = cfg.camera;
  in.cam_from_world = ResectCamera(cfg.camera, cfg.gcps).cam_from_world;
  in.water_plane_in_world = Plane::Horizontal(cfg.water_level_m);
  SearchMaskOptions mo;
  mo.water_level_m = cfg.water_level_m;
  in.search_mask = MaskFromWaterPolygon(cfg.camera, in.cam_from_world, cfg.bbox_polygon, mo);
  return in;
}

struct GeulPtvRun {
  PtvInputs in;
  PtvOptions o;
  PtvResult r;
};

// PTV on the clip, run once for the tests of this file (it takes most of their time).
const GeulPtvRun& GeulPtv(const std::string& shared_data_dir) {
  static GeulPtvRun* run = nullptr;
  if (!run) {
    run = new GeulPtvRun;
    const PyorcCameraConfig cfg = ReadPyorcCameraConfig(shared_data_dir + "/geul/dk_cam_config.json");
    run->in = GeulInputs(cfg);
    PtvOptions& o = run->o;
    o.frames.path = shared_data_dir + "/geul/dk_control.mp4";
    // Rippled shallow water at 10 fps changes quickly: a larger template, a wider search and a lower
    // score threshold than the paper's defaults (which keep ~1 track on this 1 s clip).
    o.tracker.template_size_px = 21;
    o.tracker.search_margin_px = 10;
    o.tracker.min_score = 0.4;
    // The surface pattern itself is tracked here (no floating particles): it changes frame to frame, so
    // templates follow it (paper style), and a 10-frame median is no static background.
    o.tracker.template_update = "previous";
    o.background = "off";
    run->r = RunPtv(run->in, o);
  }
  return *run;
}

TEST(Geul, PtvOnTheRealVideo) {
  RM_REQUIRE_SHARED_DATA("geul");
  const PyorcCameraConfig cfg = ReadPyorcCameraConfig(shared_data_dir + "/geul/dk_cam_config.json");
  const GeulPtvRun& run = GeulPtv(shared_data_dir);
  const PtvInputs& in = run.in;
  const PtvOptions& o = run.o;
  const PtvResult& r = run.r;
  const PtvReport& rep = r.report;
  std::cout << "geul PTV: " << rep.frames.frames_delivered << " frames, " << rep.tracks_total << " tracks, "
            << rep.tracks_kept << " kept, speed median " << rep.speed_median_m_s << " m/s (p10 " << rep.speed_p10_m_s
            << ", p90 " << rep.speed_p90_m_s << "), main direction " << rep.main_direction_deg << " deg\n";
  EXPECT_EQ(rep.frames.frames_delivered, 10);
  EXPECT_GE(rep.tracks_kept, 5);
  // Plausible for this small stream: decimetres per second.
  EXPECT_GT(rep.speed_median_m_s, 0.05);
  EXPECT_LT(rep.speed_median_m_s, 1.5);

  // Independent check of what the tracker follows: OpenCV's dense Farneback flow between consecutive
  // frames, sampled along every kept track and georeferenced on the same water plane, must give the same
  // velocity. (It does: the texture here is ripples without floating tracers, and both methods see it
  // move at ~0.2 m/s towards 10-25 deg azimuth, 40-50 deg off the bank line at 332 deg; docs/velocimetry.md.)
  // Measured: speed ratio 1.12, direction difference 14.5 deg (median over the 10 kept tracks).
  std::vector<cv::Mat> gray;
  {
    cv::VideoCapture cap(o.frames.path);
    cv::Mat f;
    while (cap.read(f)) {
      cv::Mat g;
      cv::cvtColor(f, g, cv::COLOR_BGR2GRAY);
      gray.push_back(g);
    }
  }
  ASSERT_EQ(gray.size(), 10u);
  std::vector<cv::Mat> flows(gray.size() - 1);
  for (size_t i = 0; i + 1 < gray.size(); ++i)
    cv::calcOpticalFlowFarneback(gray[i], gray[i + 1], flows[i], 0.5, 4, 21, 5, 7, 1.5, 0);
  auto on_water = [&](const Eigen::Vector2d& px) {
    return IntersectRayPlane(PixelRayInWorld(in.camera, in.cam_from_world, px), in.water_plane_in_world).point;
  };
  std::vector<double> speed_ratio, direction_diff;
  for (size_t t = 0; t < r.tracks.size(); ++t) {
    const TrackVelocity& v = r.velocities[t];
    if (!v.rejected_by.empty()) continue;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    int steps = 0;
    for (const TrackPoint& p : r.tracks[t].points) {
      if (p.seq + 1 >= int(gray.size())) continue;
      const int x = int(std::lround(p.pixel.x())), y = int(std::lround(p.pixel.y()));
      std::vector<double> fx, fy;  // median flow in a 9x9 window around the track point
      for (int dy = -4; dy <= 4; ++dy)
        for (int dx = -4; dx <= 4; ++dx) {
          const cv::Vec2f f = flows[p.seq].at<cv::Vec2f>(std::clamp(y + dy, 0, 1079), std::clamp(x + dx, 0, 1919));
          fx.push_back(f[0]);
          fy.push_back(f[1]);
        }
      const Eigen::Vector2d flow(Median(fx), Median(fy));
      const Eigen::Vector3d a = on_water(p.pixel), b = on_water(p.pixel + flow);
      sum += (b - a).head<2>() * rep.frames.effective_frame_rate_hz;
      ++steps;
    }
    ASSERT_GT(steps, 0);
    const Eigen::Vector2d dense = sum / steps;
    speed_ratio.push_back(dense.norm() / v.speed_m_s);
    const double az = std::atan2(dense.x(), dense.y()) * 180 / kPi;
    direction_diff.push_back(std::abs(std::remainder(az - v.direction_deg, 360.0)));
  }
  const double ratio = Median(speed_ratio), ddir = Median(direction_diff);
  std::cout << "geul dense-flow check over " << speed_ratio.size() << " kept tracks: speed ratio (Farneback / PTV) "
            << "median " << ratio << ", direction difference median " << ddir << " deg\n";
  EXPECT_NEAR(ratio, 1.0, 0.25);
  EXPECT_LT(ddir, 20.0);
  WritePtvOutputs(::rivermetry::testing::TempDir("geul_ptv"), o.ToJson(), r, cfg.crs, Json::object());
}

}  // namespace
}  // namespace rivermetry

// ---- LSPIV and STIV on the Geul clip, against PTV and OpenCV's dense optical flow.
namespace rivermetry {
namespace {

// LSPIV options for a 10-frame, 10 fps clip (each differs from the default for that reason):
LspivOptions GeulLspivOptions(const std::string& video) {
  LspivOptions o;
  o.frames.path = video;
  // The ripples decorrelate within one or two frames (PTV: 193 tracks end after one step) and move ~0.2 m/s,
  // i.e. 2 cm = several ortho cells per frame at 10 fps: consecutive frames (the automatic step aims at 6 cells
  // and may take 2-3 frames, leaving fewer and more decorrelated pairs).
  o.frame_step = 1;
  // Only 9 pairs exist: the predictor uses all of them (default 20 spread over a long clip).
  o.predictor_pairs = 9;
  // The window spacing of the figures in docs/velocimetry.md (the default). Measured on 21 Dec: at 0.5 1066 of
  // 6142 windows kept, median 0.258 m/s; at 0.25 420 of 2750 kept, median 0.253 m/s, LSPIV / Farneback 1.03 per
  // window, the same west > middle > east ordering.
  o.overlap = 0.5;
  return o;
}

struct GeulRun {
  PyorcCameraConfig cfg;
  PtvInputs in;
  LspivOptions options;
  LspivResult lspiv;
};

// LSPIV is run once for the tests below.
const GeulRun& GeulLspiv(const std::string& shared_data_dir) {
  static GeulRun* run = nullptr;
  if (!run) {
    run = new GeulRun;
    run->cfg = ReadPyorcCameraConfig(shared_data_dir + "/geul/dk_cam_config.json");
    run->in = GeulInputs(run->cfg);
    run->options = GeulLspivOptions(shared_data_dir + "/geul/dk_control.mp4");
    run->lspiv = RunLspiv(run->in, run->options);
  }
  return *run;
}

std::vector<const LspivVector*> Kept(const LspivResult& r) {
  std::vector<const LspivVector*> k;
  for (const LspivVector& v : r.vectors)
    if (v.status == "kept") k.push_back(&v);
  return k;
}

double AngleDiffDeg(double a, double b) { return std::abs(std::remainder(a - b, 360.0)); }

TEST(Geul, LspivOnTheRealVideoAgainstDenseFlowAndPtv) {
  RM_REQUIRE_SHARED_DATA("geul");
  const GeulRun& g = GeulLspiv(shared_data_dir);
  const LspivResult& r = g.lspiv;
  const LspivReport& rep = r.report;
  const std::vector<const LspivVector*> kept = Kept(r);
  std::cout << "geul LSPIV: " << rep.frames.frames_delivered << " frames, ortho " << rep.ortho.grid.cols << "x"
            << rep.ortho.grid.rows << " cells of " << rep.ortho.grid.cell_size_m * 1000 << " mm, step "
            << rep.frame_step << ", " << rep.pairs_used << " pairs, background " << rep.background_removed << ", "
            << rep.windows << " windows, " << rep.vectors_kept << " kept (rejected:";
  for (const auto& [k, n] : rep.rejected_by) std::cout << " " << k << " " << n;
  std::cout << "), speed median " << rep.speed_median_m_s << " m/s (p10 " << rep.speed_p10_m_s << ", p90 "
            << rep.speed_p90_m_s << "), main direction " << rep.main_direction_deg << " deg, predictor "
            << rep.predictor_median_px << " px/frame, texture contrast " << rep.texture_contrast << "\n";
  const std::string out = ::rivermetry::testing::TempDir("geul_lspiv");
  WriteLspivOutputs(out, OptionsToJson(g.options), r, g.in.camera, g.in.cam_from_world, g.cfg.crs, Json::object());
  std::cout << "geul LSPIV pictures: " << out << "/vectors_frame.png\n";
  ASSERT_FALSE(kept.empty());

  // Independent reference: OpenCV's Farneback dense flow between consecutive ORTHORECTIFIED frames (the same
  // grid as LSPIV, raw frames: no background removed), averaged over the 9 pairs, then the median flow over each
  // kept LSPIV window's water cells.
  const Orthorectifier ortho(g.in.camera, g.in.cam_from_world, g.cfg.water_level_m, g.in.search_mask,
                             g.options.ortho);
  ASSERT_EQ(ortho.grid().cols, r.grid.cols);
  ASSERT_EQ(ortho.grid().rows, r.grid.rows);
  std::vector<cv::Mat> orthos;
  {
    cv::VideoCapture cap(g.options.frames.path);
    cv::Mat f, grey, o;
    while (cap.read(f)) {
      cv::cvtColor(f, grey, cv::COLOR_BGR2GRAY);
      ortho.Rectify(grey, &o);
      orthos.push_back(o.clone());
    }
  }
  ASSERT_EQ(orthos.size(), 10u);
  // The same frames with their per-cell temporal median removed (static bed, banks, glare), computed here.
  std::vector<cv::Mat> moving(orthos.size());
  {
    cv::Mat median(orthos[0].size(), CV_8U);
    std::vector<uint8_t> px(orthos.size());
    for (int y = 0; y < median.rows; ++y)
      for (int x = 0; x < median.cols; ++x) {
        for (size_t k = 0; k < orthos.size(); ++k) px[k] = orthos[k].at<uint8_t>(y, x);
        std::nth_element(px.begin(), px.begin() + px.size() / 2, px.end());
        median.at<uint8_t>(y, x) = px[px.size() / 2];
      }
    for (size_t k = 0; k < orthos.size(); ++k) {
      cv::Mat d;
      cv::subtract(orthos[k], median, d, cv::noArray(), CV_16S);
      d.convertTo(moving[k], CV_8U, 2.0, 128.0);  // contrast x2 around mid-grey
    }
  }
  auto mean_flow_of = [](const std::vector<cv::Mat>& f) {
    cv::Mat mean = cv::Mat::zeros(f[0].size(), CV_32FC2);
    for (size_t i = 0; i + 1 < f.size(); ++i) {
      cv::Mat flow;
      cv::calcOpticalFlowFarneback(f[i], f[i + 1], flow, 0.5, 4, 21, 5, 7, 1.5, 0);
      mean += flow / double(f.size() - 1);
    }
    return mean;
  };
  const cv::Mat flow_raw = mean_flow_of(orthos), flow_moving = mean_flow_of(moving);
  const double dt = 1.0 / rep.frames.effective_frame_rate_hz, cell = r.grid.cell_size_m;
  const int half = g.options.window_px / 2;
  std::vector<double> dense_speed, lspiv_speed, ratio, ddir;
  std::vector<double> raw_speed, raw_ratio, raw_ddir;
  // Across the channel: each kept vector's position along the line joining the bbox's long sides' middles.
  const std::vector<Eigen::Vector2d>& bb = g.cfg.bbox_polygon;
  const Eigen::Vector2d west = 0.5 * (bb[0] + bb[1]), east = 0.5 * (bb[3] + bb[2]);
  std::vector<double> across_speed[3];
  for (const LspivVector* v : kept) {
    const double f = (v->position_in_world.head<2>() - west).dot(east - west) / (east - west).squaredNorm();
    across_speed[std::clamp(int(f * 3), 0, 2)].push_back(v->speed_m_s);
  }
  for (const LspivVector* v : kept) {
    const Eigen::Vector2d c = r.grid.CellOf(v->position_in_world.head<2>());
    // Median flow (cells per frame, x east, y south) over the window's water cells -> east, north m/s.
    auto window_velocity = [&](const cv::Mat& flow, Eigen::Vector2d* vel) {
      std::vector<double> fx, fy;
      for (int y = int(c.y()) - half; y < int(c.y()) + half; ++y)
        for (int x = int(c.x()) - half; x < int(c.x()) + half; ++x) {
          if (x < 0 || y < 0 || x >= r.grid.cols || y >= r.grid.rows || !ortho.valid().at<uint8_t>(y, x)) continue;
          const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
          fx.push_back(f[0]);
          fy.push_back(f[1]);
        }
      if (fx.empty()) return false;
      *vel = Eigen::Vector2d(Median(fx) * cell / dt, -Median(fy) * cell / dt);
      return true;
    };
    Eigen::Vector2d vel, vel_raw;
    if (!window_velocity(flow_moving, &vel) || !window_velocity(flow_raw, &vel_raw)) continue;
    dense_speed.push_back(vel.norm());
    lspiv_speed.push_back(v->speed_m_s);
    ratio.push_back(v->speed_m_s / vel.norm());
    ddir.push_back(AngleDiffDeg(v->direction_deg, std::atan2(vel.x(), vel.y()) * 180 / kPi));
    raw_speed.push_back(vel_raw.norm());
    raw_ratio.push_back(v->speed_m_s / vel_raw.norm());
    raw_ddir.push_back(AngleDiffDeg(v->direction_deg, std::atan2(vel_raw.x(), vel_raw.y()) * 180 / kPi));
  }
  ASSERT_FALSE(dense_speed.empty());
  const double farneback_median = Median(dense_speed), lspiv_median = Median(lspiv_speed);
  const double farneback_raw_median = Median(raw_speed);
  std::cout << "geul Farneback on the ortho frames at " << ratio.size() << " kept LSPIV windows: background removed: "
            << "median speed " << farneback_median << " m/s vs LSPIV " << lspiv_median
            << " m/s, per-window ratio LSPIV/Farneback median " << Median(ratio) << ", direction difference median "
            << Median(ddir) << " deg; raw frames: median speed " << farneback_raw_median << " m/s, ratio median "
            << Median(raw_ratio) << ", direction difference median " << Median(raw_ddir) << " deg\n";
  std::cout << "geul LSPIV across the channel (west / middle / east third of the bbox):";
  for (const auto& a : across_speed)
    std::cout << " " << a.size() << " vectors, median " << (a.empty() ? -1 : Median(a)) << " m/s;";
  std::cout << "\n";

  // PTV's kept tracks on the same clip (PtvOnTheRealVideo's run).
  const PtvResult& ptv = GeulPtv(shared_data_dir).r;
  std::cout << "geul PTV: " << ptv.report.tracks_kept << " kept tracks, median speed " << ptv.report.speed_median_m_s
            << " m/s, main direction " << ptv.report.main_direction_deg << " deg; LSPIV/PTV median speed "
            << lspiv_median / ptv.report.speed_median_m_s << "\n";

  // Measured (docs/velocimetry.md, "Geul (real video)"): 1112 of 6142 windows kept; LSPIV median 0.264 m/s,
  // Farneback on the background-removed ortho frames 0.244 m/s (ratio 1.08; per window 1.04, direction 20.9 deg
  // apart), on the raw ortho frames 0.211 m/s (the static bed texture there pulls the flow towards zero); PTV's
  // 10 kept tracks 0.207 m/s (1.28), main directions 14.8 vs 9.3 deg. Asserted with margins, so that a
  // regression (a lost field, a georeferencing or scale error, a direction flip) fails.
  EXPECT_EQ(rep.frames.frames_delivered, 10);
  EXPECT_EQ(rep.frame_step, 1);
  EXPECT_GE(rep.vectors_kept, 900);  // the water of the bbox, minus banks, glare and the smooth centre
  EXPECT_NEAR(lspiv_median / farneback_median, 1.0, 0.2);
  EXPECT_LT(Median(ddir), 30.0);
  // PTV: only 10 tracks, the long-lived (slower, raw-frame) ripples; a wider margin.
  ASSERT_GE(ptv.report.tracks_kept, 5);
  EXPECT_NEAR(lspiv_median / ptv.report.speed_median_m_s, 1.0, 0.4);
  EXPECT_LT(AngleDiffDeg(rep.main_direction_deg, ptv.report.main_direction_deg), 15.0);
  // Faster in the western and middle thirds than near the eastern bank (0.34 / 0.27 / 0.23 m/s measured).
  ASSERT_FALSE(across_speed[1].empty());
  ASSERT_FALSE(across_speed[2].empty());
  EXPECT_GT(Median(across_speed[1]), Median(across_speed[2]));
}

}  // namespace
}  // namespace rivermetry

namespace rivermetry {
namespace {

// STIV at stations across pyorc's bbox, lines along LSPIV's main direction, against LSPIV's velocity component
// along each line (median of the kept vectors within 0.5 m of the station).
TEST(Geul, StivOnTheRealVideoAgainstLspiv) {
  RM_REQUIRE_SHARED_DATA("geul");
  const GeulRun& g = GeulLspiv(shared_data_dir);
  const std::vector<const LspivVector*> kept = Kept(g.lspiv);
  ASSERT_FALSE(kept.empty());
  const std::vector<Eigen::Vector2d>& bb = g.cfg.bbox_polygon;  // upstream-left, downstream-left, ... (pyorc)
  ASSERT_EQ(bb.size(), 4u);
  // The section line joins the middles of the two long sides (bank to bank), trimmed to its central 80 %.
  const Eigen::Vector2d a = 0.5 * (bb[0] + bb[1]), b = 0.5 * (bb[3] + bb[2]);
  StivOptions o;
  o.section_line = {a.x() + 0.1 * (b - a).x(), a.y() + 0.1 * (b - a).y(), a.x() + 0.9 * (b - a).x(),
                    a.y() + 0.9 * (b - a).y()};
  o.stations = 12;
  o.flow_azimuth_deg = std::fmod(g.lspiv.report.main_direction_deg + 360.0, 360.0);
  o.line_length_m = 2.0;
  o.min_frames = 8;  // the clip has 10 frames (default 20 for a long clip)
  // A 10-row STI: the structure tensor leaves a border of ceil(2 sigma) + 1 rows on each side and needs more
  // than 2 border + 2 rows; at the default sigma 1.5 px that is 11 rows, so every line came out low_coherence
  // (coherence 0). sigma 0.5 px keeps 6 interior rows.
  o.smoothing_px = 0.5;
  // Keep the stations whose line lies in the image and the water mask (the bbox reaches beyond the frame's
  // near edge): RunStiv refuses a line outside them, as it should.
  std::vector<StivLine> lines;
  for (const StivLine& l : PlaceStivLines(o)) {
    int inside = 0, n = 0;
    for (double f = 0; f <= 1.0; f += 0.01, ++n) {
      const Eigen::Vector2d xy = l.start_in_world + f * (l.end_in_world - l.start_in_world);
      const Eigen::Vector3d pc = g.in.cam_from_world.Apply({xy.x(), xy.y(), g.cfg.water_level_m});
      if (pc.z() <= 0) continue;
      const Eigen::Vector2d px = g.in.camera.Project(pc);
      if (!g.in.camera.IsInImage(px, 1)) continue;
      inside += g.in.search_mask.at<uint8_t>(int(px.y()), int(px.x())) != 0;
    }
    if (inside >= 0.97 * n) lines.push_back(l);
  }
  std::cout << "geul STIV: " << lines.size() << " of " << o.stations << " stations inside the image and mask\n";
  ASSERT_GE(lines.size(), 6u);
  FrameSourceOptions fo;
  fo.path = g.options.frames.path;
  const StivResult r = RunStiv(g.in, lines, o, fo, false, CoregistrationOptions());
  std::vector<double> rel;
  for (const StivLineResult& l : r.lines) {
    std::vector<double> along;
    for (const LspivVector* v : kept)
      if ((v->position_in_world.head<2>() - l.center_in_world.head<2>()).norm() < 0.5)
        along.push_back(v->velocity_m_s.dot(l.line.Direction()));
    const double lspiv_along = along.empty() ? std::nan("") : Median(along);
    std::cout << "  station " << l.line.id << " (" << l.line.station_m << " m): " << l.status << ", along "
              << l.along_m_s << " m/s, coherence " << l.orientation.coherence << ", texture std " << l.texture_std
              << ", frames " << l.frames_used << ", spacing " << l.spacing_m * 1000 << " mm x " << l.samples
              << ", level " << l.orientation.column_factor << "/" << l.orientation.row_factor << ", band " << l.band_kept << "/" << l.band_lines << " kept, std " << l.band_std_m_s << " | LSPIV along " << lspiv_along << " m/s (" << along.size()
              << " vectors)\n";
    if (l.status == "kept" && !along.empty()) rel.push_back(std::abs(l.along_m_s - lspiv_along) / std::abs(lspiv_along));
  }
  std::cout << "geul STIV: " << r.report.kept << " kept of " << r.report.lines << ", compared at " << rel.size()
            << " stations: |STIV - LSPIV| / LSPIV median " << (rel.empty() ? -1 : Median(rel)) << "\n";
  // Measured: a 1 s clip gives 10-row STIs, and the ripples decorrelate within 1-2 frames, so the STIs hold no
  // streak orientation: with `xcorr` (default) 10 of 12 lines are low_correlation (at most 3 lags); the 2 kept
  // lie on the eastern edge (texture std 9-12, 0-2 LSPIV vectors near them) at -0.23 and -0.33 m/s, against
  // LSPIV's direction; `fft` and `tensor` kept the same 2 with speeds of opposite signs (not a measurement). STIV needs a longer clip here. What is asserted: every line ran on 10
  // frames, and where LSPIV has a field (>= 5 vectors near the station) STIV either refuses the line or agrees
  // with LSPIV's component along it within 50 % (a wrong velocity passing the quality gate fails this).
  ASSERT_EQ(r.lines.size(), lines.size());
  for (const StivLineResult& l : r.lines) {
    EXPECT_EQ(l.frames_used, 10) << "station " << l.line.id;
    std::vector<double> along;
    for (const LspivVector* v : kept)
      if ((v->position_in_world.head<2>() - l.center_in_world.head<2>()).norm() < 0.5)
        along.push_back(v->velocity_m_s.dot(l.line.Direction()));
    if (along.size() < 5 || l.status != "kept") continue;
    EXPECT_NEAR(l.along_m_s / Median(along), 1.0, 0.5) << "station " << l.line.id;
  }
  WriteStivOutputs(::rivermetry::testing::TempDir("geul_stiv"), OptionsToJson(o), r, g.cfg.crs, Json::object());
}

}  // namespace
}  // namespace rivermetry
