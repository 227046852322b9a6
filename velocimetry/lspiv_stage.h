// The LSPIV stage as `rivermetry lspiv` and `rivermetry run` call it: the same inputs as the PTV stage
// (velocimetry/ptv_stage.h: video, camera, water level, pose or GCPs, mask), resolved by the same
// ResolveVideoInputs, then RunLspiv and its outputs.
//
// Outputs in out_dir: those of WriteLspivOutputs (velocities.csv in the velocimetry contract, velocity_grid.tif,
// vectors.geojson, ortho_first.tif/.png, vectors_frame.png, summary.json), options.json with every option of
// the stage; resection.json when the pose came from GCPs.
#pragma once

#include <string>

#include "core/config.h"
#include "core/options.h"
#include "velocimetry/lspiv.h"
#include "velocimetry/ptv_stage.h"

namespace rivermetry {

struct LspivStageOptions {
  LspivOptions lspiv;
  SearchMaskOptions mask;       // water_level_m comes from the stage's water level
  ResectionOptions resection;
  void Check() const;
};
// LspivOptions' fields at the top level, `mask.*` and `resection.*` below (project file: the `lspiv:` block).
void DescribeOptions(OptionGroup g, LspivStageOptions& o);

struct LspivStageResult {
  LspivReport report;
  Json summary;
};

// InputError for any missing or inconsistent input before anything is computed or written; ProcessingError
// when no vector passed the validation (after writing the outputs, for diagnosis).
LspivStageResult RunLspivStage(const PtvStageInputs& inputs, const LspivStageOptions& options,
                               const std::string& out_dir);

}  // namespace rivermetry
