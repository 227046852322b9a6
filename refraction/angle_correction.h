// Refraction corrections for clouds without observations (Metashape, Pix4D, ODM exports): the multi-view
// angle correction of Dietrich (2017, ESPL 42, doi:10.1002/esp.4060), as in the pyBathySfM tool, and the
// constant small-angle correction of Woodget et al. (2015, ESPL 40).
//
// Angle correction, per camera that sees the apparent (uncorrected) point P_a:
//   h_a = water level - z(P_a)                         apparent depth
//   r   = atan(D / (z_cam - z(P_a)))                   view angle from nadir (D: horizontal camera-point
//                                                      distance), as pyBathySfM computes it
//   i   = asin(n_air sin(r) / n_water)                 refraction angle by Snell
//   x   = h_a tan(r)                                   horizontal distance from the surface entry point
//   h   = x / tan(i) = h_a tan(r) / tan(i)             corrected depth (the true point is assumed to lie
//                                                      vertically below the apparent one)
// then the per-camera depths are aggregated (mean as pyBathySfM's h_avg, or median). A camera "sees" the
// point when P_a projects into its image in front of it (the image footprint test of pyBathySfM); cameras
// with r above max_view_angle_deg or D above max_distance_m are skipped, as pyBathySfM's filters do.
// For r -> 0 the factor tan(r)/tan(i) tends to n_water/n_air: the constant correction h = n h_a.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/geometry.h"
#include "refraction/camera_set.h"
#include "refraction/snell.h"

namespace rivermetry {

enum class DepthAggregation : uint8_t { kMean = 0, kMedian = 1 };
const char* ToString(DepthAggregation a);
DepthAggregation ParseDepthAggregation(const std::string& name);  // "mean" or "median"; InputError otherwise

struct AngleCorrectionOptions {
  double max_view_angle_deg = 35.0;  // cameras viewing the point further off nadir are skipped
  double max_distance_m = 0.0;       // cameras horizontally further than this are skipped (0 = no limit)
  DepthAggregation aggregation = DepthAggregation::kMean;  // how the per-camera depths are combined
  double image_margin_px = 0.0;      // the projection must lie this far inside the image
  int min_cameras = 1;               // fewer usable cameras: the point stays uncorrected (flagged)
  void Check() const;
};

enum class AngleStatus : uint8_t {
  kCorrected = 0,
  kNotUnderwater,  // apparent depth <= 0
  kNoCamera,       // no camera sees the point within the angle / distance limits
};
const char* ToString(AngleStatus s);

struct AngleCorrectedPoint {
  AngleStatus status = AngleStatus::kNoCamera;
  double apparent_depth_m = 0.0;
  double corrected_depth_m = std::numeric_limits<double>::quiet_NaN();
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  int camera_count = 0;         // cameras used
  int cameras_seeing = 0;       // cameras whose image contains the point (before the angle/distance limits)
  double depth_spread_m = 0.0;  // standard deviation of the per-camera depths
  bool ok() const { return status == AngleStatus::kCorrected; }
};

// Corrects one apparent point (world frame) below `water_plane_in_world` (a plane with upward normal; the
// depth is measured along the normal). `depth_scratch` is a reusable buffer.
AngleCorrectedPoint AngleCorrectPoint(const Eigen::Vector3d& apparent_point_in_world, const CameraSet& cameras,
                                      const Plane& water_plane_in_world, const RefractiveIndices& indices,
                                      const AngleCorrectionOptions& options, std::vector<double>* depth_scratch);

// Per-camera corrected depth for apparent depth h_a and view angle r (radians): h_a tan(r)/tan(i).
double AngleCorrectedDepth(double apparent_depth_m, double view_angle_rad, const RefractiveIndices& indices);

// Constant small-angle correction: depth * n_water / n_air (Woodget et al. 2015).
inline double ConstantCorrectedDepth(double apparent_depth_m, const RefractiveIndices& indices) {
  return apparent_depth_m * indices.Ratio();
}

}  // namespace rivermetry
