// Space-time image velocimetry (STIV; Fujita, Watanabe & Tsubaki 2007; IVy's STIV): the surface speed along
// search lines laid on the water plane, from the orientation of the texture streaks in the space-time image
// (STI) of each line.
//
//   search lines (world, on the water plane) -> samples every `spacing` metres -> pixels through the camera
//   model (pose + Brown distortion; moving camera: the frame's homography or pose) -> per frame, bilinear
//   samples of the ORIGINAL frame (no ortho) -> STI per line (rows: frames at their true times, columns:
//   distance along the line) -> rows resampled to uniform time -> filtering (temporal mean per column and
//   spatial mean per row removed) -> texture orientation -> velocity along the line.
//
// A surface feature at s = s0 + u t draws a streak of slope ds/dt = u in the STI. In STI pixels (column =
// s / ds, row = t / dt) the slope is p = u dt / ds columns per row; the estimators measure p and u = p ds / dt.
//
// Orientation, both on a pyramid level chosen so that |p| lies near 1 (a streak at 45°): a first estimate on
// the coarsest level (columns averaged 2^k at a time: texture that moves many samples per frame is not
// aliased there), then the level where the streaks move about one sample per row (columns averaged for fast
// flow, rows averaged for slow flow), estimated again.
//   tensor  structure tensor of the Gaussian-smoothed STI summed over the image; the dominant gradient
//           direction is its principal eigenvector (total least squares, unbiased under isotropic noise);
//           coherence (λ1 - λ2) / (λ1 + λ2) in [0, 1] (1: straight parallel streaks, 0: isotropic noise).
//   fft     2-D DFT (OpenCV) of the Hann-windowed STI: the magnitude spectrum concentrates on the line through
//           the origin along the gradient direction; the angle maximising the spectrum's radial sum within a
//           band of wavenumbers (Fujita's 2D-FFT STIV), refined by a parabola; its spectral concentration
//           (peak over mean of the angular profile) is reported, the tensor's coherence is the quality gate.
//   xcorr   (default) the streaks' displacement per time lag, on the full-resolution STI high-passed along the
//           line (8 columns): the rows' cross-correlation at lags 1, 2, ... (FFT, normalised by the overlapping
//           energies), a slope search over the speed limits (no aliasing, no first guess), each lag's peak
//           refined (Gaussian fit), then d = p tau + c fitted over the lags whose peak stays above 0.2. Texture
//           that renews (patches fading in and out) biases the orientation estimators towards flat streaks (too
//           fast: the fading patch's outline is wider than it lasts) but not the peak positions; the offset c
//           takes up the pull of static residue (compression, fixed sampling) towards zero on the short lags.
//           Quality gate: the lag-one peak (min_correlation) and at least three lags.
//
// Band: each station is `band_lines` parallel lines spread over `band_width_m` across it, each with its own
// STI and orientation; the station's speed is the mean of the band lines that gave one (kept when at least
// half did). On texture that renews every 0.8 s, a 4 s clip leaves one 3 m line a scatter of a few percent
// (up to 10-15 % at single stations); five lines over 0.4 m brought the worst station of three texture
// draws from 5.5-10 % to 3.3-4.9 % (docs/velocimetry.md).
//
// The velocity vector is the signed speed along the line times the line's direction: STIV measures the
// component of the surface velocity along its line only (lines are laid along the flow: the section normal
// or a given azimuth).
//
// Rejected lines keep their row with a status other than `kept`: `saturated` (too many clipped samples),
// `no_texture` (grey-level std of the filtered STI below the limit: flat water), `low_coherence` (fft,
// tensor: no dominant streak orientation: noise, decorrelated texture), `low_correlation` (xcorr: rows one
// time step apart do not match, or the texture decorrelates within three), `speed_limits`, `unregistered` (moving camera:
// too few frames registered for the line).
#pragma once

#include <limits>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/config.h"
#include "core/options.h"
#include "velocimetry/coregistration.h"
#include "velocimetry/frame_source.h"
#include "velocimetry/ptv.h"

