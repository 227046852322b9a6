// The input flags every video stage (`rivermetry ptv`, `stiv`, `lspiv`) shares: the video, the output folder,
// the camera, the pose or GCPs, the water level, the search mask and the CRS (velocimetry/ptv_stage.h's
// PtvStageInputs). The stage's own options come from its registration (apps/option_flags.h).
#pragma once

#include <string>

#include "velocimetry/ptv_stage.h"

namespace CLI {
class App;
}  // namespace CLI

namespace rivermetry {

// Adds the flags to `sub`; they write into `in` and `out`, which must outlive the parse.
void AddVideoInputFlags(CLI::App* sub, PtvStageInputs* in, std::string* out);

}  // namespace rivermetry
