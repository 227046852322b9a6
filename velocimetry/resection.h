// Camera pose by spatial resection from ground control points, with the interior orientation fixed.
//
// 1. Geometry gates (PITFALLS: solvePnP "succeeds" 40 m off with low-relief GCPs, 2,000 px off with
//    collinear ones, and fits 3 GCPs exactly leaving nothing to check): at least `min_gcps` (>= 4) GCPs,
//    not collinear in the world (second principal extent / first >= min_spread_ratio) and spread in the
//    image.
// 2. Start: SQPnP, EPnP, IPPE (planar) and the iterative solver on all GCPs, each refined; the solution with
//    the smallest robust cost wins (guards against one solver's local minimum).
// 3. Refinement: Ceres, Huber loss, parameters = rotation (angle-axis of cam_from_world) and the camera
//    centre in the world (so the covariance speaks of the centre directly).
// 4. Robust rejection: while the worst GCP residual exceeds both `outlier_threshold_px` and
//    `outlier_median_factor` x the median residual (a gross error, not the spread of hand-clicked GCPs)
//    and the remaining GCPs keep redundancy, that GCP is dropped and the pose re-solved.
// 5. Precision: covariance of (rotation, centre) scaled by the a-posteriori variance factor
//    (sigma0^2 = sum r^2 / (2n - 6), or `pixel_sigma_px`^2 when the redundancy is too small); a rank-deficient
//    covariance (not identifiable) is an error.
// World coordinates are shifted to the GCPs' centroid internally (projected CRS values are large).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/config.h"
#include "core/geometry.h"
#include "core/options.h"

namespace rivermetry {

struct GcpPixel {
  std::string id;
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // in the original (distorted) image
};

// The planar pose's own gates (velocimetry/planar_pose.h: GCPs on one plane, focal estimated); the shared
// gates (GCP count, spreads, outliers, RMS, Huber, pixel sigma) are ResectionOptions' own.
struct PlanarPoseOptions {
  double max_off_plane_m = 0.05;      // a GCP farther than this from the GCPs' best-fit plane is an InputError
  double max_focal_rel_std = 0.05;    // focal std / focal above this: the GCPs do not determine the focal
  double max_homography_condition = 1e6;  // condition number of the (normalised) DLT homography allowed
  // The lens' radial distortion k1: "auto" estimates it when no camera file gives the lens (image size only)
  // and there are min_gcps_for_k1 GCPs, "k1" estimates it from 4 GCPs up (a camera file's k1 is the start;
  // with 4 the 8 unknowns pose, focal and k1 use all 8 equations, no redundancy is left to check the GCPs),
  // "fixed" keeps the camera file's (none without one).
  std::string distortion = "auto";
  int min_gcps_for_k1 = 6;            // auto: GCPs needed to estimate k1 (redundancy >= 4)
  void Check() const;
};
// Its fields (velocimetry/options.cc), under `resection.planar.*`.
void DescribeOptions(OptionGroup g, PlanarPoseOptions& o);

struct ResectionOptions {
  int min_gcps = 4;                      // fewer GCPs is an InputError (4 is the least that can be checked)
  double min_spread_ratio = 0.02;        // world point spread: 2nd / 1st principal extent (collinearity gate)
  double min_image_spread_px = 20;       // image point spread: 2nd principal extent in px
  double outlier_threshold_px = 5.0;     // a GCP is rejected when its residual exceeds this AND
  double outlier_median_factor = 3.0;    // this factor times the median residual (if redundancy allows)
  double max_rms_px = 6.0;               // final RMS reprojection error above this is a ProcessingError
  double huber_px = 2.0;                 // Huber loss scale in the refinement
  double pixel_sigma_px = 1.0;           // a-priori image measurement sigma (used when redundancy < 2)
  bool reject_outliers = true;           // robust rejection of bad GCPs
  PlanarPoseOptions planar;              // with intrinsics = estimate (planar pose, velocimetry/planar_pose.h)
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (velocimetry/options.cc).
void DescribeOptions(OptionGroup g, ResectionOptions& o);

struct ResectionReport {
  Rigid3d cam_from_world;
  Eigen::Vector3d center_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d center_std_m = Eigen::Vector3d::Zero();      // std of X, Y, Z of the camera centre
  Eigen::Vector3d rotation_std_deg = Eigen::Vector3d::Zero();  // std of the rotation vector components
  double sigma0_px = 0;                 // a-posteriori standard deviation of unit weight (px)
  double rms_px = 0;                    // RMS reprojection error over the inlier GCPs
  double max_px = 0;                    // largest inlier residual
  int num_gcps = 0, num_inliers = 0, redundancy = 0;
  std::string start_solver;             // which PnP start won
  std::vector<std::string> ids;
  std::vector<double> residual_px;      // per GCP (inliers and rejected)
  std::vector<bool> inlier;
  double spread_ratio = 0;              // world collinearity measure
  double relief_ratio = 0;              // 3rd / 1st principal extent (0 = planar GCPs)
};

// Throws InputError for too few / collinear GCPs or bad values, ProcessingError when no pose fits.
ResectionReport ResectCamera(const Camera& camera, const std::vector<GcpPixel>& gcps,
                             const ResectionOptions& options = {});

// The report as JSON (pose as quaternion w,x,y,z + translation, centre, precision, residuals per GCP).
Json ToJson(const ResectionReport& report);

// Reprojection residuals (px) of GCPs under a pose (NaN for points behind the camera).
std::vector<double> ReprojectionResiduals(const Camera& camera, const Rigid3d& cam_from_world,
                                          const std::vector<GcpPixel>& gcps);

}  // namespace rivermetry
