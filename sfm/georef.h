// Georeferencing a COLMAP model: with ground control points (GCPs) and/or GNSS camera positions.
//
// GCPs: each GCP is triangulated in the model from its image observations (image,id,x,y; rivermetry pixel
// convention), a similarity model -> world is estimated robustly (Umeyama inside an exhaustive/random
// RANSAC over triples), applied, and a Ceres bundle adjustment refines poses, points and optionally
// intrinsics with the control GCPs as weighted observations and priors. Check points (GCP `check` column)
// are left out of the similarity and the adjustment; afterwards they are triangulated from the adjusted
// cameras and their X, Y, Z residuals and RMSE are reported.
// GNSS: camera positions (projected CRS) as the only reference (similarity from camera centres, then the
// adjustment with centre priors) or as additional priors next to GCPs.
//
// The output model is in the world (project CRS) coordinates; the adjustment runs in a local frame
// (world - local_origin) which is reported.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/config.h"
#include "core/csv.h"
#include "core/geometry.h"
#include "sfm/bundle_adjust.h"
#include "sfm/colmap_model.h"
#include "core/options.h"

namespace rivermetry {

// A camera position from GNSS (EXIF or CSV), already in the project's projected CRS.
struct GnssPosition {
  std::string image;                                     // image file name
  Eigen::Vector3d center_in_world = Eigen::Vector3d::Zero();
  double sigma_xy_m = 3.0, sigma_z_m = 5.0;
};

struct GeorefOptions {
  double ransac_threshold_m = 0.5;        // GCP inlier distance after the similarity (m)
  double gnss_ransac_threshold_m = 10.0;  // camera-centre inlier distance for GNSS-only referencing (m)
  int ransac_iterations = 2000;           // random triples when the exhaustive set is larger
  double max_gcp_triangulation_rms_px = 5.0;  // GCP rays whose reprojection RMS exceeds this are rejected
  double min_gcp_ray_angle_deg = 1.0;     // smallest ray angle for a usable GCP triangulation
  double collinearity_ratio = 0.01;       // 2nd/1st singular value of the control layout below this: collinear
  bool bundle_adjust = true;              // run the Ceres adjustment after the similarity
  bool use_gnss_priors = true;            // GNSS positions as priors in the adjustment (when given)
  BundleAdjustOptions ba;                 // adjustment settings
  // Tie points seen through the water surface are refracted differently in every view: they fit no single 3D
  // position and, kept in the adjustment, bend the whole block (on the virtual river reach, where 80 % of the
  // tie observations are under water: cameras 5-10 cm high, dense cloud +4 cm over dry ground). With a water
  // level (given here, or estimated from water-line observations after a first adjustment) the tie points
  // below level + underwater_margin_m are left out of the adjustment and re-triangulated afterwards.
  bool exclude_underwater_tie_points = true;
  double water_level_m = std::numeric_limits<double>::quiet_NaN();  // known level (world Z); NaN = estimate
  double underwater_margin_m = 0.05;      // also excludes this much above the level (level uncertainty)
  int min_waterline_points = 3;           // multi-image water-line points needed for an estimated level
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (sfm/options.cc).
void DescribeOptions(OptionGroup g, GeorefOptions& o);

// What the underwater tie-point exclusion did.
struct UnderwaterExclusion {
  bool applied = false;
  std::string level_source;             // "given", "water-line observations" or why it was not applied
  double water_level_m = 0;             // world Z used
  double excluded_below_m = 0;          // tie points below this world Z were left out (level + margin)
  size_t waterline_points = 0;          // multi-image water-line points triangulated (estimated level)
  double waterline_spread_m = 0;        // their median absolute deviation
  size_t points_excluded = 0, points_total = 0;
};

struct GcpResult {
  std::string id;
  bool is_check = false;
  bool used = false;                 // in the similarity and adjustment (control points only)
  std::string excluded_reason;       // why a control point was not used ("" if used)
  int num_images = 0;                // observations in registered images
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();     // surveyed
  Eigen::Vector3d estimate_in_world = Eigen::Vector3d::Zero();  // from the final model (triangulated)
  Eigen::Vector3d residual_after_sim3_m = Eigen::Vector3d::Zero();   // estimate - surveyed
  Eigen::Vector3d residual_m = Eigen::Vector3d::Zero();              // final
  double reprojection_rms_px = 0;
  // Excluded at first for its rays' RMS in COLMAP's model, and taken in because the tie-point adjustment
  // brought it under max_gcp_triangulation_rms_px (the RMS it had in COLMAP's model).
  bool readmitted = false;
  double rms_before_adjustment_px = 0;
};

struct CameraPositionResult {
  std::string image;
  Eigen::Vector3d gnss_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d estimate_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d residual_m = Eigen::Vector3d::Zero();  // estimate - gnss
  bool inlier = true;
};

struct GeorefReport {
  std::string reference;             // "gcp", "gnss" or "gcp+gnss"
  Eigen::Vector3d local_origin = Eigen::Vector3d::Zero();
  Sim3d world_from_model;            // the similarity (to world coordinates)
  size_t control_points_used = 0, check_points = 0;
  std::vector<GcpResult> gcps;
  std::vector<CameraPositionResult> cameras;
  double control_rmse_xy_m = 0, control_rmse_z_m = 0;
  double check_rmse_x_m = 0, check_rmse_y_m = 0, check_rmse_xy_m = 0, check_rmse_z_m = 0;
  double camera_rmse_xy_m = 0, camera_rmse_z_m = 0;
  bool adjusted = false;
  UnderwaterExclusion underwater;
  BundleAdjustReport ba;
  Json ToJson() const;
  std::string Summary() const;   // human-readable survey-style report
};

// Georeferences `model` in place (afterwards in world coordinates). Either GCPs (with observations) or GNSS
// positions (or both) must be given. `gcp_file` / `observation_file` name the inputs in messages.
// `waterline_observations` (image,id,x,y; ids seen in two or more images) give the water level for the
// underwater tie-point exclusion when options.water_level_m is not set.
// InputError: GCPs seen in fewer than two images, fewer than three usable control GCPs, collinear GCPs,
// observation ids without a GCP, observations of images not in the model only, too few GNSS positions.
GeorefReport Georeference(ColmapModel* model, const std::vector<Gcp>& gcps,
                          const std::vector<ImageObservation>& observations, const std::vector<GnssPosition>& gnss,
                          const GeorefOptions& options, const std::string& gcp_file = "GCP file",
                          const std::string& observation_file = "GCP observation file",
                          const std::vector<ImageObservation>& waterline_observations = {});

// Robust similarity dst ≈ s R src + t: all triples (or `iterations` random ones), Umeyama on the largest
// inlier set (distance < threshold). Returns false when no non-degenerate triple exists.
bool EstimateSim3dRansac(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                         double threshold, int iterations, Sim3d* out, std::vector<bool>* inliers);

// Least-squares triangulation of a point from pixel observations in model images.
bool TriangulateInModel(const ColmapModel& model, const std::vector<std::pair<uint32_t, Eigen::Vector2d>>& obs,
                        Eigen::Vector3d* point, double* reprojection_rms_px, double* max_angle_deg);

// GNSS camera positions: from the EXIF GPS of the images (WGS84 -> UTM, `utm_zone` < 0 picks the zone of the
// first image), or from a CSV with columns image + X,Y,Z (projected) or image + lat,lon,alt (WGS84).
// InputError names the image without EXIF GPS or the CSV line.
std::vector<GnssPosition> GnssFromExif(const std::string& images_dir, const std::vector<std::string>& images,
                                       int utm_zone, int* zone_out, bool* northern_out);
std::vector<GnssPosition> ReadGnssCsv(const std::string& path, int utm_zone = -1);

}  // namespace rivermetry
