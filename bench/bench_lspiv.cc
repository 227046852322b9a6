// LSPIV benchmark: frames per second of the whole chain (decode, orthorectification, correlation), the time in
// each part, peak memory, the ortho grid and window counts, on the virtual river's 1920x1080 25 fps H.264
// texture-only clip (SurveyPreset("texture"), fixed bank camera), with the default options (pose from the
// truth, mask from the bed mesh). For context, the median relative error of the kept vectors against
// VirtualRiver::SurfaceVelocity.
//
//   bench_lspiv [seconds=6] [workdir=/tmp/rivermetry_bench_lspiv] [--mode ensemble|pairs|both|ortho]
//               [--pair-stride N] [--overlap X] [--predictor-pairs N]   (LspivOptions' fields; default: the
//               options' defaults)
//
// Rendering costs ~1.5 CPU s per frame: the clip is cached in <workdir>/clip_<key>/ (key: the render options)
// and reused on reruns.
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "core/file_util.h"
#include "core/log.h"
#include "core/point_cloud.h"
#include "simulation/render.h"
#include "simulation/scene.h"
#include "simulation/survey.h"
#include "simulation/video.h"
#include "testing/virtual_river_mesh.h"
#include "velocimetry/frame_source.h"
#include "velocimetry/lspiv.h"
#include "velocimetry/ortho.h"
#include "velocimetry/search_mask.h"

using namespace rivermetry;

