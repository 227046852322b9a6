// Large-scale particle image velocimetry (LSPIV) on frames orthorectified onto the water plane: for rivers
// whose surface carries texture (foam, boils, ripples) but no countable particles.
//
//   frames (FrameSource) -> [co-registration to the first frame | per-frame poses] -> ortho frames (Orthorectifier)
//   -> [temporal median background removed: fixed camera] -> interrogation windows -> FFT cross-correlation
//   (OpenCV dft) -> sub-pixel Gaussian peak -> validation -> vectors in world coordinates.
//
// Correlation: an interrogation area (IA, `window_px` cells, mean removed, normalised, cells outside the water
// zeroed) of frame k against a search area (SA, IA + 2 margins) of frame k + step, both zero-padded to one DFT
// size; the peak of the correlation plane is the displacement. Two passes (window shift, Scarano & Riethmuller):
// pass 1 on a subset of the pairs at step 1 with a wide search margin gives a predictor per window (validated,
// outliers replaced by the median of their neighbours); `frame_step` 0 then picks the step that moves the
// texture by about `target_displacement_px`; pass 2 (the pairs at that step starting every `pair_stride`
// frames) shifts the search area by the predicted displacement (window offset) and searches `refine_margin_px`
// around it. Each frame's window spectra are computed once per pass (velocimetry/lspiv.cc, CorrelatePairs).
// `ensemble`: the cross-spectra of all pairs are summed and transformed back once per window (ensemble
// correlation, Meinhart et al. 2000: weak texture, short renewal); `pairs`: one vector per window and pair,
// validated, then the per-window median over the pairs (time averaging).
// Validation: peak ratio (primary / secondary peak), the normalised median test (Westerweel & Scarano 2005,
// 3x3 neighbours), speed limits, direction limits relative to the main flow (the median direction, or given).
// Times: pairs use the true timestamps; pairs whose interval differs from the median by more than 2 % (a
// dropped or duplicated frame) are left out of the ensemble and counted.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/config.h"
#include "core/options.h"
#include "velocimetry/coregistration.h"
#include "velocimetry/frame_source.h"
#include "velocimetry/ortho.h"
#include "velocimetry/ptv.h"

