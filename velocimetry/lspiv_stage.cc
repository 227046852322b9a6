#include "velocimetry/lspiv_stage.h"

namespace rivermetry {

void LspivStageOptions::Check() const {
  lspiv.Check();
  mask.Check();
  resection.Check();
}

LspivStageResult RunLspivStage(const PtvStageInputs& in, const LspivStageOptions& options, const std::string& out_dir) {
  LspivStageOptions effective = options;  // every option of the stage as it runs (options.json)
  effective.lspiv.frames.path = in.video;
  effective.lspiv.coregister = effective.lspiv.coregister || in.moving_camera;
  effective.Check();
  const ResolvedVideoInputs resolved =
      ResolveVideoInputs("lspiv", in, effective.lspiv.frames.first_frame, effective.mask, effective.resection);

  const LspivResult result = RunLspiv(resolved.inputs, effective.lspiv);
  WriteResolvedInputs(out_dir, resolved);
  WriteLspivOutputs(out_dir, OptionsToJson(effective), result, resolved.inputs.camera, resolved.inputs.cam_from_world,
                    resolved.crs, resolved.summary_extra);
  RequireVectors(result.report);

  LspivStageResult r;
  r.report = result.report;
  r.summary = result.report.ToJson();
  r.summary["extra"] = resolved.summary_extra;
  return r;
}

}  // namespace rivermetry
