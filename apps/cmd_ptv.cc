// `rivermetry ptv` — particle tracking velocimetry on a river video (the FlowVelo workflow): pose by
// resection from GCPs (or a given pose), search mask (surface mesh/cloud clipped at the water level, a
// water polygon or a mask image), detection + NCC tracking in the original frames, filters, georeferencing
// on the water plane. Writes tracks (CSV, GeoJSON), velocities, pictures, summary.json, resection.json (or
// planar_pose.json with --intrinsics estimate) and options.json into --out.
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "apps/option_flags.h"
#include "apps/video_input_flags.h"
#include "velocimetry/ptv_stage.h"

namespace rivermetry {
namespace {

void SetupPtv(CLI::App* sub) {
  SetupVideoStageCommand<PtvStageOptions>(sub, [](const PtvStageInputs& in, const PtvStageOptions& o, const std::string& out) {
    const PtvStageResult r = RunPtvStage(in, o, out);
    std::cout << fmt::format("ptv: {} frames, {} tracks, {} kept; speed median {:.3f} m/s (p10 {:.3f}, p90 {:.3f}); "
                             "wrote {}\n",
                             r.report.frames.frames_delivered, r.report.tracks_total, r.report.tracks_kept,
                             r.report.speed_median_m_s, r.report.speed_p10_m_s, r.report.speed_p90_m_s, out);
  });
}

const bool kPtv = RegisterCommand({"ptv", "Particle tracking velocimetry on a river video (tracks, velocities)", SetupPtv});

}  // namespace
}  // namespace rivermetry
