#include "velocimetry/stiv_stage.h"

namespace rivermetry {

void StivStageOptions::Check() const {
  stiv.Check();
  frames.Check();
  mask.Check();
  resection.Check();
  coregistration.Check();
}

StivStageResult RunStivStage(const PtvStageInputs& in, const StivStageOptions& options, const std::string& out_dir) {
  StivStageOptions effective = options;  // every option of the stage as it runs (options.json)
  effective.frames.path = in.video;
  effective.coregister = effective.coregister || in.moving_camera;
  effective.Check();
  const std::vector<StivLine> lines = PlaceStivLines(effective.stiv);
  const ResolvedVideoInputs resolved =
      ResolveVideoInputs("stiv", in, effective.frames.first_frame, effective.mask, effective.resection);

  const StivResult result = RunStiv(resolved.inputs, lines, effective.stiv, effective.frames, effective.coregister,
                                    effective.coregistration);
  WriteResolvedInputs(out_dir, resolved);
  WriteStivOutputs(out_dir, OptionsToJson(effective), result, resolved.crs, resolved.summary_extra);
  RequireStivVelocities(result.report);

  StivStageResult r;
  r.report = result.report;
  r.summary = result.report.ToJson();
  r.summary["extra"] = resolved.summary_extra;
  return r;
}

}  // namespace rivermetry
