#include "simulation/video.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "simulation/survey.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

struct TrackPoint {
  Eigen::Vector2d en, px;
  double r_px = 0;
  double brightness = 0;
  bool visible = false;
};

std::map<std::pair<int, int64_t>, TrackPoint> ReadTracks(const std::string& path) {
  const CsvTable t = CsvTable::Read(path);
  std::map<std::pair<int, int64_t>, TrackPoint> out;
  for (size_t r = 0; r < t.rows(); ++r) {
    TrackPoint p;
    p.en = Eigen::Vector2d(t.Number(r, t.Column("x")), t.Number(r, t.Column("y")));
    p.px = Eigen::Vector2d(t.Number(r, t.Column("px")), t.Number(r, t.Column("py")));
    p.r_px = t.Number(r, t.Column("radius_px"));
    p.visible = t.Integer(r, t.Column("visible")) == 1;
    p.brightness = t.Number(r, t.Column("brightness"));
    out[{int(t.Integer(r, t.Column("frame"))), t.Integer(r, t.Column("id"))}] = p;
  }
  return out;
}

std::vector<Rigid3d> ReadFramePoses(const std::string& path) {
  const CsvTable t = CsvTable::Read(path);
  std::vector<Rigid3d> out;
  for (size_t r = 0; r < t.rows(); ++r)
    out.emplace_back(Eigen::Quaterniond(t.Number(r, t.Column("qw")), t.Number(r, t.Column("qx")),
                                        t.Number(r, t.Column("qy")), t.Number(r, t.Column("qz"))),
                     Eigen::Vector3d(t.Number(r, t.Column("tx")), t.Number(r, t.Column("ty")), t.Number(r, t.Column("tz"))));
  return out;
}

class SmallVideo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    river_ = new VirtualRiver(SceneOptions{});
    appearance_ = new Appearance(*river_, AppearanceOptions{});
    SurveyOptions so = SurveyPreset("small");
    views_ = new std::vector<VideoViewOptions>(DefaultVideoViews(*river_, so));
    VideoOptions vo = so.video;
    vo.duration_s = 2.0;
    vo.glare_per_s_m2 = 0.0;  // no speckles: the background run below must differ only by the particles
    vo.reference_supersampling = 1;
    vo.particles.count = 80;
    vo.particles.radius_min_m = 0.06;
    vo.particles.radius_max_m = 0.09;
    dir_ = new std::string(testing::TempDir("sim_small_video"));
    frames_ = new std::vector<std::vector<cv::Mat>>(views_->size());
    report_ = new VideoReport(RenderVideos(*river_, *appearance_, *views_, vo, *dir_, [](int v, int, const cv::Mat& bgr) {
      cv::Mat g;
      cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
      g.convertTo(g, CV_64F);
      (*frames_)[v].push_back(g);
    }));
    vo.particles.count = 0;
    background_ = new std::vector<std::vector<cv::Mat>>(views_->size());
    RenderVideos(*river_, *appearance_, *views_, vo, testing::TempDir("sim_small_video_bg"),
                 [](int v, int, const cv::Mat& bgr) {
                   cv::Mat g;
                   cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
                   g.convertTo(g, CV_64F);
                   (*background_)[v].push_back(g);
                 });
  }
  static void TearDownTestSuite() {
    delete report_;
    delete frames_;
    delete background_;
    delete views_;
    delete appearance_;
    delete river_;
    delete dir_;
  }

  // Measures particle displacements between frames f0 and f1 of a view from blob centroids in the
  // rendered frames; returns the relative errors against the true displacements.
  static std::vector<double> MeasureDisplacementErrors(int view, int f0, int f1, double min_radius_px) {
    const std::string name = (*views_)[view].name;
    const auto tracks = ReadTracks(JoinPath(*dir_, "truth/tracks_" + name + ".csv"));
    const auto poses = ReadFramePoses(JoinPath(*dir_, "truth/video_" + name + "_poses.csv"));
    const Camera& cam = (*views_)[view].camera;
    const double level = river_->WaterLevel();
    auto isolated = [&](int frame, int64_t id, const TrackPoint& p) {
      for (const auto& [key, q] : tracks) {
        if (key.first != frame || key.second == id || !q.visible) continue;
        if ((q.px - p.px).norm() < p.r_px + q.r_px + 4.0) return false;
      }
      return true;
    };
    auto centroid_world = [&](int frame, const TrackPoint& p, Eigen::Vector3d* out) {
      const cv::Mat& img = (*frames_)[view][frame];
      const cv::Mat& bg = (*background_)[view][frame];
      const int R = int(std::ceil(p.r_px + 2));
      const int x0 = int(std::lround(p.px.x())), y0 = int(std::lround(p.px.y()));
      if (x0 - R < 0 || y0 - R < 0 || x0 + R >= img.cols || y0 + R >= img.rows) return false;
      // Sub-pixel coverage recovered from the frame, the particle-free frame and the particle's grey value.
      const double grey = 255.0 * p.brightness * (0.114 * kParticleBgr[0] + 0.587 * kParticleBgr[1] + 0.299 * kParticleBgr[2]);
      double sw = 0, sx = 0, sy = 0;
      for (int y = y0 - R; y <= y0 + R; ++y)
        for (int x = x0 - R; x <= x0 + R; ++x) {
          const double b = bg.at<double>(y, x);
          if (grey - b < 30) return false;  // too little contrast to recover the coverage
          const double w = std::clamp((img.at<double>(y, x) - b) / (grey - b), 0.0, 1.0);
          sw += w, sx += w * x, sy += w * y;
        }
      if (sw <= 0) return false;
      const Ray ray = PixelRayInWorld(cam, poses[frame], Eigen::Vector2d(sx / sw, sy / sw));
      *out = ray.At((level - ray.origin.z()) / ray.direction.z());
      return true;
    };
    std::vector<double> errors;
    for (const auto& [key, a] : tracks) {
      if (key.first != f0 || !a.visible || a.r_px < min_radius_px) continue;
      const auto it = tracks.find({f1, key.second});
      if (it == tracks.end() || !it->second.visible || it->second.r_px < min_radius_px) continue;
      const TrackPoint& b = it->second;
      if (!isolated(f0, key.second, a) || !isolated(f1, key.second, b)) continue;
      Eigen::Vector3d wa, wb;
      if (!centroid_world(f0, a, &wa) || !centroid_world(f1, b, &wb)) continue;
      const Eigen::Vector2d true_disp = b.en - a.en;
      if (true_disp.norm() < 0.05) continue;  // near-bank particles that barely move
      const Eigen::Vector2d measured = (wb - wa).head<2>();
      errors.push_back((measured - true_disp).norm() / true_disp.norm());
    }
    return errors;
  }

  static VirtualRiver* river_;
  static Appearance* appearance_;
  static std::vector<VideoViewOptions>* views_;
  static std::string* dir_;
  static std::vector<std::vector<cv::Mat>>* frames_;
  static std::vector<std::vector<cv::Mat>>* background_;
  static VideoReport* report_;
};
VirtualRiver* SmallVideo::river_ = nullptr;
Appearance* SmallVideo::appearance_ = nullptr;
std::vector<VideoViewOptions>* SmallVideo::views_ = nullptr;
std::string* SmallVideo::dir_ = nullptr;
std::vector<std::vector<cv::Mat>>* SmallVideo::frames_ = nullptr;
std::vector<std::vector<cv::Mat>>* SmallVideo::background_ = nullptr;
VideoReport* SmallVideo::report_ = nullptr;

