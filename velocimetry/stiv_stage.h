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

// A section to lay search lines on (`rivermetry run`: the project's sections, each tried in turn).
struct StivSection {
  std::string name;
  std::string profile_csv;              // the sections stage's profile: the lines go on its wetted part (the
                                        // points whose bed lies below the water level); "" = use `line`
  std::vector<double> line;             // x0,y0,x1,y1 world metres: the section line (without a profile)
};

// RunStivStage with the search lines placed on each section in turn (the options' stations, line length and
// flow azimuth; the options must not give lines_csv / section_profile_csv / section_line themselves): a section
// whose lines leave the image or the water mask (the InputError of RunStiv, raised before any frame is read) is
// skipped with a warning, the others are measured (the video is read once per kept section) and written as one
// output (line ids renumbered 1..n across sections; summary.json `sections`: tried, used with their line ids,
// skipped with the reason). InputError naming every section tried and why when none lies in the view.
StivStageResult RunStivStageOnSections(const PtvStageInputs& inputs, const StivStageOptions& options,
                                       const std::vector<StivSection>& sections, const std::string& out_dir);

}  // namespace rivermetry
