// The STIV stage as `rivermetry stiv` and `rivermetry run` call it: the same inputs as the PTV stage
// (PtvStageInputs: video, camera, pose / GCPs, mask, water level; resolved by ResolveVideoInputs), the STIV
// options with the frame source, search mask, resection and co-registration options, one call that checks every
// input (including the search lines against the water mask) before any output, runs RunStiv and writes the
// outputs.
//
// Outputs in out_dir: those of WriteStivOutputs (velocities.csv in PTV's contract, stations.geojson,
// sti_<id>.png, lines.png, search_mask.png, summary.json, options.json) and resection.json when the pose came
// from GCPs.
#pragma once

#include <string>

#include "core/config.h"
#include "core/options.h"
#include "velocimetry/coregistration.h"
#include "velocimetry/frame_source.h"
#include "velocimetry/ptv_stage.h"
#include "velocimetry/resection.h"
#include "velocimetry/search_mask.h"
#include "velocimetry/stiv.h"

namespace rivermetry {

struct StivStageOptions {
  StivOptions stiv;
  FrameSourceOptions frames;    // path comes from the stage's video
  SearchMaskOptions mask;       // water_level_m comes from the stage's water level
  ResectionOptions resection;
  bool coregister = false;      // co-register every frame to the first one on stable ground (moving camera)
  CoregistrationOptions coregistration;
  void Check() const;
};
// StivOptions' fields at the top level, `frames.*`, `mask.*`, `resection.*`, `coregister`, `coregistration.*`
// (project file: the `stiv:` block).
void DescribeOptions(OptionGroup g, StivStageOptions& o);

struct StivStageResult {
  StivReport report;
  Json summary;                 // summary.json: the report, the water level, the pose and the mask used
};

// InputError for any missing or inconsistent input (no search line, a line outside the water mask, ...) before
// anything is written; ProcessingError when no line gave a velocity (after writing the outputs, for diagnosis).
StivStageResult RunStivStage(const PtvStageInputs& inputs, const StivStageOptions& options,
                             const std::string& out_dir);

}  // namespace rivermetry
