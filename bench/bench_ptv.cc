// PTV benchmark: frames per second per step and for the whole chain on a 1920x1080 25 fps H.264 video,
// fixed camera and with co-registration, and peak memory. A synthetic clip (floating particles advected by
// a known field over a dark water surface, textured banks) is rendered and encoded first.
//
//   bench_ptv [seconds=8] [workdir=/tmp/rivermetry_bench_ptv] [runs=fixed,lk,coreg]
//
// The clip is rendered once per workdir and length (bench_1080p_<frames>f.mp4, deterministic) and reused by
// later runs; `runs` picks the chains measured (for profiling one of them).
//
// Each run's outputs (velocities.csv, tracks_raw.csv, ...) are written after its timing to
// workdir/<fixed_ncc|fixed_lk|coreg_ncc>/, so a change of the chain can be checked for unchanged results.
#include <cmath>
#include <filesystem>
#include <ctime>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/camera.h"
#include "core/file_util.h"
#include "core/log.h"
#include "simulation/render.h"  // LookAt
#include "velocimetry/frame_source.h"
#include "velocimetry/ptv.h"
#include "velocimetry/ptv_io.h"
#include "velocimetry/search_mask.h"

using namespace rivermetry;


int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 8.0;
  const std::string dir = argc > 2 ? argv[2] : "/tmp/rivermetry_bench_ptv";
  const std::string runs = argc > 3 ? argv[3] : "fixed,lk,coreg";
  SetLogLevel(LogLevel::kWarning);
  EnsureDirectory(dir);
  Camera cam;
  cam.width = 1920;
  cam.height = 1080;
  cam.fx = cam.fy = 1550;
  cam.cx = 959.5;
  cam.cy = 539.5;
  cam.k1 = -0.2;
  cam.k2 = 0.03;
  const Rigid3d pose = LookAt({0, -6, 5}, {0, 8, 0});
  const std::vector<Eigen::Vector2d> water = {{-8, 0}, {8, 0}, {8, 14}, {-8, 14}};
  SearchMaskOptions mo;
  mo.water_level_m = 0;
  const cv::Mat mask = MaskFromWaterPolygon(cam, pose, water, mo);

  // Background: textured banks, dark faint water.
  cv::RNG rng(1);
  cv::Mat tex(cam.height, cam.width, CV_32F);
  rng.fill(tex, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(tex, tex, cv::Size(0, 0), 2.0);
  cv::normalize(tex, tex, 0, 255, cv::NORM_MINMAX);
  cv::Mat bg(cam.height, cam.width, CV_32F);
  for (int r = 0; r < bg.rows; ++r)
    for (int c = 0; c < bg.cols; ++c)
      bg.at<float>(r, c) = mask.at<uint8_t>(r, c) ? 35.f + 0.08f * tex.at<float>(r, c) : tex.at<float>(r, c);
  std::mt19937 gen(2);
  std::uniform_real_distribution<double> ux(-20, 8), uy(0, 14);
  std::vector<Eigen::Vector2d> particles(1500);
  for (auto& p : particles) p = {ux(gen), uy(gen)};
  auto velocity = [](const Eigen::Vector2d& p) { return Eigen::Vector2d(0.7 + 0.03 * p.y(), 0.0); };

  const double fps = 25.0;
  const int frames = int(std::lround(seconds * fps));
  const std::string video = dir + "/bench_1080p_" + std::to_string(frames) + "f.mp4";
  Timer t_render;
  if (FileExists(video)) {
    std::printf("bench_ptv: reusing %s (%d frames 1920x1080 @ %.0f fps)\n", video.c_str(), frames, fps);
  } else {
    const std::string partial = dir + "/partial_" + std::to_string(frames) + "f.mp4";
    cv::VideoWriter w(partial, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), fps,
                      cv::Size(cam.width, cam.height), true);
    if (!w.isOpened()) {
      std::fprintf(stderr, "cannot open an H.264 writer for %s\n", video.c_str());
      return 2;
    }
    for (int k = 0; k < frames; ++k) {
      cv::Mat f = bg.clone();
      const double t = k / fps;
      for (const auto& p0 : particles) {
        const Eigen::Vector2d p = p0 + velocity(p0) * t;
        const Eigen::Vector3d pc = pose.Apply({p.x(), p.y(), 0.0});
        if (pc.z() <= 0) continue;
        const Eigen::Vector2d uv = cam.Project(pc);
        if (!cam.IsInImage(uv, 8)) continue;
        for (int y = int(uv.y()) - 6; y <= int(uv.y()) + 6; ++y)
          for (int x = int(uv.x()) - 6; x <= int(uv.x()) + 6; ++x) {
            const double d2 = (x - uv.x()) * (x - uv.x()) + (y - uv.y()) * (y - uv.y());
            float& v = f.at<float>(y, x);
            v = float(v + (230.0 - v) * std::exp(-d2 / (2 * 2.2 * 2.2)));
          }
      }
      cv::Mat f8, bgr;
      f.convertTo(f8, CV_8U);
      cv::cvtColor(f8, bgr, cv::COLOR_GRAY2BGR);
      w.write(bgr);
    }
    w.release();
    std::filesystem::rename(partial, video);
    std::printf("bench_ptv: rendered and encoded %d frames 1920x1080 @ %.0f fps in %.1f s\n", frames, fps,
                t_render.Seconds());
  }

  // The same inputs as files, for timing the whole `rivermetry ptv` process on this clip (docs/velocimetry.md).
  WriteOpenCvCameraYaml(cam, dir + "/camera.yaml");
  WritePoseJson(dir + "/pose.json", pose);
  cv::imwrite(dir + "/mask.png", mask);
  std::printf("bench_ptv: the whole process: rivermetry ptv --video %s --camera %s/camera.yaml --pose %s/pose.json "
              "--water-level 0 --mask %s/mask.png --out %s/cli\n",
              video.c_str(), dir.c_str(), dir.c_str(), dir.c_str(), dir.c_str());

  // Decoding alone (producer thread, grey conversion).
  {
    FrameSourceOptions o;
    o.path = video;
    Timer t;
    const std::clock_t c0 = std::clock();
    FrameSource src(o);
    Frame f;
    int n = 0;
    while (src.Next(&f)) ++n;
    const double s = t.Seconds();
    std::printf("decode + grey only      : %6.1f frames/s wall (%d frames, %.2f s; CPU %.1f ms/frame)\n", n / s, n, s,
                1e3 * double(std::clock() - c0) / CLOCKS_PER_SEC / n);
  }
  auto run = [&](bool coregister, const std::string& tracker, const char* label, const char* folder) {
    PtvInputs in;
    in.camera = cam;
    in.cam_from_world = pose;
    in.water_plane_in_world = Plane::Horizontal(0);
    in.search_mask = mask;
    PtvOptions o;
    o.frames.path = video;
    o.coregister = coregister;
    o.tracker.method = tracker;
    Timer t;
    const std::clock_t c0 = std::clock();
    const PtvResult r = RunPtv(in, o);
    const double s = t.Seconds();
    const double cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
    const PtvReport& rep = r.report;
    const double n = double(rep.frames.frames_delivered);
    // Relative error against the known field.
    std::vector<double> e;
    for (const auto& v : r.velocities)
      if (v.rejected_by.empty()) {
        const double truth = velocity(v.center_in_world.head<2>()).norm();
        e.push_back(std::abs(v.speed_m_s - truth) / truth);
      }
    std::sort(e.begin(), e.end());
    std::printf("%s: %6.1f frames/s whole chain wall (%.0f frames, %.2f s; CPU %.1f ms/frame all threads) | per "
                "frame (wall): decode thread %.1f ms, co-registration %.1f ms, detection %.1f ms, tracking %.1f ms, "
                "georef %.2f ms total | tracks %lld kept %lld, median rel. error %.2f %%\n",
                label, n / s, n, s, 1e3 * cpu / n, 1e3 * rep.frames.decode_seconds / n,
                1e3 * rep.seconds_coregistration / n, 1e3 * rep.seconds_detection / n,
                1e3 * rep.seconds_tracking / n, 1e3 * rep.seconds_georeferencing, (long long)rep.tracks_total,
                (long long)rep.tracks_kept, e.empty() ? -1.0 : 100 * e[e.size() / 2]);
    if (coregister)
      std::printf("  co-registration: %d/%d registered, stable-template error %.3f px\n", rep.coregistration.registered,
                  rep.coregistration.frames, rep.coregistration.template_error_mean_px);
    Timer t_out;
    WritePtvOutputs(dir + "/" + folder, o.ToJson(), r, "", Json::object());
    std::printf("  outputs (csv, geojson, pictures) written in %.2f s\n", t_out.Seconds());
  };
  auto wanted = [&](const std::string& name) { return ("," + runs + ",").find("," + name + ",") != std::string::npos; };
  if (wanted("fixed")) run(false, "ncc", "fixed camera, NCC     ", "fixed_ncc");
  if (wanted("lk")) run(false, "lk", "fixed camera, LK      ", "fixed_lk");
  if (wanted("coreg")) run(true, "ncc", "co-registration, NCC  ", "coreg_ncc");
  std::printf("peak memory: %.0f MiB (includes the renderer's frames)\n", PeakMemoryMiB());
  std::printf("machine load average at the end: see `uptime`; wall figures are only meaningful on an idle machine\n");
  return 0;
}
