// The steps of GeoreferenceTracks (ptv.h), one function each so that each can be tested on its own.
// Internal to rivermetry_velocimetry: callers use GeoreferenceTracks; tests/velocimetry uses these.
//
//   GeoreferenceTrackPoints (rays ∩ water plane, through the homographies or per-frame poses)
//   -> TrackImageFilter (image-space filters, on stabilised pixels for a moving camera)
//   -> FitTrackVelocity (least squares over the true timestamps, or the end points)
//   -> MainDirectionFilter -> StatisticalFilter -> LocalFilter -> TrackStatistics (report)
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "velocimetry/ptv.h"

namespace rivermetry::ptv_internal {

// Azimuth of a plan vector (east, north), degrees clockwise from north in [0, 360).
double AzimuthDeg(const Eigen::Vector2d& v);
// Absolute difference of two angles in degrees, in [0, 180].
double AngleDiffDeg(double a, double b);

// One track's points on the water plane.
struct TrackPointsOnPlane {
  std::vector<Eigen::Vector3d> points_in_world;  // per track point (NaN where not georeferenced)
  std::vector<double> times_s;                   // the georeferenced points only
  std::vector<Eigen::Vector3d> hits_in_world;    // the georeferenced points only
  int behind = 0, grazing = 0, unregistered = 0;
};

// Intersects the ray of every point of `track` with the water plane. With `homographies` (ref_from_frame in
// undistorted pixels, per source frame index), a point is mapped into the first frame and uses its pose;
// points of frames missing from a non-empty map are unregistered. Otherwise the frame's own pose
// (cam_from_world_per_frame) or the first frame's pose is used. Rays flatter than `max_incidence_deg` to the
// plane normal are grazing.
TrackPointsOnPlane GeoreferenceTrackPoints(const Track& track, const PtvInputs& inputs, double max_incidence_deg,
                                           const std::map<int64_t, Eigen::Matrix3d>& homographies);

// Image-space filters (ImageTrackFilter). For a moving camera on stabilised pixels: each georeferenced
// point projected into the first frame. Returns the rejecting filter's name, "" when the track passes.
std::string TrackImageFilter(const Track& track, const std::vector<Eigen::Vector3d>& points_in_world,
                             int possible_points, const PtvInputs& inputs, bool moving,
                             const TrackFilterOptions& options);

// World velocity of a track from its georeferenced points (at least 2): centre, duration, velocity, speed and
// direction. `method`: "fit" (least squares of position over time) or "endpoints". A zero duration leaves
// the velocity at zero and sets rejected_by = "zero_duration" (when not already rejected).
void FitTrackVelocity(const std::vector<double>& times_s, const std::vector<Eigen::Vector3d>& points_in_world,
                      const std::string& method, TrackVelocity* velocity);

// Rejects ("main_direction") kept tracks deviating more than max_deviation_deg from the circular mean
// direction of the kept tracks with a non-zero speed; returns that main direction (0 when there is none).
double MainDirectionFilter(double max_deviation_deg, std::vector<TrackVelocity>* velocities);

// Rejects ("statistical") kept tracks whose speed is beyond mean ± k σ of the kept speeds (population σ);
// needs at least 3 kept tracks; k <= 0 disables it.
void StatisticalFilter(double k, std::vector<TrackVelocity>* velocities);

// Rejects ("local") kept tracks whose speed deviates from the median speed of the other kept tracks within
// local_radius_m (plan distance) by more than local_max_relative_deviation, when they have at least
// local_min_neighbours such neighbours. Decided on the kept set before any rejection.
void LocalFilter(const TrackFilterOptions& options, std::vector<TrackVelocity>* velocities);

// Counts (total, kept, per filter) and speed statistics of the kept tracks into `report`.
void TrackStatistics(const std::vector<TrackVelocity>& velocities, PtvReport* report);

}  // namespace rivermetry::ptv_internal