TEST_F(SmallVideo, WritesVideosPosesAndTracks) {
  ASSERT_EQ(report_->views.size(), 2u);
  EXPECT_EQ(report_->frames, 50);
  for (const char* f : {"video_fixed.mp4", "video_uav.mp4", "truth/video_fixed_poses.csv", "truth/tracks_uav.csv",
                        "frames/fixed_0000.png", "video_fixed_gcp_observations.csv"})
    EXPECT_TRUE(FileExists(JoinPath(*dir_, f))) << f;
  // The fixed camera does not move; the UAV does (jitter), by a plausible amount.
  const auto fixed = ReadFramePoses(JoinPath(*dir_, "truth/video_fixed_poses.csv"));
  const auto uav = ReadFramePoses(JoinPath(*dir_, "truth/video_uav_poses.csv"));
  ASSERT_EQ(uav.size(), 50u);
  EXPECT_LT((CameraCenterInWorld(fixed.front()) - CameraCenterInWorld(fixed.back())).norm(), 1e-9);
  double max_move = 0;
  for (const auto& p : uav) max_move = std::max(max_move, (CameraCenterInWorld(p) - CameraCenterInWorld(uav[0])).norm());
  EXPECT_GT(max_move, 1e-3);
  EXPECT_LT(max_move, 0.5);
}

TEST_F(SmallVideo, TrueTracksFollowTheVelocityField) {
  const auto tracks = ReadTracks(JoinPath(*dir_, "truth/tracks_fixed.csv"));
  int checked = 0;
  for (const auto& [key, a] : tracks) {
    const auto it = tracks.find({key.first + 1, key.second});
    if (it == tracks.end()) continue;
    const Eigen::Vector2d mid = 0.5 * (a.en + it->second.en);
    const Eigen::Vector2d v = river_->SurfaceVelocity(mid.x(), mid.y());
    const Eigen::Vector2d d = (it->second.en - a.en) / 0.04;
    EXPECT_LT((d - v).norm(), 1e-3 * std::max(0.05, v.norm())) << "particle " << key.second;
    ++checked;
  }
  EXPECT_GT(checked, 1000);
}

