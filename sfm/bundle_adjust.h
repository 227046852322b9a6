// Bundle adjustment of a COLMAP model with Ceres: tie points (COLMAP tracks), ground control points as
// weighted observations (their world coordinates are priors with their sigmas), and optional GNSS
// camera-centre priors. Poses and points are refined, intrinsics optionally.
//
// The model must already be in a local metric frame (world minus a local origin, see LocalFrame): the
// adjustment runs in double precision but small coordinates keep the problem well conditioned.
// Projection is rivermetry's Brown model (core/camera.h); COLMAP keypoints are shifted by 0.5 px first.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sfm/colmap_model.h"
#include "core/options.h"

namespace rivermetry {

struct BundleAdjustOptions {
  bool refine_intrinsics = false;        // refine fx, fy, cx, cy, k1, k2, p1, p2 (k3 stays fixed)
  bool refine_principal_point = false;   // with refine_intrinsics: also cx, cy
  double tie_sigma_px = 1.0;             // image measurement sigma of tie points (px)
  double gcp_sigma_px = 0.5;             // image measurement sigma of GCP observations (px)
  double huber_px = 2.0;                 // Huber threshold on tie-point residuals, in sigmas
  int max_iterations = 100;              // Levenberg-Marquardt iterations
  int num_threads = 2;
  double max_tie_error_px = 4.0;         // tie observations with larger error after the solve are reported
  // Tie points whose Z (in the model's frame) is below this stay out of the adjustment and are re-triangulated
  // from the adjusted cameras afterwards. Points seen through a water surface are refracted differently in
  // every view, so they fit no single 3D position; kept in, they bend the block (sfm/georef.h).
  double min_tie_point_z = -std::numeric_limits<double>::infinity();
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (sfm/options.cc).
void DescribeOptions(OptionGroup g, BundleAdjustOptions& o);

// A ground control point in the adjustment.
struct BaGcp {
  std::string id;
  Eigen::Vector3d point_in_local = Eigen::Vector3d::Zero();  // surveyed coordinates (local frame)
  double sigma_xy_m = 0.01, sigma_z_m = 0.02;
  bool use_prior = true;     // false: a check point (its observations are not in the adjustment either)
  std::vector<std::pair<uint32_t, Eigen::Vector2d>> observations;  // image id, pixel (rivermetry convention)
  Eigen::Vector3d estimate_in_local = Eigen::Vector3d::Zero();     // in: start value, out: adjusted
  double reprojection_rms_px = 0;                                  // out
};

// A GNSS camera-centre prior.
struct BaCameraPrior {
  uint32_t image_id = 0;
  Eigen::Vector3d center_in_local = Eigen::Vector3d::Zero();
  double sigma_xy_m = 3.0, sigma_z_m = 5.0;
};

struct BundleAdjustReport {
  int iterations = 0;
  double initial_cost = 0, final_cost = 0;
  std::string termination;
  bool usable = false;
  size_t num_tie_observations = 0, num_gcp_observations = 0, num_camera_priors = 0;
  size_t num_points_excluded = 0;        // tie points below min_tie_point_z (re-triangulated, not adjusted)
  size_t num_points_retriangulated = 0;  // of those, with a valid new position (the others are removed)
  double tie_rms_px_before = 0, tie_rms_px_after = 0;
  size_t tie_observations_above_max = 0;
  double seconds = 0;
};

// Adjusts `model` in place (poses, points3D, optionally cameras) and the GCP estimates.
// Throws ProcessingError when Ceres fails or the solution is not usable, InputError for bad options.
BundleAdjustReport BundleAdjust(ColmapModel* model, std::vector<BaGcp>* gcps,
                                const std::vector<BaCameraPrior>& camera_priors, const BundleAdjustOptions& options);

// RMS reprojection error (px) of the tie observations of the model's points with Z >= min_z.
double TieReprojectionRms(const ColmapModel& model, double min_z = -std::numeric_limits<double>::infinity());

}  // namespace rivermetry
