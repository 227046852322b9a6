#include "simulation/video.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/constants.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "simulation/random.h"

namespace rivermetry {
namespace {


std::string F(double v, int digits = 4) { return fmt::format("{:.{}f}", v, digits); }

// Bilinear interpolation of the surface velocity on a river-frame grid (only for the visual water
// texture; particles use the exact field).
class VelocityLookup {
 public:
  VelocityLookup(const VirtualRiver& river, double s0, double s1, double n0, double n1, double step)
      : river_(river), s0_(s0), n0_(n0), step_(step) {
    ns_ = int(std::ceil((s1 - s0) / step)) + 1;
    nn_ = int(std::ceil((n1 - n0) / step)) + 1;
    grid_.resize(size_t(ns_) * nn_);
    for (int i = 0; i < ns_; ++i)
      for (int j = 0; j < nn_; ++j) {
        const Eigen::Vector2d en = river.FromRiver(s0 + i * step, n0 + j * step);
        grid_[size_t(i) * nn_ + j] = river.SurfaceVelocity(en.x(), en.y());
      }
  }
  Eigen::Vector2d At(double e, double n) const {
    const Eigen::Vector2d sn = river_.ToRiver(e, n);
    const double u = std::clamp((sn.x() - s0_) / step_, 0.0, ns_ - 1.001);
    const double v = std::clamp((sn.y() - n0_) / step_, 0.0, nn_ - 1.001);
    const int i = int(u), j = int(v);
    const double fu = u - i, fv = v - j;
    const auto& g = grid_;
    const size_t k = size_t(i) * nn_ + j;
    return (1 - fu) * ((1 - fv) * g[k] + fv * g[k + 1]) + fu * ((1 - fv) * g[k + nn_] + fv * g[k + nn_ + 1]);
  }

 private:
  const VirtualRiver& river_;
  double s0_, n0_, step_;
  int ns_ = 0, nn_ = 0;
  std::vector<Eigen::Vector2d> grid_;
};

// Periodic noise tile (world metres) for the moving water texture.
class WaterTile {
 public:
  WaterTile(uint64_t seed, double size_m, int texels) : size_m_(size_m), n_(texels), data_(size_t(texels) * texels) {
    SimRandom rng(seed ^ 0x7a7e7a7eull);
    struct Wave { int kx, ky; double amp, phase; };
    std::vector<Wave> waves;
    for (int i = 0; i < 28; ++i) {
      Wave w;
      do {
        w.kx = int(rng.Uniform(-12, 13));
        w.ky = int(rng.Uniform(-12, 13));
      } while (w.kx == 0 && w.ky == 0);
      w.amp = 1.0 / std::sqrt(double(w.kx * w.kx + w.ky * w.ky));
      w.phase = rng.Uniform(0, 2 * kPi);
      waves.push_back(w);
    }
    double maxabs = 1e-12;
    for (int y = 0; y < n_; ++y)
      for (int x = 0; x < n_; ++x) {
        double v = 0;
        for (const Wave& w : waves) v += w.amp * std::sin(2 * kPi * (w.kx * x + w.ky * y) / n_ + w.phase);
        data_[size_t(y) * n_ + x] = float(v);
        maxabs = std::max(maxabs, std::abs(v));
      }
    for (float& v : data_) v = float(v / maxabs);
  }
  double At(double x_m, double y_m) const {  // in [-1, 1]
    double u = x_m / size_m_ * n_, v = y_m / size_m_ * n_;
    u -= std::floor(u / n_) * n_;
    v -= std::floor(v / n_) * n_;
    const int i = std::min(n_ - 1, int(u)), j = std::min(n_ - 1, int(v));
    const int i1 = (i + 1) % n_, j1 = (j + 1) % n_;
    const double fu = u - i, fv = v - j;
    const auto d = [&](int a, int b) { return double(data_[size_t(b) * n_ + a]); };
    return (1 - fv) * ((1 - fu) * d(i, j) + fu * d(i1, j)) + fv * ((1 - fu) * d(i, j1) + fu * d(i1, j1));
  }

