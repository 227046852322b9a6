// Lens calibration (interior orientation) from a chessboard filmed or photographed by the camera.
//
// Pipeline (Zhang's planar calibration as implemented by OpenCV, with rivermetry's own view selection and
// checks around it):
//   1. Frames are streamed (video: every `frame_step`-th frame through cv::VideoCapture, never all in memory;
//      photos: every image of a folder). The chessboard's inner corners are detected
//      (cv::findChessboardCorners on a copy scaled to at most `detect_max_side_px`, then cv::cornerSubPix on
//      the full-resolution frame with a window adapted to the square size in pixels).
//   2. Near-duplicate views (mean corner motion below `duplicate_motion_px` against an already kept view)
//      are merged, keeping the sharper one; sharpness is the variance of the Laplacian inside the board's
//      bounding box, and views below `min_relative_sharpness` x the median are dropped as blurred.
//   3. A greedy selection picks at most `max_views` views maximising (a) the number of cells of a coverage
//      grid over the image touched by corners and (b) the diversity of board orientations (angle between
//      board normals from a rough initial pose), so that the image corners and varied tilts are present.
//   4. cv::calibrateCamera with the chosen distortion terms; views whose reprojection RMS exceeds
//      `outlier_view_factor` x the median are dropped and the calibration is repeated (at most
//      `max_outlier_rounds` times). Standard deviations come from OpenCV's covariance estimate.
//      With `board_model` kDeformable the board's 3-D shape is estimated together with the camera
//      (cv::calibrateCameraRO, Strobl & Hirzinger 2011): boards printed on paper are rarely flat, and a flat
//      model turns their bend into a biased principal point and tangential distortion. With the flat model the
//      deformable fit is still run on the final views as a check (`flatness`), and a clearly better fit is
//      reported as a warning.
//   5. Checks: enough views, spread of the board normals (all boards parallel makes the focal length
//      unobservable) and conditioning (relative focal-length uncertainty). Failures are InputError naming
//      the problem and how many views were usable.
//
// Pixel convention: rivermetry's (centre of the top-left pixel = (0, 0)), which is OpenCV's.
#pragma once

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/options.h"

namespace cv {
class Mat;
}