TEST_F(SmallVideo, ParticleBlobsMoveAtTheTrueVelocityFixedCamera) {
  std::vector<double> errors;
  for (int f0 : {0, 5, 10}) {
    const auto e = MeasureDisplacementErrors(0, f0, f0 + 40, 2.5);
    errors.insert(errors.end(), e.begin(), e.end());
  }
  ASSERT_GE(errors.size(), 10u);
  for (double e : errors) EXPECT_LT(e, 0.01);
  std::cout << "fixed camera: " << errors.size() << " particles, max relative displacement error "
            << *std::max_element(errors.begin(), errors.end()) << "\n";
}

TEST_F(SmallVideo, ParticleBlobsMoveAtTheTrueVelocityJitteredUav) {
  std::vector<double> errors;
  for (int f0 : {0, 5, 10}) {
    const auto e = MeasureDisplacementErrors(1, f0, f0 + 40, 1.5);
    errors.insert(errors.end(), e.begin(), e.end());
  }
  ASSERT_GE(errors.size(), 10u);
  for (double e : errors) EXPECT_LT(e, 0.01);
  std::cout << "jittered UAV: " << errors.size() << " particles, max relative displacement error "
            << *std::max_element(errors.begin(), errors.end()) << "\n";
}

TEST(ParticleSystem, Rk4StepMatchesFineIntegration) {
  const VirtualRiver river{SceneOptions{}};
  ParticleOptions po;
  po.count = 0;
  const ParticleSystem ps(river, po, 3);
  const Eigen::Vector2d start = river.FromRiver(12.0, 1.0);
  Eigen::Vector2d coarse = ps.Advect(start, 0.04);
  Eigen::Vector2d fine = start;
  for (int i = 0; i < 40; ++i) fine = ps.Advect(fine, 0.001);
  EXPECT_LT((coarse - fine).norm(), 1e-9);
  EXPECT_GT((coarse - start).norm(), 0.01);
}


