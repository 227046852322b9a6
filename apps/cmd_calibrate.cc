// `rivermetry calibrate` — lens calibration from a chessboard video or a folder of photos.
//
//   rivermetry calibrate --video board.mkv --pattern 9x6 --square-size-m 0.025 --out calib/
//   rivermetry calibrate --video board.mkv --pattern 9x6 --square-size-m 0.025 --board-model deformable --out calib/
//   rivermetry calibrate --images photos/ --pattern 9x6 --square-size-m 0.03 --out calib/
//       --sensor-width-mm 6.17 --sensor-height-mm 4.55   (one command line)
//
// Writes camera.yaml (OpenCV), camera_colmap.txt, interior_orientation.yaml (with a sensor size),
// calibration_report.json, views.csv, coverage.png, distortion.png, board_flatness.png and options.json into --out.
#include <iostream>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "apps/option_flags.h"
#include "core/config.h"
#include "core/error.h"
#include "sfm/calibration.h"

namespace rivermetry {
namespace {

void SetupCalibrate(CLI::App* sub) {
  struct Args {
    std::string video, images, pattern, out;
    CalibrateStageOptions options;
    OptionTable table;
  };
  auto a = std::make_shared<Args>();
  auto* video = sub->add_option("--video", a->video, "chessboard video (frames are streamed)");
  auto* images = sub->add_option("--images", a->images, "folder of chessboard photos (.jpg/.png/.tif/.bmp)");
  video->excludes(images);
  sub->add_option("--pattern", a->pattern,
                  "inner corners COLSxROWS, e.g. 9x6 for a board of 10x7 squares (sets pattern_cols, pattern_rows)");
  sub->add_option("--out", a->out, "output directory")->required();
  DescribeOptions(a->table.Root(), a->options);
  OptionFlags flags(sub, a->table);
  sub->callback([a]() {
    const CalibrateStageResult r = RunCalibrateStage(a->video, a->images, a->pattern, a->options, a->out);
    const CalibrationReport& rep = r.report;
    const auto& files = r.files;
    const Camera& c = rep.camera;
    const CameraSigmas& s = rep.sigmas;
    std::cout << fmt::format(
        "calibrated from {} views ({} frames examined, board found in {}): RMS {:.3f} px\n"
        "  fx {:.2f} +- {:.2f}  fy {:.2f} +- {:.2f}  cx {:.2f} +- {:.2f}  cy {:.2f} +- {:.2f}\n"
        "  k1 {:.5f} +- {:.5f}  k2 {:.5f} +- {:.5f}  p1 {:.5f} +- {:.5f}  p2 {:.5f} +- {:.5f}  k3 {:.5f} +- {:.5f}\n",
        rep.views_used, rep.frames_examined, rep.boards_detected, rep.rms_px, c.fx, s.fx, c.fy, s.fy, c.cx, s.cx,
        c.cy, s.cy, c.k1, s.k1, c.k2, s.k2, c.p1, s.p1, c.p2, s.p2, c.k3, s.k3);
    if (rep.flatness.checked)
      std::cout << fmt::format("  board ({} model): RMS flat {:.3f} px, deformable {:.3f} px; estimated corners up "
                               "to {:.2f} mm off a plane\n",
                               BoardModelName(rep.board_model), rep.flatness.flat_rms_px,
                               rep.flatness.deformable_rms_px, 1000 * rep.flatness.max_deviation_m);
    for (const auto& f : files) std::cout << "wrote " << f << "\n";
  });
}

const bool kCalibrate = RegisterCommand(
    {"calibrate", "Lens calibration from a chessboard video or photos (OpenCV YAML, COLMAP, mm interior orientation)",
     SetupCalibrate});

}  // namespace
}  // namespace rivermetry
