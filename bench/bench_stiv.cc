// STIV benchmark: frames per second of the whole chain (decode, sampling of 25 search lines, orientation) on a
// 1920x1080 25 fps H.264 video of textured water advected by a known field (fixed bank camera), the accuracy
// at the stations against that field, and peak memory.
//
//   bench_stiv [seconds=10] [workdir=/tmp/rivermetry_bench_stiv] [stations=25]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/file_util.h"
#include "core/log.h"
#include "simulation/render.h"  // LookAt
#include "velocimetry/frame_source.h"
#include "velocimetry/search_mask.h"
#include "velocimetry/stiv.h"

using namespace rivermetry;


int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 10.0;
  const std::string dir = argc > 2 ? argv[2] : "/tmp/rivermetry_bench_stiv";
  const int stations = argc > 3 ? std::atoi(argv[3]) : 25;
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
  const std::vector<Eigen::Vector2d> water = {{-10, 0}, {10, 0}, {10, 14}, {-10, 14}};
  SearchMaskOptions mo;
  mo.water_level_m = 0;
  const cv::Mat mask = MaskFromWaterPolygon(cam, pose, water, mo);
  auto speed = [](double y) { return 0.7 + 0.03 * y; };  // east, m/s

  // Per pixel: the world point on the water (z = 0); a world texture at 1 cm, advected along X.
  const double res = 0.01, x0 = -30, y0 = -2;
  cv::Mat tex(1800, 5000, CV_32F);
  cv::RNG rng(1);
  rng.fill(tex, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(tex, tex, cv::Size(0, 0), 3.0);
  cv::normalize(tex, tex, 30, 220, cv::NORM_MINMAX);
  cv::Mat base_x(cam.height, cam.width, CV_32F), base_y(cam.height, cam.width, CV_32F), shift(cam.height, cam.width, CV_32F);
  const Rigid3d world_from_cam = pose.Inverse();
  for (int r = 0; r < cam.height; ++r)
    for (int c = 0; c < cam.width; ++c) {
      const Eigen::Vector3d d = world_from_cam.rotation * cam.PixelToRay(Eigen::Vector2d(c, r));
      const Eigen::Vector3d o = world_from_cam.translation;
      const double t = d.z() < -1e-6 ? std::min(-o.z() / d.z(), 200.0) : 200.0;
      const Eigen::Vector3d p = o + t * d;
      base_x.at<float>(r, c) = float((p.x() - x0) / res);
      base_y.at<float>(r, c) = float((p.y() - y0) / res);
      shift.at<float>(r, c) = mask.at<uint8_t>(r, c) ? float(speed(p.y()) / res) : 0.f;
    }

  const double fps = 25.0;
  const int frames = int(std::lround(seconds * fps));
  const std::string video = dir + "/bench_stiv_1080p.mp4";
  Timer t_render;
  {
    cv::VideoWriter w(video, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), fps,
                      cv::Size(cam.width, cam.height), true);
    if (!w.isOpened()) {
      std::fprintf(stderr, "cannot open an H.264 writer for %s\n", video.c_str());
      return 2;
    }
    cv::Mat mx, f, f8, bgr, noise(cam.height, cam.width, CV_32F);
    for (int k = 0; k < frames; ++k) {
      cv::scaleAdd(shift, -k / fps, base_x, mx);
      cv::remap(tex, f, mx, base_y, cv::INTER_LINEAR, cv::BORDER_REFLECT);
      rng.fill(noise, cv::RNG::NORMAL, 0, 2.0);
      f += noise;
      f.convertTo(f8, CV_8U);
      cv::cvtColor(f8, bgr, cv::COLOR_GRAY2BGR);
      w.write(bgr);
    }
  }
  std::printf("bench_stiv: rendered and encoded %d frames 1920x1080 @ %.0f fps in %.1f s\n", frames, fps,
              t_render.Seconds());
  {
    FrameSourceOptions o;
    o.path = video;
    Timer t;
    FrameSource src(o);
    Frame f;
    int n = 0;
    while (src.Next(&f)) ++n;
    std::printf("decode + grey only : %6.1f frames/s wall (%d frames)\n", n / t.Seconds(), n);
  }
  PtvInputs in;
  in.camera = cam;
  in.cam_from_world = pose;
  in.water_plane_in_world = Plane::Horizontal(0);
  in.search_mask = mask;
  for (const std::string method : {"xcorr", "fft", "tensor"}) {
    StivOptions o;
    o.method = method;
    o.section_line = {0, 1, 0, 13};
    o.stations = stations;
    o.line_length_m = 3;
    FrameSourceOptions fo;
    fo.path = video;
    Timer t;
    const std::clock_t c0 = std::clock();
    const StivResult r = RunStiv(in, PlaceStivLines(o), o, fo, false, CoregistrationOptions());
    const double s = t.Seconds(), cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
    const double n = double(r.report.frames.frames_delivered);
    std::vector<double> e;
    for (const auto& l : r.lines)
      if (l.status == "kept") {
        const double truth = speed(l.center_in_world.y());
        e.push_back(std::abs(l.velocity_m_s.x() - truth) / truth + std::abs(l.velocity_m_s.y()) / truth);
      }
    std::sort(e.begin(), e.end());
    std::printf("%-6s %d stations: %6.1f frames/s whole chain wall (%.0f frames, %.2f s; CPU %.1f ms/frame all "
                "threads; sampling %.2f ms/frame, orientation %.3f s total) | kept %d/%d, |rel. error| median %.2f %%, "
                "max %.2f %%\n",
                method.c_str(), stations, n / s, n, s, 1e3 * cpu / n, 1e3 * r.report.seconds_sampling / n,
                r.report.seconds_orientation, r.report.kept, r.report.lines, e.empty() ? -1.0 : 100 * e[e.size() / 2],
                e.empty() ? -1.0 : 100 * e.back());
  }
  std::printf("peak memory: %.0f MiB (includes the renderer's maps and texture, ~200 MiB)\n", PeakMemoryMiB());
  return 0;
}
