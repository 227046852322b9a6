// `rivermetry stiv` — space-time image velocimetry on a river video: the same inputs as `rivermetry ptv` (video,
// camera, pose or GCPs, water level, search mask), search lines at the stations of a section (or from a CSV),
// one velocity per line from the texture orientation in its space-time image. Writes velocities.csv (PTV's
// contract), stations.geojson, sti_<id>.png, lines.png, summary.json, resection.json and options.json into --out.
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "apps/option_flags.h"
#include "apps/video_input_flags.h"
#include "velocimetry/stiv_stage.h"

namespace rivermetry {
namespace {

void SetupStiv(CLI::App* sub) {
  SetupVideoStageCommand<StivStageOptions>(sub, [](const PtvStageInputs& in, const StivStageOptions& o, const std::string& out) {
    const StivStageResult r = RunStivStage(in, o, out);
    std::string counts;
    for (const auto& [k, v] : r.report.status_counts) counts += fmt::format(" {}={}", k, v);
    std::cout << fmt::format("stiv: {} frames, {} lines, {} with a velocity (status:{}); {:.1f} frames/s; wrote {}\n",
                             r.report.frames.frames_delivered, r.report.lines, r.report.kept, counts,
                             r.report.frames_per_second, out);
  });
}

const bool kStiv = RegisterCommand(
    {"stiv", "Space-time image velocimetry along search lines on a river video (one velocity per station)", SetupStiv});

}  // namespace
}  // namespace rivermetry
