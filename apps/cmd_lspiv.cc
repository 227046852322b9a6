// `rivermetry lspiv` — large-scale particle image velocimetry on a river video whose surface carries texture
// (foam, boils, ripples) rather than countable particles: the frames orthorectified onto the water plane, FFT
// cross-correlation of interrogation windows (ensemble or per pair), validation, vectors in world coordinates.
// Same inputs as `rivermetry ptv`; writes velocities.csv (the discharge stage's input), velocity_grid.tif,
// vectors.geojson, ortho_first.tif, pictures, summary.json, resection.json and options.json into --out.
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "apps/option_flags.h"
#include "apps/video_input_flags.h"
#include "velocimetry/lspiv_stage.h"

namespace rivermetry {
namespace {

void SetupLspiv(CLI::App* sub) {
  SetupVideoStageCommand<LspivStageOptions>(sub, [](const PtvStageInputs& in, const LspivStageOptions& o, const std::string& out) {
    const LspivStageResult r = RunLspivStage(in, o, out);
    std::cout << fmt::format("lspiv: {} frames, step {}, {} of {} water windows kept; speed median {:.3f} m/s (p10 {:.3f}, "
                             "p90 {:.3f}); wrote {}\n",
                             r.report.frames_used, r.report.frame_step, r.report.vectors_kept, r.report.windows_water,
                             r.report.speed_median_m_s, r.report.speed_p10_m_s, r.report.speed_p90_m_s, out);
  });
}

const bool kLspiv =
    RegisterCommand({"lspiv", "LSPIV on a river video: surface texture correlated on the water plane", SetupLspiv});

}  // namespace
}  // namespace rivermetry