namespace rivermetry {

// Which distortion terms are estimated (the others are fixed at zero).
enum class DistortionTerms { kK1K2, kK1K2P1P2, kK1K2P1P2K3 };
std::string DistortionTermsName(DistortionTerms terms);  // "k1k2", "k1k2p1p2", "k1k2p1p2k3"
// Parses the names above; throws InputError naming the value otherwise.
DistortionTerms ParseDistortionTerms(const std::string& name);

// The chessboard's geometry: exactly planar, or a rigid but non-planar shape estimated with the camera (the
// first corner, the last corner of the first row and the last corner keep their nominal positions, which fixes
// the scale). The deformable model needs a pattern whose colouring is not symmetric under a half turn
// (pattern_cols + pattern_rows odd, e.g. 9x6), so that corner 0 is the same physical corner in every view.
enum class BoardModel { kFlat, kDeformable };
std::string BoardModelName(BoardModel model);  // "flat", "deformable"
BoardModel ParseBoardModel(const std::string& name);

struct CalibrationOptions {
  int pattern_cols = 9;          // inner corners along the board's long side (a 10x7-square board: 9x6)
  int pattern_rows = 6;          // inner corners along the other side
  double square_size_m = 0.025;  // chessboard square size; scales the poses only, not the intrinsics
  DistortionTerms distortion = DistortionTerms::kK1K2P1P2K3;  // estimated distortion terms
  BoardModel board_model = BoardModel::kFlat;  // kDeformable: estimate the board's shape with the camera
  bool check_flatness = true;   // flat model: also fit the deformable board on the final views (report + warning)
  double flatness_warning_ratio = 1.25;  // warn when the flat RMS exceeds the deformable RMS by this factor
  int frame_step = 5;                 // video: examine every n-th frame (1 = all)
  int max_examined_frames = 0;        // stop after examining this many frames (0 = no limit)
  int detect_max_side_px = 1280;      // detection runs on a copy whose long side is at most this (0 = full size)
  double min_relative_sharpness = 0.4;  // views with board sharpness below this x the median are "blurred"
  double max_tilt_deg = 60.0;         // views whose board is tilted more than this from the image plane are
                                      // dropped ("too oblique": foreshortened corners localise poorly)
  double duplicate_motion_px = 12.0;  // mean corner motion below this against a kept view: near-duplicate
  int coverage_grid_cols = 16;        // coverage grid over the image used by the view selection and report
  int coverage_grid_rows = 9;
  int max_views = 36;                 // cap on views used in the calibration (speed; more adds little)
  int min_views = 8;                  // fewer usable views is an error
  double keep_fraction = 0.5;         // refinement: best-fitting fraction of candidates kept for the final selection
  double outlier_view_factor = 3.0;   // drop views with RMS above this x the median RMS, then recalibrate
  double outlier_view_min_px = 0.25;  // ... but never drop views whose RMS is below this
  int max_outlier_rounds = 2;         // rounds of outlier-view removal
  double min_normal_spread_deg = 8.0;     // largest angle between two board normals must reach this
  double max_relative_focal_sigma = 0.02; // sigma(fx)/fx above this: poorly conditioned (degenerate) set
  void Check() const;
};
// Its fields for the CLI and options.json (sfm/options.cc).
void DescribeOptions(OptionGroup g, CalibrationOptions& o);

// One chessboard view: detected corners and, after calibration, its pose and error.
struct CalibrationView {
  std::string source;          // image file name, or "frame <index>" for a video
  int frame_index = -1;        // index in the video or in the sorted image list
  double time_s = std::numeric_limits<double>::quiet_NaN();  // video timestamp (CAP_PROP_POS_MSEC), NaN for photos
  std::vector<Eigen::Vector2d> corners_px;  // pattern_rows x pattern_cols inner corners, row-major, sub-pixel
  double sharpness = 0;        // variance of the Laplacian inside the board's bounding box
  // Video: mean corner motion against the previous examined frame, in px per examined frame (NaN if unknown);
  // fast motion means motion blur and rolling-shutter skew.
  double motion_px = std::numeric_limits<double>::quiet_NaN();
  bool used = false;           // used in the final calibration
  std::string status;          // "used", "blurred", "not selected", "outlier (rms ...)"
  double rms_px = std::numeric_limits<double>::quiet_NaN();  // per-view reprojection RMS (used views)
  double tilt_deg = std::numeric_limits<double>::quiet_NaN();  // angle between board normal and optical axis
  double distance_m = std::numeric_limits<double>::quiet_NaN(); // camera-to-board-origin distance
};

// One standard deviation of each estimated parameter (0 for parameters held fixed).
struct CameraSigmas {
  double fx = 0, fy = 0, cx = 0, cy = 0, k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
};

// How flat the board is, from the deformable fit on the final views (flat model with check_flatness, or the
// deformable model itself).
struct BoardFlatness {
  bool checked = false;
  double flat_rms_px = std::numeric_limits<double>::quiet_NaN();        // RMS with an exactly planar board
  double deformable_rms_px = std::numeric_limits<double>::quiet_NaN();  // RMS with the board's shape estimated
  double max_deviation_m = std::numeric_limits<double>::quiet_NaN();    // largest distance of an estimated
                                                                        // corner from their best-fit plane
  Camera flat_camera;        // the camera of each fit, for comparison
  Camera deformable_camera;
  std::vector<Eigen::Vector3d> board_points_m;  // estimated corners (board frame, row-major), deformable fit
  bool warned = false;       // flat model and flat_rms_px > flatness_warning_ratio x deformable_rms_px
};

struct CalibrationReport {
  Camera camera;                    // the calibrated camera
  CameraSigmas sigmas;              // standard deviations from OpenCV's covariance estimate
  DistortionTerms distortion = DistortionTerms::kK1K2P1P2K3;
  BoardModel board_model = BoardModel::kFlat;
  BoardFlatness flatness;
  double rms_px = 0;                // overall reprojection RMS over the used views' corners
  int frames_examined = 0;          // frames / images looked at
  int frames_unreadable = 0;        // images that could not be decoded (photos) or failed reads (video)
  int boards_detected = 0;          // frames in which the pattern was found (before duplicate removal)
  int duplicates_merged = 0;        // near-duplicate detections merged
  int views_blurred = 0;            // rejected as blurred
  int views_poor_fit = 0;           // rejected by the consistency refinement (keep_fraction)
  int views_oblique = 0;            // rejected as too oblique (max_tilt_deg)
  int views_outliers = 0;           // rejected after calibration for high per-view error
  int views_used = 0;
  double normal_spread_deg = 0;     // largest angle between two used board normals
  double coverage_fraction = 0;     // fraction of coverage-grid cells touched by used corners
  std::vector<CalibrationView> views;  // every kept detection (used or not), in frame order
  // A camera without k3 (COLMAP's OPENCV model cannot hold k3), calibrated on the same views when the
  // main model estimates k3; equal to `camera` otherwise.
  Camera colmap_camera;
  double colmap_camera_rms_px = 0;
  int image_width = 0, image_height = 0;
  double seconds = 0;               // wall-clock time
  CalibrationOptions options;       // the options used (pattern, grid, ...)
};

// Supplies frames in order: returns false at the end. `gray` receives an 8-bit single-channel image,
// `source` a name for messages, `time_s` the timestamp (NaN if none). An empty `gray` with true
// returned means an unreadable frame (counted and skipped).
using CalibrationFrameSource = std::function<bool(cv::Mat* gray, std::string* source, double* time_s)>;

// Detects the chessboard in one 8-bit grey image; true with `view->corners_px` and `view->sharpness` set.
bool DetectChessboard(const cv::Mat& gray, const CalibrationOptions& options, CalibrationView* view);

// Full calibration from a frame source (detection, selection, calibration, checks).
// `input_name` names the input in errors. Throws InputError for unusable input (see the top of the file).
CalibrationReport CalibrateFromFrames(const CalibrationFrameSource& source, const std::string& input_name,
                                      const CalibrationOptions& options);
// Streams a video (every options.frame_step-th frame).
CalibrationReport CalibrateFromVideo(const std::string& video_path, const CalibrationOptions& options);
// Every .jpg/.jpeg/.png/.tif/.tiff/.bmp in `image_dir`, sorted by name; all must have the same size.
CalibrationReport CalibrateFromImageDir(const std::string& image_dir, const CalibrationOptions& options);

// Selection + calibration + checks from already detected views (used by the functions above; tests feed
// synthetic corners directly). `frames_examined` etc. of the result are taken from `counts_in`.
CalibrationReport CalibrateFromDetections(std::vector<CalibrationView> detections, int image_width,
                                          int image_height, const CalibrationOptions& options,
                                          const std::string& input_name,
                                          const CalibrationReport& counts_in = CalibrationReport());

struct CalibrationOutputOptions {
  double sensor_width_mm = 0;   // > 0 together with sensor_height_mm: also write interior_orientation.yaml
  double sensor_height_mm = 0;
  double r0_mm = 0;             // balanced-radial zero crossing for the interior orientation (0: unbalanced)
  void Check() const;
};
// Its fields for the CLI and options.json (sfm/options.cc).
void DescribeOptions(OptionGroup g, CalibrationOutputOptions& o);

// `rivermetry calibrate`'s options: the calibration's and the outputs' (`output.*`).
struct CalibrateStageOptions {
  CalibrationOptions calibration;
  CalibrationOutputOptions output;
};
void DescribeOptions(OptionGroup g, CalibrateStageOptions& o);

// Writes into `out_dir` (all atomically):
//   camera.yaml                OpenCV camera YAML (core ReadOpenCvCameraYaml / ReadCameraFile)
//   camera_colmap.txt          COLMAP cameras.txt with one line (report.colmap_camera)
//   interior_orientation.yaml  photogrammetric interior orientation in mm (only with a sensor size)
//   calibration_report.json    parameters, sigmas, RMS, counts and every view with its status and error
//   views.csv                  per-view table (source, time, used, status, rms_px, tilt_deg, distance_m)
//   coverage.png               detected corners over the image (used views coloured, others grey) and grid
//   distortion.png             distortion field: arrows from distorted to undistorted positions on a grid
//   board_flatness.png         the estimated board's corners off their best-fit plane (when flatness was checked)
// Returns the written paths.
std::vector<std::string> WriteCalibrationOutputs(const CalibrationReport& report, const std::string& out_dir,
                                                 const CalibrationOutputOptions& options = {});

// The calibrate stage as `rivermetry calibrate` and the Python module call it: exactly one of `video` (streamed)
// or `images` (a folder of photos); `pattern` "COLSxROWS" (inner corners) sets pattern_cols/rows when given.
// Writes WriteCalibrationOutputs' files and options.json (with the inputs) into out_dir.
struct CalibrateStageResult {
  CalibrationReport report;
  std::vector<std::string> files;  // written paths
};
CalibrateStageResult RunCalibrateStage(const std::string& video, const std::string& images, const std::string& pattern,
                                       CalibrateStageOptions options, const std::string& out_dir);

}  // namespace rivermetry
