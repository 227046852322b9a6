// Water level from water-line observations, and a cross-check from a classified cloud.
//
// Observations: pixels on the water line marked in (at least three overlapping) images, as core's
// ImageObservation (image, id, x, y). An id seen in two or more images is one physical point: its rays
// are intersected by least squares (core TriangulateRays) when they meet (RMS ray distance, intersection
// angle). Every other observation (an id seen once, or whose rays do not meet) is a single ray intersected
// with the dry-bank surface (a DEM or a mesh) when one is given.
//
// Each water-line point gives an elevation z_i with a standard uncertainty sigma_i from the ray geometry:
//   triangulated: Cov = (sum_i w_i (I - d_i d_i^T))^-1, w_i = 1 / (pixel_sigma_px * range_i / f_i)^2
//   single ray:   the hit moved by +-pixel_sigma_px in x and y (4 re-intersections)
// Robust level: median and MAD; points farther than outlier_mad_factor * max(1.4826 MAD, min_robust_sigma_m)
// from the median are rejected (reported with their reason). The level is the weighted mean of the rest,
// w_i = 1 / (sigma_i^2 + surface_sigma_m^2 for single rays). Uncertainty components:
//   u_geometry  the random ray errors propagated through the weighted mean (what the rays allow),
//   u_spread    the standard error from the scatter about the mean (external error),
//   u_surface   surface_sigma_m times the weight share of single rays: the dry-bank surface's error is
//               common to all single rays, so it does not average down,
//   u = sqrt(max(u_geometry, u_spread)^2 + u_surface^2)   (standard uncertainty, k = 1).
// A Birge ratio u_spread / u_geometry >> 1 means the scatter exceeds the ray geometry (waves, wet banks,
// wrong ids) and is warned about.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/camera_network.h"
#include "core/config.h"
#include "core/csv.h"
#include "core/geometry.h"
#include "core/point_cloud.h"
#include "core/options.h"

namespace rivermetry {

struct Dem;
class MeshRayCaster;

// An image with its camera and pose (world = project CRS).
struct PosedImage {
  std::string name;  // file name without directory
  Camera camera;
  Rigid3d cam_from_world;
};

// The camera network file ("rivermetry.cameras/1", core/camera_network.h, the SfM stage's cameras.json) as
// posed images: every image needs a name (its directory is dropped; names must then be unique), ids are not
// used. Throws InputError naming the file, image and field.
std::vector<PosedImage> PosedImagesFromNetwork(const CameraNetwork& network, const std::string& what);
std::vector<PosedImage> ReadPosedImagesJson(const std::string& path);
// Ids 1, 2, ... in order.
CameraNetwork PosedImagesToNetwork(const std::vector<PosedImage>& images);
Json PosedImagesToJson(const std::vector<PosedImage>& images);

struct WaterLevelOptions {
  double pixel_sigma_px = 1.0;              // standard uncertainty of a marked water-line pixel
  double min_triangulation_angle_deg = 2.0; // rays of one id meeting at a smaller angle are not triangulated
  double max_ray_rms_m = 0.05;              // triangulation rejected when the rays miss each other by more
  double outlier_mad_factor = 3.5;          // rejection threshold in robust sigmas
  double min_robust_sigma_m = 0.003;        // floor of the robust sigma (MAD of a few identical values is 0)
  double surface_sigma_m = 0.005;           // elevation uncertainty of the dry-bank surface (single rays)
  double max_ray_distance_m = 1000.0;       // single rays searched up to this distance
  int min_observations = 3;                 // fewer usable water-line points: ProcessingError
  bool error_on_missing_pose = false;       // observations in images without a pose: error (else skipped + warned)
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (bathymetry/options.cc).
void DescribeOptions(OptionGroup g, WaterLevelOptions& o);

struct WaterLinePoint {
  std::string id;
  std::vector<std::string> images;   // images the point was observed in
  std::string method;                // "triangulated" or "surface"
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();
  double sigma_z_m = 0.0;            // random part, from the ray geometry
  double ray_rms_m = 0.0;            // triangulated: RMS distance of the point to its rays
  bool used = false;
  std::string reject_reason;         // why it was not used ("" if used)
};

struct WaterLevelReport {
  double water_level_m = 0.0;
  double uncertainty_m = 0.0;        // standard uncertainty (k = 1), see above
  double u_geometry_m = 0.0;
  double u_spread_m = 0.0;
  double u_surface_m = 0.0;
  double birge_ratio = 0.0;          // u_spread / u_geometry
  double median_m = 0.0;
  double robust_sigma_m = 0.0;       // 1.4826 MAD of the candidate points
  double n_effective = 0.0;          // Kish effective number of the weights
  int used = 0;
  int rejected = 0;                  // outliers + failed points
  int triangulated = 0;              // used points from multi-ray triangulation
  int single_ray = 0;                // used points from ray-surface intersection
  std::vector<WaterLinePoint> points;
  std::vector<std::string> images_without_pose;
  std::vector<std::string> warnings;
};

// `dem` and/or `mesh` (may be null) is the dry-bank surface for single rays (mesh preferred when both).
// Throws InputError for bad options/observations (or a missing pose with error_on_missing_pose), and
// ProcessingError when fewer than min_observations points remain.
WaterLevelReport EstimateWaterLevel(const std::vector<ImageObservation>& observations,
                                    const std::vector<PosedImage>& images, const Dem* dem, const MeshRayCaster* mesh,
                                    const WaterLevelOptions& options = {});
Json WaterLevelReportToJson(const WaterLevelReport& r);

// ---- Cross-check from a classified cloud --------------------------------------------------------------------

struct CloudLevelOptions {
  double cell_size_m = 0.10;  // plan grid for finding the dry/wet boundary
  std::vector<uint8_t> dry_classes = {static_cast<uint8_t>(PointClass::kGround)};
  std::vector<uint8_t> wet_classes = {static_cast<uint8_t>(PointClass::kUnderwater),
                                      static_cast<uint8_t>(PointClass::kNearSurface)};
  int min_boundary_cells = 3;  // fewer boundary samples: ProcessingError
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (bathymetry/options.cc).
void DescribeOptions(OptionGroup g, CloudLevelOptions& o);

struct CloudLevelReport {
  double water_level_m = 0.0;   // median of the boundary samples
  double robust_sigma_m = 0.0;  // 1.4826 MAD of the samples
  double uncertainty_m = 0.0;   // robust_sigma / sqrt(samples)
  double highest_wet_median_m = 0.0;  // median of the highest wet point of wet boundary cells
  double lowest_dry_median_m = 0.0;   // median of the lowest dry point of dry boundary cells
  size_t dry_points = 0, wet_points = 0;
  size_t boundary_samples = 0;
  size_t mixed_cells = 0;                 // cells holding both dry and wet points
  size_t water_surface_points = 0;        // points classified kWater
  double water_surface_median_m = 0.0;    // their median elevation (if any)
};

// The level where dry points meet underwater points, in a plan grid: every cell holding both classes (the
// water's edge crosses it) gives the midpoint of its lowest dry and highest wet point; the level is the
// median over those cells. With fewer than min_boundary_cells such cells, the lowest dry point of every
// dry cell next to (3x3) a wet cell and the highest wet point of every wet cell next to a dry one are
// used instead (their biases, up and down, roughly cancel in the median).
CloudLevelReport WaterLevelFromCloud(const PointCloud& cloud, const CloudLevelOptions& options = {});
Json CloudLevelReportToJson(const CloudLevelReport& r);

}  // namespace rivermetry
