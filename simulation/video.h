// River videos of the virtual river: floating particles advected exactly by the surface velocity field
// (RK4 in time), low-contrast moving water texture, short-lived sun-glare speckles, static banks with the
// GCP targets. Two views: a fixed oblique camera on the bank and a hovering UAV with jitter.
//
// Rendering: the static scene is ray traced once per view (VirtualRiver + Appearance, refraction on).
// The fixed camera reuses it for every frame. The UAV's frames are reprojected from a ray-traced
// reference view (slightly larger field of view) through the per-pixel height of the first visible
// surface (water level for water pixels), two fixed-point iterations: exact for the water surface, which
// is where the particles are, and well below 0.1 px elsewhere for the jitter amplitudes used. Particles
// and glare are drawn with each frame's exact true pose.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/geometry.h"
#include "simulation/render.h"
#include "simulation/scene.h"
#include "simulation/water_texture.h"

namespace cv {
class Mat;
}

namespace rivermetry {

// Particle colour (B, G, R) at brightness 1; a particle of brightness b is drawn as 255 b kParticleBgr,
// blended by the disc's sub-pixel coverage.
constexpr double kParticleBgr[3] = {0.88, 0.95, 0.97};

struct ParticleOptions {
  int count = 150;                    // particles alive at any time
  double radius_min_m = 0.04;         // radius range of the floating particles
  double radius_max_m = 0.09;
  double brightness_min = 0.65;       // 0..1 blend towards the particle colour
  double brightness_max = 1.0;
  double seed_s_min_m = -2.0;         // particles are (re)seeded in this along-channel range ...
  double seed_s_max_m = 42.0;         // ... and respawn upstream when they pass seed_s_max_m
  double min_depth_m = 0.03;          // particles entering shallower water respawn (they would strand)
  int rk4_substeps = 4;               // RK4 steps per frame interval
  void Check() const;
};

struct VideoViewOptions {
  std::string name = "fixed";         // file stem: video_<name>.mp4, truth/video_<name>_poses.csv, ...
  Camera camera;                      // intrinsics (image size = video size)
  Rigid3d cam_from_world;             // (mean) pose
  bool jitter = false;                // hovering UAV: random-walk rotation and translation per frame
  double jitter_rotation_deg = 0.25;  // stationary standard deviation of each rotation angle
  double jitter_translation_m = 0.05; // stationary standard deviation of each translation component
  double jitter_correlation_s = 1.5;  // correlation time of the (Ornstein-Uhlenbeck) random walk
  void Check() const;
};

struct VideoOptions {
  // "particles": floating particles over a faint moving texture (the PTV videos; unchanged bit for bit);
  // "texture": texture-only water (no particles, `texture` below; for LSPIV and STIV), sensor noise added.
  std::string content = "particles";
  double frame_rate_hz = 25.0;        // true frame rate
  double duration_s = 2.5;            // clip length
  double water_texture_contrast = 0.05;  // amplitude of the moving water texture (fraction of intensity)
  double glare_per_s_m2 = 0.02;       // sun-glare speckles born per second and square metre of water
  double glare_lifetime_s = 0.12;     // mean life of a speckle
  std::string fourcc = "avc1";        // H.264 through OpenCV/FFmpeg
  int reference_supersampling = 2;    // anti-aliasing of the ray-traced static background
  int threads = 2;
  ParticleOptions particles;          // used by content "particles" only (none are drawn in texture mode)
  WaterTextureOptions texture;        // used by content "texture" only
  uint64_t seed = 1;
  void Check() const;
};

// One particle position at one frame.
struct ParticleState {
  int64_t id = 0;
  double radius_m = 0;
  double brightness = 0;
  Eigen::Vector3d position_in_world = Eigen::Vector3d::Zero();  // on the water surface
  Eigen::Vector2d velocity_m_s = Eigen::Vector2d::Zero();        // true surface velocity (E, N) there
};

// Particles advected by the true surface velocity, shared by all views (same clock).
class ParticleSystem {
 public:
  ParticleSystem(const VirtualRiver& river, const ParticleOptions& options, uint64_t seed);
  // Advances by dt seconds (RK4 with `rk4_substeps` steps); particles leaving the reach or stranding
  // respawn upstream with a new id.
  void Step(double dt_s);
  const std::vector<ParticleState>& particles() const { return particles_; }
  // One RK4 step of a position (exposed for tests).
  Eigen::Vector2d Advect(const Eigen::Vector2d& en, double dt_s) const;

 private:
  ParticleState Spawn(bool anywhere);
  double UniformDraw();
  const VirtualRiver& river_;
  ParticleOptions options_;
  uint64_t rng_state_;
  int64_t next_id_ = 0;
  std::vector<ParticleState> particles_;
};

// Truth written per view.
struct VideoViewTruth {
  std::string name;
  std::string video_file;             // relative to the output directory
  Camera camera;
  int frames = 0;
  double frame_rate_hz = 0;
  std::vector<Rigid3d> cam_from_world;  // per frame
};

struct VideoReport {
  std::vector<VideoViewTruth> views;
  int frames = 0;
  int64_t particles_total = 0;        // distinct particle ids
  double seconds = 0;
  double frames_per_second = 0;       // rendering + encoding rate, frames of all views per second
  // Texture mode: the advected texture grid (river-frame s range, cells, memory).
  double texture_s_min_m = 0, texture_s_max_m = 0;
  int texture_grid_cells = 0;
  double texture_memory_mib = 0;
};

// Renders and writes the videos of all views into `out_dir`: video_<name>.mp4, frames/<name>_0000.png
// (first frame), truth/video_<name>_poses.csv, truth/tracks_<name>.csv (px, py = -1 when not visible;
// header only in texture mode: no particles, the truth of the motion is VirtualRiver::SurfaceVelocity),
// video_<name>_gcp_observations.csv
// (noise-free GCP pixels in frame 0). `frame_callback(view, frame, bgr)` is called for every rendered frame
// (tests use it to measure particles without decoding the lossy video); may be empty.
VideoReport RenderVideos(const VirtualRiver& river, const Appearance& appearance,
                         const std::vector<VideoViewOptions>& views, const VideoOptions& options,
                         const std::string& out_dir,
                         const std::function<void(int view, int frame, const cv::Mat& bgr)>& frame_callback = {});

}  // namespace rivermetry
