// Dense matching on the CPU (COLMAP's dense stereo needs CUDA): pairwise rectified semi-global matching
// (OpenCV StereoSGBM), triangulation from the original camera rays, and fusion across pairs with
// geometric consistency (depth agreement in third views) and colour.
//
//  1. Pairs: for every image, the partners with the most shared sparse points whose baseline / median depth
//     lies in [min_baseline_ratio, max_baseline_ratio] (at most `pairs_per_image` each).
//     An image whose partners all look another way (an oblique photo among nadir ones) also gets its best
//     partner looking the same way (same_direction_*).
//  2. Each pair (images scaled by `downscale`) is stereo-rectified (cv::stereoRectify with the calibrated
//     cameras; vertical baselines are matched transposed) and matched by StereoSGBM. The search range comes
//     from the sparse points both images see: when a plane fitted to their disparities (d = a x + b y + c)
//     narrows it to less than half, the right image is warped by that plane and only the residual is
//     searched (oblique and wide-baseline pairs, whose disparity changes strongly across the image);
//     otherwise the right image is shifted by the smallest disparity. Every valid disparity is turned into
//     two ORIGINAL, distorted pixels (rivermetry convention, full resolution) whose camera rays are
//     triangulated. Matched pixels become candidates on a grid of sample_step_px at the network's median
//     depth, finer where the ground is farther, so that candidates are spread evenly over the ground.
//  3. Per image a depth map is splatted from all its pairs; a point from pair (i, j) is checked against the
//     depth maps of every third image k that sees it: agreement (|dz| / z < consistency_rel) adds the
//     observation in k, disagreement counts against it. A point is kept when it has at least
//     `min_agreeing_views` agreements, or when no third image has a depth there and the pair itself is
//     consistent (left-right check) — so areas seen by two images only are covered too.
//  4. Fusion on a voxel grid (`voxel_m`): the mean of the consistent candidates of a voxel, colour averaged;
//     its observations are its projections into the union of the candidates' views (original, distorted,
//     full-resolution pixels), so the rays of a point intersect exactly in it.
// Every dense point keeps its observations (image ids + pixels in the original images) for the
// refraction stage.
// Each step is a function of sfm/dense_steps.h (internal, tested on its own).
#pragma once

#include <string>
#include <vector>

#include "core/point_cloud.h"
#include "sfm/camera_network.h"
#include "sfm/colmap_model.h"
#include "core/options.h"

namespace rivermetry {

struct DenseOptions {
  double downscale = 0.5;            // image scale for matching (1 = full resolution)
  int pairs_per_image = 2;           // stereo partners per image
  double min_baseline_ratio = 0.04;  // baseline / median depth, lower bound of a usable pair
  double max_baseline_ratio = 0.8;   // upper bound
  // An image none of whose partners looks the same way (optical axes within same_direction_max_angle_deg)
  // also gets its best same-direction partner with a baseline ratio up to this (0 = off): oblique photos
  // then pair with each other, and the ground only they see is matched.
  double same_direction_max_baseline_ratio = 1.5;
  double same_direction_max_angle_deg = 20.0;
  int min_shared_points = 30;        // sparse points two images must share to form a pair
  bool plane_prior = true;           // match residuals to the plane of the shared sparse points (see above)
  int block_size = 5;                // SGBM block size (odd)
  int uniqueness_ratio = 10;         // SGBM uniqueness (%)
  int disp12_max_diff = 1;           // SGBM left-right consistency (px)
  int speckle_window = 100;          // SGBM speckle filter window (0 = off)
  double depth_margin = 0.25;        // relative margin around the sparse depth range
  int sample_step_px = 2;            // every n-th matched pixel (matching resolution, at the median depth) becomes a point
  double min_ray_angle_deg = 1.5;    // triangulation angle lower bound
  double max_ray_distance_px = 1.0;  // closest-approach distance of the two rays, in matching pixels
  double consistency_rel = 0.01;     // depth agreement in a third view: |dz| / z
  int min_agreeing_views = 1;        // third-view agreements needed when a third view has a depth there
  double voxel_m = 0.0;              // fusion voxel; 0 = the median ground sampling distance / downscale
  int num_threads = 2;               // OpenCV threads
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (sfm/options.cc).
void DescribeOptions(OptionGroup g, DenseOptions& o);

struct DensePair {
  int32_t image_a = -1, image_b = -1;
  std::string name_a, name_b;
  int shared_points = 0;
  double baseline_ratio = 0;
  size_t matched_pixels = 0;
  bool plane_prior = false;      // matched against the plane fitted to the shared sparse points (see .cc)
  double seconds = 0;
};

struct DenseReport {
  std::vector<DensePair> pairs;
  size_t candidate_points = 0;      // triangulated before consistency and fusion
  size_t rejected_inconsistent = 0; // contradicted by third views
  size_t fused_points = 0;
  double voxel_m = 0;
  double median_gsd_m = 0;          // at full resolution
  double seconds_matching = 0, seconds_fusion = 0;
};

// Dense cloud of the scene. `network` gives the cameras (world coordinates); `sparse` the tie points used
// for pair selection and depth ranges (same world frame); images are read from `images_dir` by name.
// The cloud is in world coordinates (double) with rgb and observations (image ids of `network`).
// Throws InputError for unreadable images or bad options, ProcessingError when no pair qualifies.
PointCloud DenseReconstruct(const CameraNetwork& network, const ColmapModel& sparse, const std::string& images_dir,
                            const DenseOptions& options, DenseReport* report);

}  // namespace rivermetry