 private:
  double size_m_;
  int n_;
  std::vector<float> data_;
};

struct Glint {
  Eigen::Vector3d position_in_world;
  double birth_s, life_s;
};

// Per-view static data.
struct ViewState {
  VideoViewOptions opt;
  // Frame camera rays (undistorted normalised coordinates per pixel).
  std::vector<Eigen::Vector2d> normalized;
  // Background: the ray-traced view (fixed) or the wider pinhole reference (UAV).
  Camera ref_camera;
  Rigid3d ref_pose;
  cv::Mat ref_bgr, ref_z;
  // Fixed view: per-pixel water flag and water-surface point.
  std::vector<uint8_t> water;
  std::vector<Eigen::Vector2d> water_en;
  // Jitter state (rx, ry, rz rad; dx, dy, dz m).
  Eigen::Matrix<double, 6, 1> jitter = Eigen::Matrix<double, 6, 1>::Zero();
  std::vector<Rigid3d> poses;
  std::vector<std::vector<std::string>> track_rows;
  cv::VideoWriter writer;
  std::string video_path, temp_path;
};

Rigid3d JitteredPose(const Rigid3d& mean, const Eigen::Matrix<double, 6, 1>& j) {
  const Eigen::Matrix3d d = (Eigen::AngleAxisd(j[0], Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(j[1], Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(j[2], Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
  const Eigen::Matrix3d R = d * mean.R();
  const Eigen::Vector3d c = CameraCenterInWorld(mean) + j.tail<3>();
  return Rigid3d::FromMatrix(R, -R * c);
}

inline Eigen::Vector3d SampleBgr(const cv::Mat& img, double x, double y) {
  x = std::clamp(x, 0.0, img.cols - 1.001);
  y = std::clamp(y, 0.0, img.rows - 1.001);
  const int i = int(x), j = int(y);
  const double fx = x - i, fy = y - j;
  const uint8_t* r0 = img.ptr<uint8_t>(j) + 3 * i;
  const uint8_t* r1 = img.ptr<uint8_t>(j + 1) + 3 * i;
  Eigen::Vector3d out;
  for (int c = 0; c < 3; ++c)
    out[c] = (1 - fy) * ((1 - fx) * r0[c] + fx * r0[3 + c]) + fy * ((1 - fx) * r1[c] + fx * r1[3 + c]);
  return out;
}

}  // namespace

void ParticleOptions::Check() const {
  RM_CHECK_OPTION(count >= 0 && count <= 1000000, "particles.count", count);
  RM_CHECK_OPTION(radius_min_m > 0 && radius_max_m >= radius_min_m && radius_max_m < 2, "particles.radius_min_m",
                  radius_min_m);
  RM_CHECK_OPTION(brightness_min >= 0 && brightness_max <= 1 && brightness_min <= brightness_max,
                  "particles.brightness_min", brightness_min);
  RM_CHECK_OPTION(seed_s_max_m > seed_s_min_m + 1, "particles.seed_s_max_m", seed_s_max_m);
  RM_CHECK_OPTION(min_depth_m >= 0 && min_depth_m < 1, "particles.min_depth_m", min_depth_m);
  RM_CHECK_OPTION(rk4_substeps >= 1 && rk4_substeps <= 100, "particles.rk4_substeps", rk4_substeps);
}

void VideoViewOptions::Check() const {
  camera.Check();
  RM_CHECK_OPTION(!name.empty() && name.find('/') == std::string::npos, "view.name", name);
  RM_CHECK_OPTION(jitter_rotation_deg >= 0 && jitter_rotation_deg < 5, "view.jitter_rotation_deg", jitter_rotation_deg);
  RM_CHECK_OPTION(jitter_translation_m >= 0 && jitter_translation_m < 2, "view.jitter_translation_m",
                  jitter_translation_m);
  RM_CHECK_OPTION(jitter_correlation_s > 0, "view.jitter_correlation_s", jitter_correlation_s);
}

void VideoOptions::Check() const {
  RM_CHECK_OPTION(content == "particles" || content == "texture", "video.content (particles or texture)", content);
  RM_CHECK_OPTION(frame_rate_hz > 0 && frame_rate_hz <= 1000, "frame_rate_hz", frame_rate_hz);
  RM_CHECK_OPTION(duration_s > 0 && duration_s <= 3600, "duration_s", duration_s);
  RM_CHECK_OPTION(water_texture_contrast >= 0 && water_texture_contrast < 1, "water_texture_contrast",
                  water_texture_contrast);
  RM_CHECK_OPTION(glare_per_s_m2 >= 0, "glare_per_s_m2", glare_per_s_m2);
  RM_CHECK_OPTION(glare_lifetime_s > 0, "glare_lifetime_s", glare_lifetime_s);
  RM_CHECK_OPTION(fourcc.size() == 4, "fourcc", fourcc);
  RM_CHECK_OPTION(reference_supersampling >= 1 && reference_supersampling <= 8, "reference_supersampling",
                  reference_supersampling);
  RM_CHECK_OPTION(threads >= 1 && threads <= 256, "threads", threads);
  particles.Check();
  if (content == "texture") {
    texture.Check();
    RM_CHECK_OPTION(texture.renewal_s >= 2.0 / frame_rate_hz, "texture.renewal_s (at least two frame intervals)",
                    texture.renewal_s);
  }
}

ParticleSystem::ParticleSystem(const VirtualRiver& river, const ParticleOptions& options, uint64_t seed)
    : river_(river), options_(options), rng_state_(seed * 0x2545f4914f6cdd1dull + 0x1234567ull) {
  options_.Check();
  for (int i = 0; i < options_.count; ++i) particles_.push_back(Spawn(true));
}

double ParticleSystem::UniformDraw() {
  uint64_t z = (rng_state_ += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  z ^= z >> 31;
  return double(z >> 11) * (1.0 / 9007199254740992.0);
}

ParticleState ParticleSystem::Spawn(bool anywhere) {
  ParticleState p;
  p.id = next_id_++;
  p.radius_m = options_.radius_min_m + (options_.radius_max_m - options_.radius_min_m) * UniformDraw();
  p.brightness = options_.brightness_min + (options_.brightness_max - options_.brightness_min) * UniformDraw();
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const double s = anywhere ? options_.seed_s_min_m + (options_.seed_s_max_m - options_.seed_s_min_m) * UniformDraw()
                              : options_.seed_s_min_m + 1.0 * UniformDraw();
    double n_lo, n_hi;
    river_.WaterEdges(s, &n_lo, &n_hi);
    const double n = n_lo + (n_hi - n_lo) * UniformDraw();
    const Eigen::Vector2d en = river_.FromRiver(s, n);
    if (river_.Depth(en.x(), en.y()) < 2.0 * options_.min_depth_m + 0.02) continue;
    p.position_in_world = Eigen::Vector3d(en.x(), en.y(), river_.WaterLevel());
    p.velocity_m_s = river_.SurfaceVelocity(en.x(), en.y());
    return p;
  }
  ThrowProcessing("particles: could not find water deeper than {} m to seed a particle", options_.min_depth_m);
}

Eigen::Vector2d ParticleSystem::Advect(const Eigen::Vector2d& en, double dt) const {
  auto v = [&](const Eigen::Vector2d& p) { return river_.SurfaceVelocity(p.x(), p.y()); };
  const Eigen::Vector2d k1 = v(en);
  const Eigen::Vector2d k2 = v(en + 0.5 * dt * k1);
  const Eigen::Vector2d k3 = v(en + 0.5 * dt * k2);
  const Eigen::Vector2d k4 = v(en + dt * k3);
  return en + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

void ParticleSystem::Step(double dt_s) {
  const double h = dt_s / options_.rk4_substeps;
  for (ParticleState& p : particles_) {
    Eigen::Vector2d en = p.position_in_world.head<2>();
    for (int k = 0; k < options_.rk4_substeps; ++k) en = Advect(en, h);
    const double s = river_.ToRiver(en.x(), en.y()).x();
    if (s > options_.seed_s_max_m || river_.Depth(en.x(), en.y()) < options_.min_depth_m) {
      p = Spawn(false);
      continue;
    }
    p.position_in_world.head<2>() = en;
    p.velocity_m_s = river_.SurfaceVelocity(en.x(), en.y());
  }
}

VideoReport RenderVideos(const VirtualRiver& river, const Appearance& appearance,
                         const std::vector<VideoViewOptions>& views, const VideoOptions& options,
                         const std::string& out_dir,
                         const std::function<void(int, int, const cv::Mat&)>& frame_callback) {
  options.Check();
  for (const auto& v : views) v.Check();
  Timer timer;
  VideoReport report;
  const std::string truth_dir = JoinPath(out_dir, "truth"), frames_dir = JoinPath(out_dir, "frames");
  EnsureDirectory(truth_dir);
  EnsureDirectory(frames_dir);
  const int frames = std::max(1, int(std::lround(options.duration_s * options.frame_rate_hz)));
  const double dt = 1.0 / options.frame_rate_hz;
  const double level = river.WaterLevel();
  const double L = river.options().reach_length_m;
  // Across-channel half extent of the velocity lookup and the glare births: the water at the river's stage
  // (wider than the level-0 channel at high stages).
  double half = 0.5 * river.options().mean_width_m * 1.3;
  for (double s = -10.0; s <= L + 10.0; s += 0.5) {
    double n_lo, n_hi;
    river.WaterEdges(s, &n_lo, &n_hi);
    half = std::max(half, std::max(-n_lo, n_hi) + 0.2);
  }
  const VelocityLookup vel(river, -10.0, L + 10.0, -half, half, 0.1);
  const WaterTile tile(options.seed, 4.0, 256);
  SimRandom rng(options.seed ^ 0x91a7e5ull);

  // ---- Static part of each view.
  std::vector<ViewState> states(views.size());
  for (size_t vi = 0; vi < views.size(); ++vi) {
    ViewState& st = states[vi];
    st.opt = views[vi];
    const Camera& cam = st.opt.camera;
    st.normalized.resize(size_t(cam.width) * cam.height);
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x)
        st.normalized[size_t(y) * cam.width + x] = cam.PixelToNormalized(Eigen::Vector2d(x, y));
    RenderOptions ro;
    ro.supersampling = options.reference_supersampling;
    ro.threads = options.threads;
    LogInfo("simulate: ray tracing the static background of video view '{}'", st.opt.name);
    if (!st.opt.jitter) {
      st.ref_camera = cam;
      st.ref_pose = st.opt.cam_from_world;
    } else {
      // Wider undistorted reference so that jittered frames stay inside it.
      st.ref_camera = Camera();
      st.ref_camera.width = int(std::lround(cam.width * 1.3));
      st.ref_camera.height = int(std::lround(cam.height * 1.3));
      st.ref_camera.fx = cam.fx, st.ref_camera.fy = cam.fy;
      st.ref_camera.cx = 0.5 * (st.ref_camera.width - 1), st.ref_camera.cy = 0.5 * (st.ref_camera.height - 1);
      st.ref_pose = st.opt.cam_from_world;
    }
    RenderView(river, appearance, st.ref_camera, st.ref_pose, ro, &st.ref_bgr, &st.ref_z);
    if (!st.opt.jitter) {
      const Rigid3d wc = st.ref_pose.Inverse();
      const Eigen::Matrix3d R = wc.R();
      st.water.assign(st.normalized.size(), 0);
      st.water_en.assign(st.normalized.size(), Eigen::Vector2d::Zero());
      for (size_t i = 0; i < st.normalized.size(); ++i) {
        const double z = st.ref_z.at<double>(int(i / cam.width), int(i % cam.width));
        if (!(std::abs(z - level) < 1e-9)) continue;
        const Eigen::Vector3d d = R * Eigen::Vector3d(st.normalized[i].x(), st.normalized[i].y(), 1.0);
        if (d.z() >= 0) continue;
        const double t = (level - wc.translation.z()) / d.z();
        const Eigen::Vector3d p = wc.translation + t * d;
        // Water pixels: the first surface is the water plane (land at exactly the water level is rare).
        if (!river.IsWet(p.x(), p.y())) continue;
        st.water[i] = 1;
        st.water_en[i] = p.head<2>();
      }
    }
    if (st.opt.jitter) {
      const double sr = st.opt.jitter_rotation_deg * kPi / 180.0, stt = st.opt.jitter_translation_m;
      for (int k = 0; k < 3; ++k) st.jitter[k] = sr * rng.Normal();
      for (int k = 3; k < 6; ++k) st.jitter[k] = stt * rng.Normal();
    }
    st.video_path = JoinPath(out_dir, "video_" + st.opt.name + ".mp4");
    st.temp_path = JoinPath(out_dir, ".video_" + st.opt.name + ".tmp.mp4");
    const std::string& f = options.fourcc;
    if (!st.writer.open(st.temp_path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc(f[0], f[1], f[2], f[3]),
                        options.frame_rate_hz, cv::Size(cam.width, cam.height))) {
      ThrowProcessing("{}: OpenCV/FFmpeg cannot open a '{}' video writer", st.video_path, f);
    }
  }

  // ---- Texture-only water: the advected texture over the s range of the water the views see.
  const bool texture_mode = options.content == "texture";
  std::unique_ptr<WaterTextureField> texture;
  if (texture_mode) {
    double s_lo = std::numeric_limits<double>::infinity(), s_hi = -s_lo;
    const auto extend = [&](const Eigen::Vector2d& en) {
      const double s = river.ToRiver(en.x(), en.y()).x();
      s_lo = std::min(s_lo, s), s_hi = std::max(s_hi, s);
    };
    for (const ViewState& st : states) {
      if (!st.opt.jitter) {
        for (size_t i = 0; i < st.water.size(); ++i)
          if (st.water[i]) extend(st.water_en[i]);
        continue;
      }
      // The jittered frames stay inside the wider reference: its water pixels (every 4th) bound them.
      const Rigid3d wc = st.ref_pose.Inverse();
      for (int y = 0; y < st.ref_camera.height; y += 4)
        for (int x = 0; x < st.ref_camera.width; x += 4) {
          if (!(std::abs(st.ref_z.at<double>(y, x) - level) < 1e-9)) continue;
          const Eigen::Vector3d d = wc.R() * Eigen::Vector3d((x - st.ref_camera.cx) / st.ref_camera.fx,
                                                             (y - st.ref_camera.cy) / st.ref_camera.fy, 1.0);
          if (d.z() >= 0) continue;
          extend((wc.translation + (level - wc.translation.z()) / d.z() * d).head<2>());
        }
    }
    if (!(s_hi > s_lo)) ThrowProcessing("simulate: no view sees water; the texture-only video would be empty");
    s_lo = std::max(s_lo, -50.0) - 0.5;
    s_hi = std::min(s_hi, L + 50.0) + 0.5;
    texture = std::make_unique<WaterTextureField>(river, options.texture, dt, s_lo, s_hi, options.threads);
    report.texture_s_min_m = texture->s_min_m();
    report.texture_s_max_m = texture->s_max_m();
    report.texture_grid_cells = texture->cells();
    report.texture_memory_mib = texture->MemoryBytes() / 1048576.0;
    LogInfo("simulate: texture-only water over s = {:.1f}..{:.1f} m, {} cells of {} m, {:.0f} MiB",
            report.texture_s_min_m, report.texture_s_max_m, report.texture_grid_cells, options.texture.grid_step_m,
            report.texture_memory_mib);
  }

  // ---- Frames.
  ParticleOptions particle_options = options.particles;
  if (texture_mode) particle_options.count = 0;
  ParticleSystem particles(river, particle_options, options.seed);
  std::vector<Glint> glints;
  const double water_area = L * river.options().mean_width_m;
  int64_t max_id = 0;
  Progress progress("simulate: video frames", frames, "frames");
  for (int frame = 0; frame < frames; ++frame) {
    const double t = frame * dt;
    // Glare speckles: Poisson births over the reach's water, exponential lives.
    const double births = options.glare_per_s_m2 * water_area * dt;
    int nb = int(births) + (rng.Uniform() < births - std::floor(births) ? 1 : 0);
    for (int b = 0; b < nb; ++b) {
      for (int attempt = 0; attempt < 50; ++attempt) {
        const double s = rng.Uniform(0, L), n = rng.Uniform(-half, half);
        const Eigen::Vector2d en = river.FromRiver(s, n);
        if (!river.IsWet(en.x(), en.y())) continue;
        glints.push_back({Eigen::Vector3d(en.x(), en.y(), level), t, -options.glare_lifetime_s * std::log(1 - rng.Uniform())});
        break;
      }
    }
    glints.erase(std::remove_if(glints.begin(), glints.end(), [&](const Glint& g) { return t > g.birth_s + g.life_s; }),
                 glints.end());
    // Water texture phases (flow-map technique: two phases cross-faded over a period).
    const double period = 2.0;
    const double ph1 = std::fmod(t / period, 1.0), ph2 = std::fmod(t / period + 0.5, 1.0);
    const double w1 = 1.0 - std::abs(2.0 * ph1 - 1.0), w2 = 1.0 - w1;

    for (size_t vi = 0; vi < states.size(); ++vi) {
      ViewState& st = states[vi];
      const Camera& cam = st.opt.camera;
      if (st.opt.jitter && frame > 0) {
        const double a = std::exp(-dt / st.opt.jitter_correlation_s), b = std::sqrt(1 - a * a);
        const double sr = st.opt.jitter_rotation_deg * kPi / 180.0, stt = st.opt.jitter_translation_m;
        for (int k = 0; k < 3; ++k) st.jitter[k] = a * st.jitter[k] + b * sr * rng.Normal();
        for (int k = 3; k < 6; ++k) st.jitter[k] = a * st.jitter[k] + b * stt * rng.Normal();
      }
      const Rigid3d pose = st.opt.jitter ? JitteredPose(st.opt.cam_from_world, st.jitter) : st.opt.cam_from_world;
      st.poses.push_back(pose);
      const Rigid3d wc = pose.Inverse();
      const Eigen::Matrix3d R_wc = wc.R();
      const Eigen::Vector3d center = wc.translation;
      const Eigen::Matrix3d R_ref = st.ref_pose.R();
      const Eigen::Vector3d t_ref = st.ref_pose.translation;
      cv::Mat img(cam.height, cam.width, CV_8UC3);

      auto work = [&](int th) {
        for (int y = th; y < cam.height; y += options.threads) {
          uint8_t* out = img.ptr<uint8_t>(y);
          for (int x = 0; x < cam.width; ++x) {
            const size_t i = size_t(y) * cam.width + x;
            Eigen::Vector3d bgr;
            bool is_water = false;
            Eigen::Vector2d en;
            if (!st.opt.jitter) {
              const uint8_t* p = st.ref_bgr.ptr<uint8_t>(y) + 3 * x;
              bgr = Eigen::Vector3d(p[0], p[1], p[2]);
              is_water = st.water[i];
              en = st.water_en[i];
            } else {
              // Reproject from the reference through the first-surface height (fixed-point iterations).
              const Eigen::Vector3d d = R_wc * Eigen::Vector3d(st.normalized[i].x(), st.normalized[i].y(), 1.0);
              double z = level;
              Eigen::Vector2d pr(0, 0);
              for (int it = 0; it < 3; ++it) {
                const double tt = (z - center.z()) / d.z();
                const Eigen::Vector3d X = center + tt * d;
                const Eigen::Vector3d pc = R_ref * X + t_ref;
                pr = Eigen::Vector2d(st.ref_camera.fx * pc.x() / pc.z() + st.ref_camera.cx,
                                     st.ref_camera.fy * pc.y() / pc.z() + st.ref_camera.cy);
                const int rx = std::clamp(int(std::lround(pr.x())), 0, st.ref_camera.width - 1);
                const int ry = std::clamp(int(std::lround(pr.y())), 0, st.ref_camera.height - 1);
                const double zn = st.ref_z.at<double>(ry, rx);
                if (!std::isfinite(zn)) break;
                if (it == 2 || std::abs(zn - z) < 1e-6) {
                  is_water = std::abs(zn - level) < 1e-9;
                  en = X.head<2>();
                  break;
                }
                z = zn;
              }
              bgr = SampleBgr(st.ref_bgr, pr.x(), pr.y());
              if (is_water && !river.IsWet(en.x(), en.y())) is_water = false;
            }
            if (is_water && texture_mode) {
              // Footprint of the pixel on the water: range / (f cos(incidence)) = range^2 / (f height).
              const double range2 = (Eigen::Vector3d(en.x(), en.y(), level) - center).squaredNorm();
              const double footprint = range2 / (cam.fx * std::max(1e-6, center.z() - level));
              double c[3] = {bgr[0], bgr[1], bgr[2]};
              texture->Shade(texture->At(en.x(), en.y()), footprint, c);
              bgr = Eigen::Vector3d(c[0], c[1], c[2]);
            } else if (is_water) {
              const Eigen::Vector2d u = vel.At(en.x(), en.y());
              const Eigen::Vector2d loc(en.x() - river.options().origin_easting_m,
                                        en.y() - river.options().origin_northing_m);
              const double tex = w1 * tile.At(loc.x() - u.x() * ph1 * period, loc.y() - u.y() * ph1 * period) +
                                 w2 * tile.At(loc.x() - u.x() * ph2 * period + 1.7, loc.y() - u.y() * ph2 * period + 0.9);
              bgr *= 1.0 + options.water_texture_contrast * tex;
            }
            for (int c = 0; c < 3; ++c) out[3 * x + c] = uint8_t(std::lround(std::clamp(bgr[c], 0.0, 255.0)));
          }
        }
      };
      std::vector<std::thread> pool;
      for (int th = 1; th < options.threads; ++th) pool.emplace_back(work, th);
      work(0);
      for (auto& th : pool) th.join();

      // Glare speckles: tiny saturated spots.
      for (const Glint& g : glints) {
        Eigen::Vector2d px;
        if (!ProjectIntoImage(cam, pose.Apply(g.position_in_world), 3, &px)) continue;
        const double age = (t - g.birth_s) / std::max(1e-6, g.life_s);
        const double peak = 1.0 - age;
        for (int yy = int(px.y()) - 2; yy <= int(px.y()) + 3; ++yy)
          for (int xx = int(px.x()) - 2; xx <= int(px.x()) + 3; ++xx) {
            if (xx < 0 || yy < 0 || xx >= cam.width || yy >= cam.height) continue;
            const double r2 = (xx - px.x()) * (xx - px.x()) + (yy - px.y()) * (yy - px.y());
            const double a = peak * std::exp(-r2 / (2 * 0.8 * 0.8));
            uint8_t* o = img.ptr<uint8_t>(yy) + 3 * xx;
            for (int c = 0; c < 3; ++c) o[c] = uint8_t(std::lround(o[c] + (255.0 - o[c]) * a));
          }
      }
      // Texture mode: sensor noise on every pixel (grey, approximately Gaussian: sum of four uniforms from
      // one hash of seed, view, frame and pixel, so independent of the thread count).
      if (texture_mode && options.texture.noise_sigma_grey > 0) {
        const double sigma = options.texture.noise_sigma_grey;
        const uint64_t base = (options.texture.seed * 0x9e3779b97f4a7c15ull) ^ (uint64_t(vi) << 56) ^
                              (uint64_t(frame) * 0xbf58476d1ce4e5b9ull);
        for (int y = 0; y < cam.height; ++y) {
          uint8_t* o = img.ptr<uint8_t>(y);
          for (int x = 0; x < cam.width; ++x) {
            uint64_t z = base + (uint64_t(y) * cam.width + x) * 0x9e3779b97f4a7c15ull;
            z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
            z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
            z ^= z >> 31;
            const double sum = double(z & 0xffff) + double((z >> 16) & 0xffff) + double((z >> 32) & 0xffff) +
                               double(z >> 48);
            const double g = (sum / 65535.0 - 2.0) * std::sqrt(3.0);  // unit variance
            for (int c = 0; c < 3; ++c) o[3 * x + c] = uint8_t(std::lround(std::clamp(o[3 * x + c] + sigma * g, 0.0, 255.0)));
          }
        }
      }
      // Particles: anti-aliased discs at the exact projection of their centre.
      for (const ParticleState& p : particles.particles()) {
        max_id = std::max(max_id, p.id);
        const Eigen::Vector3d pc = pose.Apply(p.position_in_world);
        Eigen::Vector2d px(std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN());
        double r_px = 0;
        bool visible = false;
        if (pc.z() > 0) {
          r_px = p.radius_m * cam.fx / pc.z();
          Eigen::Vector2d q;
          if (ProjectIntoImage(cam, pc, 0, &q)) {
            px = q;
            visible = true;
            if (!st.opt.jitter) {
              const int ix = int(std::lround(px.x())), iy = int(std::lround(px.y()));
              visible = st.water[size_t(iy) * cam.width + ix] != 0;  // occluded by a bank otherwise
            }
          }
        }
        if (visible) {
          const Eigen::Vector3d colour = 255.0 * p.brightness * Eigen::Vector3d(kParticleBgr[0], kParticleBgr[1], kParticleBgr[2]);
          const int x0 = int(std::floor(px.x() - r_px - 1)), x1 = int(std::ceil(px.x() + r_px + 1));
          const int y0 = int(std::floor(px.y() - r_px - 1)), y1 = int(std::ceil(px.y() + r_px + 1));
          for (int yy = std::max(0, y0); yy <= std::min(cam.height - 1, y1); ++yy)
            for (int xx = std::max(0, x0); xx <= std::min(cam.width - 1, x1); ++xx) {
              // Coverage by 4x4 sub-samples of the disc (symmetric: the blob centroid is the centre).
              int inside = 0;
              for (int sy = 0; sy < 4; ++sy)
                for (int sx = 0; sx < 4; ++sx) {
                  const double dx = xx + (sx + 0.5) / 4 - 0.5 - px.x(), dy = yy + (sy + 0.5) / 4 - 0.5 - px.y();
                  inside += dx * dx + dy * dy <= r_px * r_px;
                }
              if (!inside) continue;
              const double a = inside / 16.0;
              uint8_t* o = img.ptr<uint8_t>(yy) + 3 * xx;
              for (int c = 0; c < 3; ++c) o[c] = uint8_t(std::lround(o[c] * (1 - a) + colour[c] * a));
            }
        }
        if (!visible) px = Eigen::Vector2d(-1, -1);
        st.track_rows.push_back({std::to_string(frame), F(t, 6), std::to_string(p.id), F(p.position_in_world.x(), 6),
                                 F(p.position_in_world.y(), 6), F(p.position_in_world.z(), 4), F(p.velocity_m_s.x(), 6),
                                 F(p.velocity_m_s.y(), 6), F(px.x(), 4), F(px.y(), 4), F(r_px, 3),
                                 F(p.radius_m, 4), F(p.brightness, 6), visible ? "1" : "0"});
      }
      st.writer.write(img);
      if (frame == 0) {
        std::vector<uchar> buf;
        cv::imencode(".png", img, buf);
        WriteFileAtomic(JoinPath(frames_dir, st.opt.name + "_0000.png"), std::string(buf.begin(), buf.end()));
      }
      if (frame_callback) frame_callback(int(vi), frame, img);
    }
    particles.Step(dt);
    if (texture) texture->Advance();
    progress.Update(frame + 1);
  }

  // ---- Finish: close videos (rename into place), write truth per view.
  for (ViewState& st : states) {
    st.writer.release();
    if (std::rename(st.temp_path.c_str(), st.video_path.c_str()) != 0)
      ThrowProcessing("{}: cannot rename the finished video into place", st.video_path);
    std::vector<std::vector<std::string>> rows;
    for (size_t k = 0; k < st.poses.size(); ++k) {
      const Rigid3d& p = st.poses[k];
      const Eigen::Vector3d c = CameraCenterInWorld(p);
      rows.push_back({std::to_string(k), F(k * dt, 6), F(p.rotation.w(), 12), F(p.rotation.x(), 12),
                      F(p.rotation.y(), 12), F(p.rotation.z(), 12), F(p.translation.x(), 6), F(p.translation.y(), 6),
                      F(p.translation.z(), 6), F(c.x(), 6), F(c.y(), 6), F(c.z(), 6)});
    }
    WriteCsv(JoinPath(truth_dir, "video_" + st.opt.name + "_poses.csv"),
             {"frame", "time_s", "qw", "qx", "qy", "qz", "tx", "ty", "tz", "center_x", "center_y", "center_z"}, rows);
    WriteCsv(JoinPath(truth_dir, "tracks_" + st.opt.name + ".csv"),
             {"frame", "time_s", "id", "x", "y", "z", "u_east_m_s", "u_north_m_s", "px", "py", "radius_px", "radius_m",
              "brightness", "visible"},
             st.track_rows);
    // GCPs seen in the first frame (noise-free projections of the true GCPs with the frame-0 pose).
    std::vector<ImageObservation> obs;
    for (const Gcp& g : river.Gcps()) {
      Eigen::Vector2d px;
      if (PointVisible(river, st.opt.camera, st.poses.front(), g.point_in_world, 3.0, 0.005, &px))
        obs.push_back({st.opt.name + "_0000.png", g.id, px});
    }
    if (!obs.empty()) WriteImageObservations(JoinPath(out_dir, "video_" + st.opt.name + "_gcp_observations.csv"), obs);
    VideoViewTruth vt;
    vt.name = st.opt.name;
    vt.video_file = "video_" + st.opt.name + ".mp4";
    vt.camera = st.opt.camera;
    vt.frames = frames;
    vt.frame_rate_hz = options.frame_rate_hz;
    vt.cam_from_world = st.poses;
    report.views.push_back(vt);
  }
  report.frames = frames;
  report.particles_total = texture_mode ? 0 : max_id + 1;
  report.seconds = timer.Seconds();
  report.frames_per_second = frames * double(views.size()) / std::max(1e-9, report.seconds);
  return report;
}

}  // namespace rivermetry
