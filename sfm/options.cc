// The option registrations of the sfm library (core/options.h): the single source of the CLI flags of
// `rivermetry sfm`, the project file's `sfm:` keys, options.json and the Python keywords. The keys are those
// the project file has always had (the adjustment's settings sit under `georef:`).
#include <cmath>

#include "core/options.h"
#include "sfm/bundle_adjust.h"
#include "sfm/calibration.h"
#include "sfm/colmap_runner.h"
#include "sfm/dense.h"
#include "sfm/georef.h"
#include "sfm/import_stage.h"
#include "sfm/sfm_pipeline.h"

namespace rivermetry {

void DescribeOptions(OptionGroup g, ColmapOptions& o) {
  g.Add("binary", &o.colmap_binary, "COLMAP program name or path");
  g.Add("camera_model", &o.camera_model, "COLMAP camera model for estimated intrinsics (e.g. OPENCV, SIMPLE_RADIAL)");
  g.Add("single_camera", &o.single_camera, "one camera shared by all images");
  g.Add("max_num_features", &o.max_num_features, "SIFT features per image").Flag("max-features");
  g.Add("max_image_size", &o.max_image_size, "SIFT on images downscaled to this longest side, px");
  g.Add("sift_first_octave", &o.sift_first_octave, "SIFT first octave: -1 doubles the image first, 0 is ~3x faster");
  g.Add("sift_max_orientations", &o.sift_max_orientations, "SIFT descriptors per keypoint (1 halves them)");
  g.AddChoice("matcher", &o.matcher, {"auto", "exhaustive", "sequential", "spatial"}, "COLMAP feature matcher")
      .Flag("matcher");
  g.Add("exhaustive_max_images", &o.exhaustive_max_images, "auto matcher: exhaustive up to this many images");
  g.Add("sequential_overlap", &o.sequential_overlap, "sequential matcher: neighbours in file order");
  g.Add("spatial_max_neighbors", &o.spatial_max_neighbors, "spatial matcher: neighbours by GNSS position");
  g.Add("spatial_max_distance_m", &o.spatial_max_distance_m, "spatial matcher: farthest neighbour, m");
  g.Add("num_threads", &o.num_threads, "threads for every COLMAP stage");
  g.Add("nice", &o.nice_increment, "niceness of the COLMAP processes");
  g.Add("stage_timeout_s", &o.stage_timeout_s, "wall-clock limit per COLMAP stage, s");
  g.Add("min_registered_fraction", &o.min_registered_fraction, "fewer registered images than this share is an error");
  g.Add("init_min_tri_angle_deg", &o.init_min_tri_angle_deg, "COLMAP Mapper.init_min_tri_angle, degrees");
  g.Add("init_min_num_inliers", &o.init_min_num_inliers, "COLMAP Mapper.init_min_num_inliers");
  g.Add("abs_pose_min_num_inliers", &o.abs_pose_min_num_inliers, "COLMAP Mapper.abs_pose_min_num_inliers");
  g.Add("min_num_matches", &o.min_num_matches, "COLMAP Mapper.min_num_matches");
}

void DescribeOptions(OptionGroup g, BundleAdjustOptions& o) {
  g.Add("refine_intrinsics", &o.refine_intrinsics, "refine fx, fy, cx, cy, k1, k2, p1, p2 in the GCP adjustment")
      .Flag("refine-intrinsics");
  g.Add("refine_principal_point", &o.refine_principal_point, "with refine_intrinsics: also cx, cy");
  g.Add("tie_sigma_px", &o.tie_sigma_px, "image measurement sigma of tie points, px");
  g.Add("gcp_sigma_px", &o.gcp_sigma_px, "image measurement sigma of GCP observations, px");
  g.Add("huber_px", &o.huber_px, "Huber threshold on tie-point residuals, in sigmas");
  g.Add("max_iterations", &o.max_iterations, "Levenberg-Marquardt iterations");
  g.Add("num_threads", &o.num_threads, "threads of the adjustment");
  g.Add("max_tie_error_px", &o.max_tie_error_px, "tie observations with a larger error are reported, px");
}

void DescribeOptions(OptionGroup g, GeorefOptions& o) {
  g.Add("ransac_threshold_m", &o.ransac_threshold_m, "GCP inlier distance after the similarity, m");
  g.Add("gnss_ransac_threshold_m", &o.gnss_ransac_threshold_m, "camera-centre inlier distance, GNSS only, m");
  g.Add("ransac_iterations", &o.ransac_iterations, "random triples when the exhaustive set is larger");
  g.Add("max_gcp_triangulation_rms_px", &o.max_gcp_triangulation_rms_px,
        "GCP rays with a larger reprojection RMS are rejected, px");
  g.Add("min_gcp_ray_angle_deg", &o.min_gcp_ray_angle_deg, "smallest ray angle of a usable GCP triangulation, degrees");
  g.Add("collinearity_ratio", &o.collinearity_ratio, "2nd / 1st singular value of the control layout: collinear below");
  g.Add("bundle_adjust", &o.bundle_adjust, "run the Ceres adjustment after the similarity");
  g.Add("use_gnss_priors", &o.use_gnss_priors, "GNSS positions as priors in the adjustment");
  DescribeOptions(g, o.ba);  // the adjustment's keys sit in `georef:` itself
  g.Add("exclude_underwater_tie_points", &o.exclude_underwater_tie_points,
        "keep tie points seen through the water out of the adjustment");
  g.Add("water_level_m", &o.water_level_m, "known water level (world Z), m; unset: from the water-line clicks")
      .Flag("water-level");
  g.Add("underwater_margin_m", &o.underwater_margin_m, "also exclude this much above the level, m");
  g.Add("min_waterline_points", &o.min_waterline_points, "multi-image water-line points needed for a level");
}

void DescribeOptions(OptionGroup g, DenseOptions& o) {
  g.Add("downscale", &o.downscale, "image scale for dense matching, (0, 1]");
  g.Add("pairs_per_image", &o.pairs_per_image, "stereo partners per image");
  g.Add("min_baseline_ratio", &o.min_baseline_ratio, "baseline / median depth: lower bound of a usable pair");
  g.Add("max_baseline_ratio", &o.max_baseline_ratio, "baseline / median depth: upper bound");
  g.Add("same_direction_max_baseline_ratio", &o.same_direction_max_baseline_ratio,
        "baseline ratio up to which a same-direction partner is added (0: off)");
  g.Add("same_direction_max_angle_deg", &o.same_direction_max_angle_deg, "optical axes within this look the same way");
  g.Add("min_shared_points", &o.min_shared_points, "sparse points two images must share to form a pair");
  g.Add("plane_prior", &o.plane_prior, "match residuals to the plane of the shared sparse points");
  g.Add("block_size", &o.block_size, "SGBM block size (odd)");
  g.Add("uniqueness_ratio", &o.uniqueness_ratio, "SGBM uniqueness, %");
  g.Add("disp12_max_diff", &o.disp12_max_diff, "SGBM left-right consistency, px");
  g.Add("speckle_window", &o.speckle_window, "SGBM speckle filter window (0: off)");
  g.Add("depth_margin", &o.depth_margin, "relative margin around the sparse depth range");
  g.Add("sample_step_px", &o.sample_step_px, "every n-th matched pixel becomes a point");
  g.Add("min_ray_angle_deg", &o.min_ray_angle_deg, "triangulation angle lower bound, degrees");
  g.Add("max_ray_distance_px", &o.max_ray_distance_px, "closest approach of the two rays, matching px");
  g.Add("consistency_rel", &o.consistency_rel, "depth agreement in a third view, |dz| / z");
  g.Add("min_agreeing_views", &o.min_agreeing_views, "third-view agreements needed");
  g.Add("voxel_m", &o.voxel_m, "fusion voxel, m (0: the median ground sampling distance / downscale)");
  g.Add("num_threads", &o.num_threads, "OpenCV threads of dense matching");
}

void DescribeOptions(OptionGroup g, SfmOptions& o) {
  g.Add("run_dense", &o.dense, "run dense matching").FlagSetsFalse("no-dense");
  g.Add("gnss_from_exif", &o.gnss_from_exif, "camera positions from the photos' EXIF GPS");
  g.Add("input_model", &o.input_model, "a COLMAP model folder used instead of running COLMAP").Flag("model");
  g.Add("crs", &o.crs, "CRS label of the GCP / GNSS coordinates, e.g. EPSG:32633");
  DescribeOptions(g.Sub("colmap", "colmap-"), o.colmap);
  DescribeOptions(g.Sub("georef", "georef-"), o.georef);
  DescribeOptions(g.Sub("dense", "dense-"), o.dense_options);
}

void DescribeOptions(OptionGroup g, CalibrationOptions& o) {
  g.Add("pattern_cols", &o.pattern_cols, "inner corners along the board's long side (a 10x7-square board: 9)");
  g.Add("pattern_rows", &o.pattern_rows, "inner corners along the other side (a 10x7-square board: 6)");
  g.Add("square_size_m", &o.square_size_m, "chessboard square size, m (scales the poses only)");
  g.AddChoice("distortion", &o.distortion,
              {{"k1k2", DistortionTerms::kK1K2}, {"k1k2p1p2", DistortionTerms::kK1K2P1P2},
               {"k1k2p1p2k3", DistortionTerms::kK1K2P1P2K3}},
              "distortion terms estimated");
  g.AddChoice("board_model", &o.board_model, {{"flat", BoardModel::kFlat}, {"deformable", BoardModel::kDeformable}},
              "flat, or deformable: estimate the board's shape too (paper boards are rarely flat)");
  g.Add("check_flatness", &o.check_flatness, "flat model: fit the deformable board too and warn when it fits better")
      .FlagSetsFalse("no-flatness-check");
  g.Add("flatness_warning_ratio", &o.flatness_warning_ratio, "warn when the flat RMS exceeds the deformable RMS by this");
  g.Add("frame_step", &o.frame_step, "video: examine every n-th frame");
  g.Add("max_examined_frames", &o.max_examined_frames, "stop after examining this many frames (0: all)")
      .Flag("max-frames");
  g.Add("detect_max_side_px", &o.detect_max_side_px, "detect on a copy scaled to this long side (0: full size), px");
  g.Add("min_relative_sharpness", &o.min_relative_sharpness, "views sharper than this fraction of the median are kept");
  g.Add("max_tilt_deg", &o.max_tilt_deg, "views whose board is tilted more are dropped, degrees");
  g.Add("duplicate_motion_px", &o.duplicate_motion_px, "mean corner motion below which two views are near-duplicates, px");
  g.Add("coverage_grid_cols", &o.coverage_grid_cols, "coverage grid columns (view selection and report)");
  g.Add("coverage_grid_rows", &o.coverage_grid_rows, "coverage grid rows");
  g.Add("max_views", &o.max_views, "cap on the views used in the calibration");
  g.Add("min_views", &o.min_views, "fewer usable views is an error");
  g.Add("keep_fraction", &o.keep_fraction, "refinement: best-fitting fraction of candidates kept");
  g.Add("outlier_view_factor", &o.outlier_view_factor, "drop views with RMS above this x the median RMS");
  g.Add("outlier_view_min_px", &o.outlier_view_min_px, "... but never views whose RMS is below this, px");
  g.Add("max_outlier_rounds", &o.max_outlier_rounds, "rounds of outlier-view removal");
  g.Add("min_normal_spread_deg", &o.min_normal_spread_deg, "largest angle between two board normals must reach this");
  g.Add("max_relative_focal_sigma", &o.max_relative_focal_sigma, "sigma(fx) / fx above this: poorly conditioned set");
}

void DescribeOptions(OptionGroup g, CalibrationOutputOptions& o) {
  g.Add("sensor_width_mm", &o.sensor_width_mm, "sensor width: also write the interior orientation in mm, mm");
  g.Add("sensor_height_mm", &o.sensor_height_mm, "sensor height (with sensor_width_mm), mm");
  g.Add("r0_mm", &o.r0_mm, "balanced radial distortion zero crossing of the interior orientation, mm");
}

void DescribeOptions(OptionGroup g, CalibrateStageOptions& o) {
  DescribeOptions(g, o.calibration);
  DescribeOptions(g.Sub("output"), o.output);
}

void ApplySfmYaml(const YamlReader& y, SfmOptions* o) { ReadOptionsYaml(y, o); }

Json SfmOptionsToJson(const SfmOptions& o) {
  SfmOptions copy = o;
  OptionTable t;
  DescribeOptions(t.Root(), copy);
  Json j = {{"images_dir", o.images_dir},     {"out_dir", o.out_dir},
            {"camera_file", o.camera_file},   {"gcps", o.gcps},
            {"gcp_observations", o.gcp_observations}, {"waterline_observations", o.waterline_observations},
            {"gnss_csv", o.gnss_csv}};
  const Json options = t.ToJson();
  for (const auto& [k, v] : options.items()) j[k] = v;
  return j;
}

void DescribeOptions(OptionGroup g, ImportOptions& o) {
  g.Add("crs", &o.crs, "project CRS, a WGS84 UTM zone (EPSG:326zz / EPSG:327zz); empty: the project's own (Metashape "
                       "chunk reference, ODM coords.txt) or the standard zone of the cameras");
  g.Add("cloud_shift_m", &o.cloud_shift_m, "dx,dy,dz added to the dense cloud's coordinates (the shift Metashape "
                                           "subtracted on export), m; empty: none");
  g.Add("include_disabled_cameras", &o.include_disabled_cameras,
        "Metashape: import aligned cameras that are unchecked (enabled=\"false\") too");
  g.AddChoice("odm_cloud_frame", &o.odm_cloud_frame, {"fitted", "affine", "odm"},
              "ODM: the dense cloud back to topocentric through the similarity fitted to both reconstruction files' "
              "cameras (fitted), through ODM's affine map (affine), or ODM's own georeferencing, + offset (odm)");
}

}  // namespace rivermetry