namespace {


// CPU seconds of the process (all threads).
double CpuSeconds() {
  struct rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double PeakRssMiB() {
  struct rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;  // kB on Linux
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // each figure as soon as it is measured
  double seconds = 6.0;
  std::string dir = "/tmp/rivermetry_bench_lspiv", mode = "both";
  int pair_stride = LspivOptions().pair_stride, predictor_pairs = LspivOptions().predictor_pairs;
  double overlap = LspivOptions().overlap;
  std::vector<std::string> pos;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--mode" && i + 1 < argc)
      mode = argv[++i];
    else if (a == "--pair-stride" && i + 1 < argc)
      pair_stride = std::atoi(argv[++i]);
    else if (a == "--overlap" && i + 1 < argc)
      overlap = std::atof(argv[++i]);
    else if (a == "--predictor-pairs" && i + 1 < argc)
      predictor_pairs = std::atoi(argv[++i]);
    else
      pos.push_back(a);
  }
  if (pos.size() > 0) seconds = std::atof(pos[0].c_str());
  if (pos.size() > 1) dir = pos[1];
  if (mode != "ensemble" && mode != "pairs" && mode != "both" && mode != "ortho") {
    std::fprintf(stderr, "--mode must be ensemble, pairs, both or ortho (the orthorectification alone)\n");
    return 1;
  }
  SetLogLevel(LogLevel::kWarning);
  SurveyOptions so = SurveyPreset("texture");
  so.video.duration_s = seconds;
  const VirtualRiver river(so.scene);
  std::vector<VideoViewOptions> views = DefaultVideoViews(river, so);
  views.resize(1);  // the fixed view only
  // Cache key: everything that changes the clip here (the preset is fixed; its duration, size, rate, seed).
  char key[160];
  std::snprintf(key, sizeof key, "clip_texture_%dx%d_%.0ffps_%.2fs_seed%llu_renew%.2f", so.video_width,
                so.video_height, so.video.frame_rate_hz, so.video.duration_s, (unsigned long long)so.video.seed,
                so.video.texture.renewal_s);
  const std::string clip_dir = dir + "/" + key;
  const std::string video = clip_dir + "/video_fixed.mp4";
  const std::string done = clip_dir + "/.complete";
  if (!std::filesystem::exists(done)) {
    EnsureDirectory(clip_dir);
    Timer t;
    const Appearance appearance(river, so.appearance);
    const VideoReport vr = RenderVideos(river, appearance, views, so.video, clip_dir);
    std::printf("bench_lspiv: rendered and encoded %d frames 1920x1080 @ %.0f fps in %.1f s (%s)\n", vr.frames,
                so.video.frame_rate_hz, t.Seconds(), clip_dir.c_str());
    WriteFileAtomic(done, "ok\n");
  } else {
    std::printf("bench_lspiv: reusing the rendered clip %s\n", video.c_str());
  }
  const VideoViewOptions& view = views.front();
  {
    FrameSourceOptions o;
    o.path = video;
    Timer t;
    const double c0 = CpuSeconds();
    FrameSource src(o);
    Frame f;
    int n = 0;
    while (src.Next(&f)) ++n;
    const double s = t.Seconds();
    std::printf("decode + grey only : %6.1f frames/s wall (%d frames, %.2f s; CPU %.1f ms/frame)\n", n / s, n, s,
                1e3 * (CpuSeconds() - c0) / n);
  }
  PtvInputs in;
  in.camera = view.camera;
  in.cam_from_world = view.cam_from_world;  // the truth
  in.water_plane_in_world = river.WaterPlane();
  SearchMaskOptions mo;
  mo.water_level_m = river.WaterLevel();
  mo.erode_px = 3;
  in.search_mask = MaskFromMesh(view.camera, in.cam_from_world, testing::VirtualRiverBedMesh(river), mo);
  {
    // The orthorectification alone: the grid's construction (once per video) and one remap per frame.
    Timer t;
    const Orthorectifier ortho(in.camera, in.cam_from_world, river.WaterLevel(), in.search_mask, OrthoOptions());
    const double build_s = t.Seconds();
    FrameSourceOptions o;
    o.path = video;
    FrameSource src(o);
    Frame f;
    src.Next(&f);
    cv::Mat out;
    const int reps = 20;
    Timer t2;
    double c0 = CpuSeconds();
    for (int i = 0; i < reps; ++i) ortho.Rectify(f.gray, &out);
    const double full_ms = 1e3 * t2.Seconds() / reps, full_cpu_ms = 1e3 * (CpuSeconds() - c0) / reps;
    Timer t3;
    c0 = CpuSeconds();
    for (int i = 0; i < reps; ++i) ortho.RectifyWater(f.gray, &out);
    const double water_ms = 1e3 * t3.Seconds() / reps, water_cpu_ms = 1e3 * (CpuSeconds() - c0) / reps;
    std::printf("ortho alone        : grid %dx%d (%.2f M cells, %.2f M water, %.2f M in the water spans), construction "
                "%.2f s; remap of the whole grid %.1f ms/frame wall (CPU %.1f ms), of the water spans %.1f ms/frame "
                "wall (CPU %.1f ms)\n",
                ortho.grid().cols, ortho.grid().rows, 1e-6 * ortho.grid().cols * ortho.grid().rows,
                1e-6 * ortho.report().cells_valid, 1e-6 * ortho.water_span_cells(), build_s, full_ms, full_cpu_ms,
                water_ms, water_cpu_ms);
  }
  std::vector<std::string> modes = mode == "both"    ? std::vector<std::string>{"ensemble", "pairs"}
                                  : mode == "ortho" ? std::vector<std::string>{}
                                                    : std::vector<std::string>{mode};
  for (const std::string& m : modes) {
    LspivOptions o;  // the defaults
    o.frames.path = video;
    o.mode = m;
    o.pair_stride = pair_stride;
    o.overlap = overlap;
    o.predictor_pairs = predictor_pairs;
    Timer t;
    const double c0 = CpuSeconds();
    const LspivResult r = RunLspiv(in, o);
    const double s = t.Seconds(), cpu = CpuSeconds() - c0;
    const LspivReport& rep = r.report;
    const double n = double(rep.frames.frames_delivered);
    std::vector<double> e;
    for (const LspivVector& v : r.vectors)
      if (v.status == "kept") {
        const Eigen::Vector2d truth = river.SurfaceVelocity(v.position_in_world.x(), v.position_in_world.y());
        if (truth.norm() > 1e-3) e.push_back((v.velocity_m_s - truth).norm() / truth.norm());
      }
    std::sort(e.begin(), e.end());
    // Window-pairs correlated: pass 1 (predictor_pairs at step 1 on a quarter of the windows when there are more
    // than 400) and pass 2 (every water window, pairs_used).
    const double pass1 = double(std::min<int64_t>(o.predictor_pairs, rep.frames_used - 1)) *
                         (rep.windows_water > 400 ? 0.25 : 1.0) * rep.windows_water;
    const double window_pairs = pass1 + double(rep.pairs_used) * rep.windows_water;
    std::printf("%-8s: %6.1f frames/s whole chain wall (%.0f frames, %.2f s; CPU %.1f ms/frame all threads, %.2f cores "
                "busy); report (wall): frames (decode + ortho) %.2f s, of which ortho %.2f s (%.1f ms/frame), "
                "background %.2f s, correlation %.2f s (pass 1 %.2f s; %.1f us per water window and pair, %.0f k "
                "window-pairs), total %.2f s, %.1f frames/s\n",
                m.c_str(), n / s, n, s, 1e3 * cpu / n, cpu / s, rep.seconds_frames, rep.seconds_ortho,
                1e3 * rep.seconds_ortho / n, rep.seconds_background, rep.seconds_correlation, rep.seconds_predictor,
                1e6 * rep.seconds_correlation / window_pairs, 1e-3 * window_pairs, rep.seconds_total,
                rep.frames_per_second);
    std::printf("          ortho grid %dx%d cells of %.1f mm (%lld water cells), %d windows of %d px (%d water), %d "
                "kept, step %d, pair stride %d, overlap %.2f, %lld pairs; frames memory %lld MB | |rel. vector error| median %.2f %%, "
                "p90 %.2f %% (%zu vectors)\n",
                rep.ortho.grid.cols, rep.ortho.grid.rows, 1e3 * rep.ortho.grid.cell_size_m,
                (long long)rep.ortho.cells_valid, rep.windows, o.window_px, rep.windows_water, rep.vectors_kept,
                rep.frame_step, o.pair_stride, o.overlap, (long long)rep.pairs_used, (long long)rep.peak_memory_frames_mb,
                e.empty() ? -1.0 : 100 * e[e.size() / 2], e.empty() ? -1.0 : 100 * e[e.size() * 9 / 10], e.size());
  }
  std::printf("peak memory (VmHWM / ru_maxrss): %.0f MiB / %.0f MiB (includes the renderer's when it ran)\n",
              PeakMemoryMiB(), PeakRssMiB());
  return 0;
}
