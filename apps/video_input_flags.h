// The input flags every video subcommand (ptv, lspiv, stiv) takes: video, camera, pose or GCPs, water level,
// mask, CRS — bound to one PtvStageInputs (velocimetry/ptv_stage.h), so the three commands stay one command line.
#pragma once

#include <string>

namespace CLI {
class App;
}

namespace rivermetry {

struct PtvStageInputs;

// Adds --video (required), --out (required) and the camera, pose, water-level, mask and CRS flags.
void AddVideoInputFlags(CLI::App* sub, PtvStageInputs* inputs, std::string* out_dir);

}  // namespace rivermetry