namespace rivermetry {

struct LspivOptions {
  FrameSourceOptions frames;
  OrthoOptions ortho;
  int window_px = 32;                   // interrogation area (ortho cells)
  double overlap = 0.5;                 // of neighbouring windows (0 .. 0.9)
  int search_margin_px = 16;            // pass 1: the search area extends the window by this on each side
  int refine_margin_px = 4;             // pass 2: the search area extends the shifted window by this on each side
  int frame_step = 0;                   // frames between the two images of a pair; 0: automatic (target displacement)
  double target_displacement_px = 6;    // frame_step 0: the step moving the median texture by about this
  int max_frame_step = 12;              // frame_step 0: at most this
  // Ensemble with frame_step 0: a window predicted slower than the median gets its own longer step (up to
  // max_frame_step and half the clip), moving its texture by about target_displacement_px too (slow water
  // measured at a 2-3 cell displacement came out 10-35 % low on H.264 video); velocities use each window's own
  // pair interval. A window without a peak at its longer step stays without a vector: measured at the common
  // step instead, it came back with the bias (p90 15 % instead of 8.4 % on the texture-only river).
  bool per_window_step = true;
  int predictor_pairs = 20;             // pass 1 uses this many pairs spread over the clip
  // Pass 2 uses every pair_stride-th pair at the frame step (pairs starting at frames 0, s, 2s, ...); 0: the
  // frame step, so that each frame is the second of one pair and the first of the next.
  int pair_stride = 0;
  std::string mode = "ensemble";        // ensemble (correlation planes summed over the pairs) or pairs (median of per-pair vectors)
  double min_valid_fraction = 0.7;      // of a window's cells that must be water
  // Background: the per-cell temporal median of `background_frames` ortho frames spread over the clip is
  // subtracted (static bed texture, banks, reflections). "auto" / "on": on for every camera (co-registered
  // and posed frames are on the ortho grid too, the static scene in place); "off".
  std::string background = "auto";
  int background_frames = 50;
  // Intensity threshold (grey levels, 0: off): after the background is removed, cells below it are set to 0,
  // keeping only bright features. For sparse floating particles (seeded tracers, leaves): there the residue of
  // the background and of the video encoder, alike in consecutive frames, outweighs the particles and pulls
  // the correlation to zero displacement (the virtual river's particle video: the step-1 predictor 0.10 cells
  // per frame instead of 2.7, 65 of 7,044 windows kept; with 6: 2.7 cells, 1,946 kept). Texture-only water
  // needs it off: its signal is that low-amplitude texture.
  double intensity_threshold = 0;
  // Validation.
  double min_peak_ratio = 1.3;          // primary / secondary correlation peak
  double min_correlation = 0.05;        // normalised correlation at the peak (ensemble: mean over the pairs)
  double median_test_threshold = 2.0;   // normalised median test residual above this rejects a vector
  double median_test_epsilon_px = 0.1;  // its noise level
  double min_speed_m_s = 0.02;          // slower vectors are rejected (zero displacement: static texture left)
  double max_speed_m_s = 10;
  double main_direction_deg = -1;       // flow direction (azimuth, deg clockwise from north); < 0: the median direction
  double max_direction_deviation_deg = 60;  // from the main flow direction
  bool coregister = false;              // co-register every frame to the first one (moving camera)
  CoregistrationOptions coregistration;
  double min_registered_fraction = 0.5; // fewer registered frames: ProcessingError
  double max_memory_mb = 4096;          // ortho frames are kept in memory: a longer clip stops here (warned, counted)
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (velocimetry/options.cc).
void DescribeOptions(OptionGroup g, LspivOptions& o);

struct LspivVector {
  int id = 0;
  int col = 0, row = 0;                 // window index in the vector grid
  Eigen::Vector3d position_in_world = Eigen::Vector3d::Zero();  // window centre on the water plane
  Eigen::Vector2d displacement_px = Eigen::Vector2d::Zero();    // ortho cells per pair (x east, y south)
  Eigen::Vector2d velocity_m_s = Eigen::Vector2d::Zero();       // east, north
  double speed_m_s = 0, direction_deg = 0;
  double peak_ratio = 0, correlation = 0;
  int pairs = 0;                        // pairs that contributed
  double valid_fraction = 0;            // water cells in the window
  std::string status = "kept";          // or the first test that rejected it
};

struct LspivReport {
  FrameSourceReport frames;
  OrthoReport ortho;
  CoregistrationSummary coregistration;
  int64_t frames_used = 0, frames_unregistered = 0, frames_dropped_memory = 0;
  int frame_step = 0;
  int frame_step_max = 0;               // longest per-window step used (per_window_step)
  int windows_longer_step = 0;          // windows measured at a step longer than frame_step
  int64_t pairs_total = 0, pairs_used = 0, pairs_irregular_interval = 0;
  double pair_interval_s = 0;           // median time between the two images of a pair
  bool background_removed = false;
  int windows = 0, windows_water = 0, vectors_kept = 0;  // all windows; those over the water; kept
  std::map<std::string, int64_t> rejected_by;
  double predictor_median_px = 0;       // pass 1 median displacement per frame
  double displacement_median_px = 0;    // pass 2 median displacement per pair (kept vectors)
  double texture_contrast = 0;          // median over the water of the per-cell temporal std (grey levels)
  int64_t cells_saturated = 0;          // water cells at 0 or 255 in more than half of the frames
  double main_direction_deg = 0;
  double speed_median_m_s = 0, speed_p10_m_s = 0, speed_p90_m_s = 0;
  double seconds_total = 0, seconds_frames = 0, seconds_ortho = 0, seconds_background = 0;
  double seconds_correlation = 0, seconds_predictor = 0;  // both passes; of which pass 1
  double frames_per_second = 0;
  int64_t peak_memory_frames_mb = 0;
  std::vector<std::string> warnings;
  Json ToJson() const;
};

struct LspivResult {
  std::vector<LspivVector> vectors;     // every window (kept and rejected), row-major over the vector grid
  int grid_cols = 0, grid_rows = 0;     // vector grid
  double grid_step_px = 0;              // window centre spacing (ortho cells)
  LspivReport report;
  cv::Mat first_frame;                  // colour
  cv::Mat first_ortho;                  // 8-bit grey, the first frame on the water plane
  cv::Mat background;                   // 8-bit ortho background (empty when off)
  cv::Mat valid;                        // ortho water cells
  OrthoGrid grid;
};

// Runs LSPIV on a video. `inputs` as for RunPtv (camera, first-frame pose, per-frame poses, water plane,
// search mask). InputError for bad inputs (windows larger than the ortho, an ortho above memory, ...),
// ProcessingError when co-registration fails on most frames or no texture moves (flat, saturated water).
// A result without a kept vector is returned as it is; RequireVectors turns it into a ProcessingError.
LspivResult RunLspiv(const PtvInputs& inputs, const LspivOptions& options);

// ProcessingError naming the per-test counts when no vector was kept.
void RequireVectors(const LspivReport& report);

// One window's correlation as the chain does it (exposed for tests): the displacement (x, y) in cells of the
// texture of the interrogation area `a` (W x W, CV_32F) within the search area `b` centred on it (S x S, S = W +
// 2 margin), by FFT correlation with a Gaussian sub-pixel fit; peak ratio and normalised correlation out.
Eigen::Vector2d CorrelateWindows(const cv::Mat& a, const cv::Mat& b, double* peak_ratio, double* correlation);

// Writes velocities.csv (the velocimetry contract: track_id (the window),X,Y,Z,vx_m_s,vy_m_s,speed_m_s,direction_deg, LSPIV
// columns, status), velocity_grid.tif (bands vx_m_s, vy_m_s, speed_m_s, peak_ratio; nodata where rejected),
// vectors.geojson (points with their velocity, `crs` e.g. "EPSG:32633"), ortho_first.tif (+ .png with the
// vectors), vectors_frame.png (the vectors over the first frame), summary.json (report + `extra`) and
// options.json (`effective_options`).
void WriteLspivOutputs(const std::string& dir, const Json& effective_options, const LspivResult& result,
                       const Camera& camera, const Rigid3d& cam_from_world, const std::string& crs, const Json& extra);

}  // namespace rivermetry