// Texture-only clip of both views (no glare, no sensor noise): no particles, and ortho patches of the
// rendered frames (world grid on the water plane, sampled through each frame's true pose) move at the
// integrated true velocity: the frame-(k+n) patch around the true end point matches the frame-k patch
// around the start point (phase correlation residual). The bed seen through the clear water is a static
// texture as strong as the moving one: it is removed by subtracting the same clip rendered with zero
// texture contrast (same poses), as the particle tests do with a particle-free rendering.
TEST(TextureVideo, RenderedTextureMovesAtTheTrueVelocityAndHasNoParticles) {
  const VirtualRiver river{SceneOptions{}};
  const Appearance appearance(river, AppearanceOptions{});
  SurveyOptions so = SurveyPreset("texture");
  // The 1920x1080 preset's ground sampling (focal 1400 px) on a 640x360 crop of the image centre.
  so.video_width = 640;
  so.video_height = 360;
  VideoOptions vo = so.video;
  ASSERT_EQ(vo.content, "texture");
  ASSERT_EQ(so.video_focal_px, 1400.0);
  vo.duration_s = 0.4;
  vo.glare_per_s_m2 = 0;
  vo.texture.noise_sigma_grey = 0;
  vo.texture.renewal_s = 2.0;
  const auto views = DefaultVideoViews(river, so);
  std::vector<std::vector<cv::Mat>> frames(views.size());
  const std::string dir = testing::TempDir("sim_texture_video");
  const VideoReport r = RenderVideos(river, appearance, views, vo, dir, [&](int v, int, const cv::Mat& bgr) {
    cv::Mat g;
    cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
    g.convertTo(g, CV_64F);
    frames[v].push_back(g);
  });
  VideoOptions flat = vo;
  flat.texture.ripple_contrast = flat.texture.foam_contrast = flat.texture.standing_ripple_contrast = 0;
  RenderVideos(river, appearance, views, flat, testing::TempDir("sim_texture_video_flat"),
               [&](int v, int f, const cv::Mat& bgr) {
                 cv::Mat g;
                 cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
                 g.convertTo(g, CV_64F);
                 frames[v][f] -= g;
               });
  EXPECT_EQ(r.particles_total, 0);
  EXPECT_GT(r.texture_grid_cells, 0);
  for (const auto& view : views) {
    const CsvTable tracks = CsvTable::Read(JoinPath(dir, "truth/tracks_" + view.name + ".csv"));
    EXPECT_EQ(tracks.rows(), 0u) << view.name;
  }
  const int k0 = 2, lag = 6;  // 0.24 s
  const double step = 0.01;
  const int size = 64;
  cv::Mat window;
  cv::createHanningWindow(window, cv::Size(size, size), CV_64F);
  for (size_t v = 0; v < views.size(); ++v) {
    const auto poses = ReadFramePoses(JoinPath(dir, "truth/video_" + views[v].name + "_poses.csv"));
    const auto ortho = [&](int frame, const Eigen::Vector2d& c, cv::Mat* out) {
      *out = cv::Mat(size, size, CV_64F);
      for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
          const Eigen::Vector2d en =
              c + (x - 0.5 * (size - 1)) * step * river.FlowDirection() + (y - 0.5 * (size - 1)) * step * river.AcrossDirection();
          Eigen::Vector2d px;
          if (!ProjectIntoImage(views[v].camera, poses[frame].Apply(Eigen::Vector3d(en.x(), en.y(), river.WaterLevel())), 2, &px))
            return false;
          const cv::Mat& img = frames[v][frame];
          const int i = int(px.x()), j = int(px.y());
          const double fx = px.x() - i, fy = px.y() - j;
          out->at<double>(y, x) = (1 - fy) * ((1 - fx) * img.at<double>(j, i) + fx * img.at<double>(j, i + 1)) +
                                  fy * ((1 - fx) * img.at<double>(j + 1, i) + fx * img.at<double>(j + 1, i + 1));
        }
      return true;
    };
    int checked = 0;
    std::vector<double> rel;
    for (double xi : {0.3, 0.4, 0.5, 0.6, 0.7}) {
      const double s_m = views[v].jitter ? 20.0 : 21.0;  // where each view looks
      double lo, hi;
      river.WaterEdges(s_m, &lo, &hi);
      const Eigen::Vector2d x0 = river.FromRiver(s_m, lo + xi * (hi - lo));
      Eigen::Vector2d x1 = x0;
      ParticleOptions po;
      po.count = 0;
      const ParticleSystem ps(river, po, 1);
      for (int k = 0; k < lag * 10; ++k) x1 = ps.Advect(x1, 0.004);
      cv::Mat a, b, still;
      if (!ortho(k0, x0, &a) || !ortho(k0 + lag, x1, &b) || !ortho(k0 + lag, x0, &still)) continue;
      double response = 0;
      const cv::Point2d sh = cv::phaseCorrelate(a, b, window, &response);
      const double residual = step * std::hypot(sh.x, sh.y), moved = (x1 - x0).norm();
      // A texture that did not move would show the whole displacement as the residual.
      const cv::Point2d sh_still = cv::phaseCorrelate(a, still, window);
      std::printf("%s xi %.1f: displacement %.3f m, residual %.4f m (%.2f %%), response %.2f; unmoved patch shift %.3f m\n",
                  views[v].name.c_str(), xi, moved, residual, 100 * residual / moved, response,
                  step * std::hypot(sh_still.x, sh_still.y));
      if (response < 0.3) continue;  // a patch without foam: too little texture for a correlation peak
      // Sub-pixel phase correlation on 8-bit frames at 1.3-2 cm ground sampling: measured 0.9-2.9 % with one
      // 9 % patch (uav, xi 0.4); the median is the figure, the maximum a gross-error bound.
      EXPECT_LT(residual, 0.12 * moved) << views[v].name << " xi " << xi;
      rel.push_back(residual / moved);
      ++checked;
    }
    ASSERT_GE(checked, 3) << views[v].name;
    std::nth_element(rel.begin(), rel.begin() + rel.size() / 2, rel.end());
    EXPECT_LT(rel[rel.size() / 2], 0.03) << views[v].name;
  }
}

TEST(TextureVideo, BadContentAndTextureOptionsAreInputErrors) {
  const auto message = [](const VideoOptions& o) -> std::string {
    try {
      o.Check();
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  VideoOptions o = SurveyPreset("texture").video;
  EXPECT_EQ(message(o), "");
  o.content = "foam";
  EXPECT_NE(message(o).find("video.content"), std::string::npos) << message(o);
  o = SurveyPreset("texture").video;
  o.texture.renewal_s = 0;
  EXPECT_NE(message(o).find("texture.renewal_s"), std::string::npos) << message(o);
  o.texture.renewal_s = 0.05;  // less than two frames at 25 fps
  EXPECT_NE(message(o).find("texture.renewal_s"), std::string::npos) << message(o);
  o = SurveyPreset("texture").video;
  o.texture.ripple_contrast = 2;
  EXPECT_NE(message(o).find("texture.ripple_contrast"), std::string::npos) << message(o);
  // The particle videos ignore the texture options.
  o.content = "particles";
  EXPECT_EQ(message(o), "");
}

}  // namespace
}  // namespace rivermetry
