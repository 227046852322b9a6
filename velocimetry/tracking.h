// Particle detection and tracking in the original (distorted) frames, and the paper's image-space track
// filters.
//
// Detection (every `detect_every_n_frames` frames, in the search mask's bounding box): Shi-Tomasi corners
// (cv::goodFeaturesToTrack) inside the mask, per grid cell; features darker than `min_brightness` are dropped, and
// features with more than `cluster_max_neighbours` other features within `cluster_radius_px` are dropped
// as sun glare.
//
// Tracking (each feature for at most `track_length_frames` frames): NCC of a template around the particle
// in the previous frame (sampled at its sub-pixel position) searched in the current frame within
// +-search_margin_px around the predicted position (previous position + the particle's last displacement
// when `predict` is on + a constant `search_offset_px`), sub-pixel peak refinement, a low-variance template
// check, a minimum score and a forward-backward check (the found patch searched back in the previous
// frame must land within `forward_backward_max_px` of the start). Pyramidal Lucas-Kanade is the
// alternative tracker (with the same forward-backward check).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "velocimetry/ncc.h"
#include "core/options.h"

namespace rivermetry {

struct DetectionOptions {
  int detect_every_n_frames = 15;   // new features every N-th frame (paper: 15)
  int max_features = 800;           // per detection
  double quality_level = 0.01;      // Shi-Tomasi: relative corner quality
  double min_distance_px = 7;       // between detected features
  int block_size_px = 5;            // Shi-Tomasi neighbourhood
  int grid_cells = 6;               // detection per cell of a grid x grid division of the mask's bounding box
                                    // (quality relative to each cell's best corner, max_features / cells each),
                                    // so strong bank texture does not take all features; 1 = whole box
  double grid_global_quality = 0.02;  // a cell's corners must also reach this fraction of the best corner of
                                      // the whole box (empty cells of weak texture stay empty)
  int min_brightness = 0;           // features darker than this grey value are dropped (0: off)
  double cluster_radius_px = 15;    // glare test radius
  int cluster_max_neighbours = 12;  // more neighbours than this within the radius: glare, dropped (-1: off)
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (velocimetry/options.cc).
void DescribeOptions(OptionGroup g, DetectionOptions& o);

struct TrackerOptions {
  std::string method = "ncc";       // ncc (paper) or lk (pyramidal Lucas-Kanade)
  int track_length_frames = 20;     // frames a feature is followed for (paper: 20)
  int template_size_px = 11;        // NCC template side, odd (paper: ~10 px)
  int search_margin_px = 7;         // search +-margin around the predicted position (a 15 px search area,
                                    // the paper's ~15 px)
  int predicted_margin_px = 3;      // search margin once a track has a displacement to predict from (with
                                    // `predict`): particles do not accelerate by pixels per frame
                                    // (RunPtv uses the full margin for moving cameras)
  Eigen::Vector2d search_offset_px = Eigen::Vector2d::Zero();  // constant offset of the search centre
  bool predict = true;              // centre the search on the last displacement (constant velocity)
  std::string template_update = "first";  // first: every frame is matched against the template cut at the
                                    // detection (no drift accumulates; measured here: ~1 px drift over 20
                                    // frames on small particles with frame-to-frame templates);
                                    // previous: a new template from the previous frame each step (paper)
  std::string subpixel = "parabola";  // parabola, gaussian, centroid
  double min_score = 0.7;           // NCC peak below this ends the track
  double min_template_std = 4.0;    // grey-value std below this: template too uniform, track ends
  bool forward_backward = true;     // forward-backward consistency check
  double forward_backward_max_px = 0.5;
  int lk_window_px = 15;            // LK window
  int lk_levels = 2;                // LK pyramid levels
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (velocimetry/options.cc).
void DescribeOptions(OptionGroup g, TrackerOptions& o);

struct TrackPoint {
  int64_t frame_index = 0;  // index in the source
  int seq = 0;              // index among delivered frames
  double time_s = 0;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // original (distorted) frame
  float score = 1.f;        // NCC score of the match that produced this point (1 for the detection)
};

struct Track {
  int id = 0;
  int start_seq = 0;
  std::vector<TrackPoint> points;
  std::string stop_reason;  // completed, low_variance, border, lost, low_score, forward_backward, end_of_video
};

struct TrackingCounts {
  int detection_rounds = 0;
  int64_t features_detected = 0;
  int64_t features_dark = 0;
  int64_t features_glare = 0;
  int64_t tracks_started = 0;
  std::map<std::string, int64_t> stop_reasons;
  int64_t matches = 0;          // successful tracking steps
  double detect_seconds = 0, track_seconds = 0;
};

class ParticleTracker {
 public:
  // `mask`: CV_8U, non-zero = search area (water), of the frame size.
  ParticleTracker(const DetectionOptions& detection, const TrackerOptions& tracker, const cv::Mat& mask);
  ~ParticleTracker();
  // Frames in delivery order; `seq` counts from 0. The tracker keeps a reference to `gray` as the previous
  // frame: pass a new buffer every call (do not overwrite it in place).
  void ProcessFrame(int seq, int64_t frame_index, double time_s, const cv::Mat& gray);
  // Ends the active tracks and returns all tracks (ordered by id).
  std::vector<Track> Finish();
  const TrackingCounts& counts() const;
  int frames_processed() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---- Image-space track filters (the paper's first five; the main-direction filter runs in object space).
struct TrackFilterOptions {
  double min_tracked_fraction = 0.65;  // points / frames the track could have had (paper: 65 %)
  double min_step_px = 0.1;            // each step at least (paper: 0.1 px)
  double max_step_px = 10.0;           // each step at most (paper: 10 px)
  double max_direction_std_deg = 30;   // steadiness: circular std of step directions (paper: 30 deg)
  double max_direction_range_deg = 120;  // range of step directions (paper: 120 deg)
  double max_main_direction_deviation_deg = 30;  // from the average flow direction (paper: 30 deg), world
  double statistical_k = 1.5;          // speed within mean +- k sigma (paper: 1.5); 0: off
  bool local_filter = false;           // compare each track with its neighbours
  double local_radius_m = 1.0;         // neighbourhood radius of the local filter
  double local_max_relative_deviation = 0.5;  // |speed - neighbours' median| / median above this: rejected
  int local_min_neighbours = 3;
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (velocimetry/options.cc).
void DescribeOptions(OptionGroup g, TrackFilterOptions& o);

struct ImageTrackStats {
  int steps = 0;
  double mean_step_px = 0, min_step_px = 0, max_step_px = 0;
  double direction_std_deg = 0, direction_range_deg = 0;
};
ImageTrackStats ComputeImageTrackStats(const Track& track);
// The first failing image-space filter's name ("" when the track passes): min_tracked_fraction,
// step_length, steadiness, direction_range. `possible_points`: points the track could have had.
std::string ImageTrackFilter(const Track& track, int possible_points, const TrackFilterOptions& options);

}  // namespace rivermetry
