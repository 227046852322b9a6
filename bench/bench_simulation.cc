// Benchmark of the virtual river: ray tracing rate, photo rendering (pixels/s), video frames/s, and the
// time to generate a preset. Usage: bench_simulation [--preset small|reach|none] [--out DIR] [--threads N]
#include <cstdio>
#include <ctime>
#include <cstring>
#include <string>

#include <opencv2/core.hpp>

#include "core/file_util.h"
#include "core/log.h"
#include "simulation/render.h"
#include "simulation/scene.h"
#include "simulation/survey.h"
#include "simulation/video.h"

using namespace rivermetry;

int main(int argc, char** argv) {
  std::string preset = "small", out = "/tmp/rivermetry_bench_simulation";
  int threads = 2;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--preset")) preset = argv[i + 1];
    else if (!std::strcmp(argv[i], "--out")) out = argv[i + 1];
    else if (!std::strcmp(argv[i], "--threads")) threads = std::atoi(argv[i + 1]);
  }
  SetLogLevel(LogLevel::kWarning);
  setvbuf(stdout, nullptr, _IOLBF, 0);
  const VirtualRiver river{SceneOptions{}};
  const Appearance look(river, AppearanceOptions{});

  // Scene evaluation and single rays.
  {
    const Eigen::Vector2d c = river.FromRiver(20, 0);
    double acc = 0;
    Timer t;
    const int n = 1000000;
    for (int i = 0; i < n; ++i) acc += river.BedElevation(c.x() + i * 1e-5, c.y() + i * 7e-6);
    const double bed_ns = t.Seconds() * 1e9 / n;
    t.Restart();
    const int nr = 200000;
    const Eigen::Vector3d cam(c.x(), c.y(), river.WaterLevel() + 25.0);
    for (int i = 0; i < nr; ++i) {
      const Ray r{cam, Eigen::Vector3d(0.4 * std::sin(i * 0.001), 0.3 * std::cos(i * 0.0013), -1).normalized()};
      acc += river.IntersectRay(r, true).point_in_world.z();
    }
    const double ray_ns = t.Seconds() * 1e9 / nr;
    t.Restart();
    const int nv = 20000;
    for (int i = 0; i < nv; ++i) acc += river.SurfaceVelocity(c.x() + i * 1e-4, c.y()).x();
    const double vel_ns = t.Seconds() * 1e9 / nv;
    std::printf("scene: bed elevation %.0f ns, ray trace (with refraction) %.0f ns = %.2f Mrays/s, surface velocity %.0f ns (%g)\n",
                bed_ns, ray_ns, 1e3 / ray_ns, vel_ns, acc * 0);
  }

  // Photo rendering rate.
  for (int k = 0; k < 2; ++k) {
    Camera cam;
    cam.width = k == 0 ? 640 : 1600;
    cam.height = k == 0 ? 480 : 1200;
    cam.fx = cam.fy = k == 0 ? 520 : 1400;
    cam.cx = 0.5 * (cam.width - 1), cam.cy = 0.5 * (cam.height - 1);
    cam.k1 = -0.06;
    const Eigen::Vector2d c = river.FromRiver(20, 0);
    const double h = k == 0 ? 25.0 : 14.0;
    const Rigid3d pose = LookAt(Eigen::Vector3d(c.x(), c.y(), river.WaterLevel() + h),
                                Eigen::Vector3d(c.x(), c.y(), river.WaterLevel()),
                                Eigen::Vector3d(river.FlowDirection().x(), river.FlowDirection().y(), 0));
    RenderOptions ro;
    ro.supersampling = k == 0 ? 2 : 1;
    ro.threads = threads;
    cv::Mat img;
    Timer t;
    const std::clock_t cpu0 = std::clock();
    RenderView(river, look, cam, pose, ro, &img);
    const double s = t.Seconds(), cpu = double(std::clock() - cpu0) / CLOCKS_PER_SEC;
    std::printf("photo %dx%d supersampling %d, %d threads: %.2f s wall (%.2f Mpixel/s), %.2f s CPU (%.2f Mpixel per CPU s)\n",
                cam.width, cam.height, ro.supersampling, threads, s, cam.width * cam.height / s * 1e-6, cpu,
                cam.width * cam.height / cpu * 1e-6);
  }

  // Video frames (both views of the small preset, 1 s).
  {
    SurveyOptions so = SurveyPreset("small");
    VideoOptions vo = so.video;
    vo.duration_s = 1.0;
    vo.threads = threads;
    const std::string dir = out + "_video";
    EnsureDirectory(dir);
    const std::clock_t cpu0 = std::clock();
    const VideoReport r = RenderVideos(river, look, DefaultVideoViews(river, so), vo, dir);
    const double cpu = double(std::clock() - cpu0) / CLOCKS_PER_SEC;
    std::printf("video 2 views %dx%d, %d frames each: %.2f s wall including the ray-traced backgrounds, %.1f frames/s, "
                "%.2f s CPU\n", so.video_width, so.video_height, r.frames, r.seconds, r.frames_per_second, cpu);
  }

  // Texture-only video at 1920x1080 (the "texture" preset's views), 1 s, frames/s and the texture grid.
  {
    SurveyOptions so = SurveyPreset("texture");
    VideoOptions vo = so.video;
    vo.duration_s = 1.0;
    vo.threads = threads;
    const std::string dir = out + "_texture_video";
    EnsureDirectory(dir);
    const std::clock_t cpu0 = std::clock();
    const VideoReport r = RenderVideos(river, look, DefaultVideoViews(river, so), vo, dir);
    const double cpu = double(std::clock() - cpu0) / CLOCKS_PER_SEC;
    std::printf("texture-only video 2 views %dx%d, %d frames each: %.2f s wall including the ray-traced backgrounds "
                "and the texture grid (s %.1f..%.1f m, %d cells, %.0f MiB), %.2f frames/s, %.2f s CPU, peak memory %.0f MiB\n",
                so.video_width, so.video_height, r.frames, r.seconds, r.texture_s_min_m, r.texture_s_max_m,
                r.texture_grid_cells, r.texture_memory_mib, r.frames_per_second, cpu, PeakMemoryMiB());
  }

  if (preset != "none") {
    SurveyOptions o = SurveyPreset(preset);
    o.render.threads = threads;
    o.video.threads = threads;
    const std::clock_t cpu0 = std::clock();
    const SurveyReport r = GenerateSurvey(o, out);
    const double cpu_s = double(std::clock() - cpu0) / CLOCKS_PER_SEC;
    std::printf("preset %s: %.1f s CPU (all threads), %.1f s wall total (photos %.1f s for %d photos, %.2f Mpixel/s; truth %.1f s; videos %.1f s, "
                "%d frames per view, %.1f frames/s), peak memory %.0f MiB\n",
                preset.c_str(), cpu_s, r.seconds_total, r.seconds_photos, r.photos, r.photo_pixels_per_second * 1e-6,
                r.seconds_truth, r.video.seconds, r.video.frames, r.video.frames_per_second, PeakMemoryMiB());
  }
  return 0;
}
