// Particle tracking velocimetry, the FlowVelo workflow of the seed paper: track particles in the ORIGINAL
// frames and georeference only the tracks, by intersecting each track point's ray with the water plane.
//
//   frames (FrameSource) -> [co-registration to the first frame] -> detection + tracking (ParticleTracker)
//   -> image filters -> rays ∩ water plane (grazing / behind-camera points drop their track) -> world
//   velocity per track (least-squares fit of position over the true timestamps, or the paper's end points)
//   -> main-direction filter -> statistical filter (mean ± k σ) -> optional local filter.
//
// Pose: `cam_from_world` of the first delivered frame (from ResectCamera or given). For a moving camera,
// either co-registration (track points are mapped by the frame's homography into the first frame's
// undistorted pixels and then use the first frame's pose) or per-frame poses.
// GeoreferenceTracks' steps are functions of velocimetry/georeference_steps.h (internal, tested on their own).
#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/config.h"
#include "core/geometry.h"
#include "velocimetry/coregistration.h"
#include "velocimetry/frame_source.h"
#include "velocimetry/search_mask.h"
#include "velocimetry/tracking.h"
#include "core/options.h"

namespace rivermetry {

struct PtvOptions {
  FrameSourceOptions frames;
  DetectionOptions detection;
  TrackerOptions tracker;
  TrackFilterOptions filters;
  // Static background removal (fixed camera): the per-pixel median of `background_frames` frames taken
  // every `background_step` frames from the start is subtracted from every frame before detection and
  // tracking (bed texture seen through clear water and banks would otherwise be tracked as static
  // "particles" or pull moving templates to zero displacement). "auto": on for a fixed camera (no
  // co-registration, no per-frame poses), "on", "off". The frames read for it are kept and tracked first
  // (not decoded twice) when they fit in 512 MiB (50 frames of 1080p grey: 100 MiB).
  std::string background = "auto";
  int background_frames = 25;
  int background_step = 2;
  double background_gain = 2.0;            // enhanced = 128 + gain * (frame - background)
  bool coregister = false;                 // co-register every frame to the first one (moving camera)
  CoregistrationOptions coregistration;
  double min_registered_fraction = 0.5;    // fewer registered frames: ProcessingError
  double max_incidence_deg = 85;           // rays flatter than this to the water plane's normal are dropped
  std::string velocity_method = "fit";     // fit (least squares over all points) or endpoints (paper)
  void Check() const;
  Json ToJson() const;
};
// Its fields for the CLI, the project file and options.json (velocimetry/options.cc).
void DescribeOptions(OptionGroup g, PtvOptions& o);

struct PtvInputs {
  Camera camera;
  Rigid3d cam_from_world;                  // pose of the first delivered frame
  std::map<int64_t, Rigid3d> cam_from_world_per_frame;  // optional: by source frame index (moving camera)
  Plane water_plane_in_world = Plane::Horizontal(0.0);
  cv::Mat search_mask;                     // CV_8U, non-zero = water, first frame geometry
};

struct TrackVelocity {
  int track_id = 0;
  int points = 0;                          // points with a world position
  Eigen::Vector3d center_in_world = Eigen::Vector3d::Zero();  // mean position (where the speed applies)
  Eigen::Vector2d velocity_m_s = Eigen::Vector2d::Zero();     // east, north
  double speed_m_s = 0;
  double direction_deg = 0;                // flow direction, degrees clockwise from north (azimuth)
  double duration_s = 0;
  std::vector<Eigen::Vector3d> points_in_world;  // per track point (NaN where not georeferenced)
  std::string rejected_by;                 // "" = kept; else the first filter that rejected the track
};

struct PtvReport {
  FrameSourceReport frames;
  TrackingCounts tracking;
  CoregistrationSummary coregistration;
  std::vector<CoregistrationFrame> coregistration_frames;  // failed frames only (to keep the report small)
  int64_t tracks_total = 0, tracks_kept = 0;
  std::map<std::string, int64_t> rejected_by;   // per filter
  int64_t points_behind = 0, points_grazing = 0, points_unregistered = 0;
  double main_direction_deg = 0;
  double speed_mean_m_s = 0, speed_median_m_s = 0, speed_std_m_s = 0, speed_p10_m_s = 0, speed_p90_m_s = 0;
  double seconds_total = 0, seconds_waiting_for_frames = 0, seconds_coregistration = 0, seconds_tracking = 0,
         seconds_detection = 0, seconds_georeferencing = 0;
  double frames_per_second = 0;
  Json ToJson() const;
};

struct PtvResult {
  std::vector<Track> tracks;
  std::vector<TrackVelocity> velocities;   // one per track, same order
  PtvReport report;
  cv::Mat first_frame;                     // colour
  cv::Mat search_mask;
  cv::Mat background;                      // the subtracted background (empty when off)
};

// Runs the chain on a video. InputError for bad inputs (unreadable video, empty mask, water behind the
// camera), ProcessingError when co-registration fails on most frames. A result without any kept track is
// returned as it is (its outputs help the diagnosis); RequireTracks turns it into a ProcessingError.
PtvResult RunPtv(const PtvInputs& inputs, const PtvOptions& options);

// ProcessingError naming the per-filter counts when no track survived.
void RequireTracks(const PtvReport& report);

// Georeferencing and object-space filtering of given tracks (used by RunPtv; callable on its own).
// `homographies`: per source frame index, ref_from_frame in undistorted pixels (empty map: fixed camera);
// frames missing from a non-empty map are unregistered and their points are not used.
std::vector<TrackVelocity> GeoreferenceTracks(const std::vector<Track>& tracks, int total_frames,
                                              const PtvInputs& inputs, const PtvOptions& options,
                                              const std::map<int64_t, Eigen::Matrix3d>& homographies,
                                              PtvReport* report);

// Writes tracks_raw.csv, tracks_filtered.csv, velocities.csv, tracks.geojson (LineStrings, project CRS
// named by `crs` e.g. "EPSG:28992", may be empty), summary.json (report + `extra`), tracks_raw.png,
// tracks_filtered.png (over the first frame), velocity_plan.svg, search_mask.png and options.json with
// `effective_options` (PtvOptions::ToJson(), or the whole stage's options: velocimetry/ptv_stage.h).
void WritePtvOutputs(const std::string& dir, const Json& effective_options, const PtvResult& result,
                     const std::string& crs, const Json& extra);

}  // namespace rivermetry
