// The input flags every video subcommand (ptv, lspiv, stiv) takes: video, camera, pose or GCPs, water level,
// mask, CRS — bound to one PtvStageInputs (velocimetry/ptv_stage.h), so the three commands stay one command line.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "apps/option_flags.h"
#include "core/options.h"
#include "velocimetry/ptv_stage.h"

namespace rivermetry {

// One input of the video stages: its flag (without dashes), help, and the field of PtvStageInputs it sets (a path
// or other string, or a number). The one list both the subcommands' flags and the Python functions' input
// keywords come from (python/src/stages.cc).
struct VideoInputSpec {
  std::string flag;
  std::string help;
  std::string PtvStageInputs::*text = nullptr;  // exactly one of text / number
  double PtvStageInputs::*number = nullptr;
  bool required = false;
};
const std::vector<VideoInputSpec>& VideoInputSpecs();

// Adds --video (required), --out (required) and the flags of VideoInputSpecs().
void AddVideoInputFlags(CLI::App* sub, PtvStageInputs* inputs, std::string* out_dir);

// A video subcommand: the input flags, the flags of `StageOptions`' registration, and a callback that runs
// `run(inputs, options, out_dir)` (the stage call and its one-line summary on stdout).
template <typename StageOptions>
void SetupVideoStageCommand(
    CLI::App* sub,
    std::function<void(const PtvStageInputs&, const StageOptions&, const std::string&)> run) {
  struct Args {
    PtvStageInputs in;
    StageOptions options;
    OptionTable table;
    std::string out;
  };
  auto a = std::make_shared<Args>();
  AddVideoInputFlags(sub, &a->in, &a->out);
  DescribeOptions(a->table.Root(), a->options);
  OptionFlags flags(sub, a->table);
  sub->callback([a, run]() { run(a->in, a->options, a->out); });
}

}  // namespace rivermetry