namespace rivermetry {

struct StivOptions {
  // ---- where the search lines are (first given of: lines_csv, section_profile_csv, section_line)
  std::string lines_csv;              // user lines, world metres: columns x0,y0,x1,y1 (optional column id)
  std::string section_profile_csv;    // a section profile CSV (core/profile.h): first and last point = section line
  std::string section_id;             // the section of section_profile_csv ("" = its only section)
  std::vector<double> section_line;   // x0,y0,x1,y1 world metres: the section line
  int stations = 10;                  // stations spread evenly on the section line, at (i + 0.5) / n of its length
  double station_spacing_m = 0;       // > 0: one station every this many metres instead (from spacing / 2)
  double flow_azimuth_deg = -1;       // direction of the lines at stations, degrees clockwise from north (< 0: the
                                      // section's normal)
  double line_length_m = 3.0;         // length of a line at a station (centred on it), m
  int band_lines = 5;                 // parallel lines per station (odd), spread across it: the station's velocity
                                      // is their mean (1: the line alone)
  double band_width_m = 0;            // distance between the outermost band lines, m (0: 0.15 x the line's length)
  double sample_spacing_m = 0;        // spacing of the samples along a line, m (0: the image's finest ground
                                      // sampling along that line)
  int max_samples = 600;              // samples per line at most (a longer line gets a coarser spacing)
  double min_inside_fraction = 0.95;  // a line needs this fraction of its samples in the image and the water mask
  double max_incidence_deg = 85;      // rays flatter than this to the water's normal count as outside
  // ---- the space-time images
  int max_sti_frames = 1500;          // frames per STI at most (the rest of the video is not read)
  int min_frames = 20;                // fewer usable frames: InputError
  bool remove_temporal_mean = true;   // subtract each column's mean over time (static glare, bed texture, shading)
  bool remove_row_mean = true;        // subtract each row's mean (exposure changes, flicker)
  // ---- orientation and quality
  std::string method = "xcorr";       // xcorr (lag cross-correlation of the rows), fft (2-D FFT spectrum) or tensor
                                      // (structure tensor)
  double smoothing_px = 1.5;          // Gaussian sigma on the STI before gradients, STI pixels
  double min_coherence = 0.5;         // fft, tensor: a line whose STI coherence is below this: low_coherence
  double min_correlation = 0.4;       // xcorr: lag-one correlation peak below this (or < 3 lags): low_correlation
  double min_texture_std = 2.0;       // grey-level std of the filtered STI below this: no_texture
  double max_saturated_fraction = 0.3;  // more samples at <= 2 or >= 253 grey: saturated
  double min_speed_m_s = 0.0;         // |speed| below this: speed_limits
  double max_speed_m_s = 10.0;        // |speed| above this: speed_limits
  double min_registered_fraction = 0.5;  // moving camera: frames with a homography/pose needed, fraction
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (velocimetry/options.cc).
void DescribeOptions(OptionGroup g, StivOptions& o);

// A search line on the water plane (world XY; Z = the water level).
struct StivLine {
  int id = 0;                         // 1-based; a user line's id column when it has one
  double station_m = std::numeric_limits<double>::quiet_NaN();  // distance along the section line (stations)
  Eigen::Vector2d start_in_world = Eigen::Vector2d::Zero();
  Eigen::Vector2d end_in_world = Eigen::Vector2d::Zero();
  Eigen::Vector2d Center() const { return 0.5 * (start_in_world + end_in_world); }
  Eigen::Vector2d Direction() const { return (end_in_world - start_in_world).normalized(); }
  double Length() const { return (end_in_world - start_in_world).norm(); }
};

// The lines the options ask for (reads lines_csv / section_profile_csv). InputError naming the file, line or
// option when none is given, a line is shorter than 0.1 m, or the section line is degenerate.
std::vector<StivLine> PlaceStivLines(const StivOptions& options);

// Orientation of an STI (CV_32F, rows = uniform time steps dt_s, cols = samples ds_m apart, already filtered).
struct StiOrientation {
  double slope_px = 0;                // columns per row at full resolution (p above)
  double speed_m_s = 0;               // signed, along the line (+: towards increasing column)
  double coherence = 0;               // tensor coherence at the level used
  double concentration = 0;           // fft: peak / mean of the angular spectrum profile (0 for tensor)
  double correlation = 0;             // xcorr: normalised correlation peak of rows one time step apart
  int lags = 0;                       // xcorr: time lags fitted
  double angle_deg = 0;               // streak angle in the full-resolution STI picture, from the time axis
  int column_factor = 1, row_factor = 1;  // pyramid level used (columns / rows averaged)
};
StiOrientation EstimateStiOrientation(const cv::Mat& sti, double dt_s, double ds_m, const StivOptions& options);

// Rows sampled at `times_s` (increasing) resampled onto t0 + i dt, dt = the median time step,
// i = 0 .. floor((t_last - t0) / dt); sets *dt_s. A row between two frames blends them linearly, after moving
// each along the streaks by `shift_px_per_s` (columns per second; 0: no motion compensation): with the right
// shift a missing frame is reconstructed exactly for a translating texture, where a plain blend of two frames
// several samples apart biases the slope.
cv::Mat ResampleStiToUniformTime(const cv::Mat& rows, const std::vector<double>& times_s, double* dt_s,
                                 double shift_px_per_s = 0);

// Subtracts the temporal mean per column and/or the mean per row (StivOptions' filtering), in place.
void FilterSti(cv::Mat* sti, const StivOptions& options);

struct StivLineResult {
  StivLine line;
  Eigen::Vector3d center_in_world = Eigen::Vector3d::Zero();  // the station point on the water
  double spacing_m = 0;               // sample spacing used
  int samples = 0;
  double inside_fraction = 0;         // of the samples in the image and the water mask (first frame)
  int frames_used = 0;                // STI rows from frames (before resampling)
  double dt_s = 0;                    // uniform time step of the STI
  double texture_std = 0;             // grey-level std of the filtered STI
  double saturated_fraction = 0;
  StiOrientation orientation;
  double along_m_s = 0;               // signed speed along the line direction (the band's mean)
  int band_lines = 1;                 // band lines laid (in the image and the water)
  int band_kept = 0;                  // band lines that gave a velocity
  double band_std_m_s = 0;            // standard deviation of their speeds along the line
  Eigen::Vector2d velocity_m_s = Eigen::Vector2d::Zero();  // east, north
  double speed_m_s = 0;
  double direction_deg = 0;           // azimuth of the velocity, degrees clockwise from north
  std::string status;                 // kept, or the reason (see above)
  std::vector<Eigen::Vector2d> pixels;  // the samples' pixels in the first frame (pictures)
  cv::Mat sti;                        // uniform-time, filtered STI (CV_32F)
};

struct StivReport {
  FrameSourceReport frames;
  CoregistrationSummary coregistration;
  int lines = 0, kept = 0;
  std::map<std::string, int> status_counts;
  double seconds_total = 0, seconds_sampling = 0, seconds_coregistration = 0, seconds_orientation = 0;
  double frames_per_second = 0;
  Json ToJson() const;
};

struct StivResult {
  std::vector<StivLineResult> lines;
  StivReport report;
  cv::Mat first_frame;                // colour
  cv::Mat search_mask;
};

// Runs STIV on a video: `frames` is the frame source (path set), `coregister` co-registers every frame to the
// first one on stable ground (moving camera). InputError for a line outside the image or the water mask
// (naming it, its end points and the fraction inside), an unreadable video, too few frames. Lines whose texture
// gives no velocity are returned with their status; RequireStivVelocities turns "none kept" into an error.
StivResult RunStiv(const PtvInputs& inputs, const std::vector<StivLine>& lines, const StivOptions& options,
                   const FrameSourceOptions& frames, bool coregister, const CoregistrationOptions& coregistration);

// ProcessingError naming the status counts when no line gave a velocity.
void RequireStivVelocities(const StivReport& report);

// Writes velocities.csv (PTV's leading columns track_id = line id, X, Y, Z, vx_m_s, vy_m_s, speed_m_s,
// direction_deg, then STIV's, then status), stations.geojson (Points with the line as properties),
// sti_<id>.png (the STI with the fitted streak orientation drawn), lines.png (the lines over the first frame),
// search_mask.png, summary.json (report + `extra`) and options.json (`effective_options`).
void WriteStivOutputs(const std::string& dir, const Json& effective_options, const StivResult& result,
                      const std::string& crs, const Json& extra);

}  // namespace rivermetry
