// COLMAP 3.8 (binary only, CPU) driven through its command line: feature extraction, matching, mapping.
//
// Each call runs as a child process (sfm/process.h) with QT_QPA_PLATFORM=offscreen, GPU off, feature
// count capped, its argument vector logged, stderr captured to <work>/logs/<stage>.log and attached to
// errors, and a timeout. Images are validated before COLMAP sees them (unreadable or truncated JPEGs are
// excluded and named, shared PITFALLS), and the counts COLMAP actually produced are checked afterwards in
// its database (images with keypoints, verified pairs) and in the model (registered images).
#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/options.h"

namespace rivermetry {

struct ColmapOptions {
  std::string colmap_binary = "colmap";   // program name or path
  std::string camera_model = "OPENCV";    // COLMAP model for estimated intrinsics
  bool single_camera = true;              // one camera shared by all images
  bool known_intrinsics = false;          // use `intrinsics` and keep them fixed in COLMAP's BA
  Camera intrinsics;                      // rivermetry convention; used when known_intrinsics
  int max_num_features = 4000;            // SIFT features per image (caps CPU matching cost)
  int max_image_size = 2000;              // SIFT on images downscaled to this longest side (px)
  int sift_first_octave = -1;             // SIFT's first octave: -1 doubles the image first (COLMAP's default),
                                          // 0 starts at the image's size (about 3x faster, fewer fine features)
  int sift_max_orientations = 2;          // descriptors per keypoint (COLMAP's default 2: up to 2x max_num_features
                                          // descriptors; 1 keeps one, and matching costs ~(1/2)^2 as much)
  std::string matcher = "auto";           // auto, exhaustive, sequential, spatial
  int exhaustive_max_images = 40;         // auto: exhaustive up to this many images
  int sequential_overlap = 10;            // sequential matcher: neighbours in file order
  int spatial_max_neighbors = 20;         // spatial matcher: neighbours by GNSS position
  double spatial_max_distance_m = 100.0;  // spatial matcher: farthest neighbour (m)
  int num_threads = 2;                    // threads for every COLMAP stage
  int nice_increment = 10;                // niceness of the COLMAP processes (shared machine)
  double stage_timeout_s = 4 * 3600.0;    // per-stage wall-clock limit
  double min_registered_fraction = 0.3;   // fewer registered images than this share of inputs -> error
  // Mapper initialisation, relaxed from COLMAP's defaults (16 deg, 100, 30, 15): with those the Lund facade
  // set found no initial pair; with these all 29 photos register.
  double init_min_tri_angle_deg = 4.0;    // --Mapper.init_min_tri_angle
  int init_min_num_inliers = 50;          // --Mapper.init_min_num_inliers
  int abs_pose_min_num_inliers = 15;      // --Mapper.abs_pose_min_num_inliers
  int min_num_matches = 10;               // --Mapper.min_num_matches
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (sfm/options.cc).
void DescribeOptions(OptionGroup g, ColmapOptions& o);

struct ColmapRunReport {
  std::vector<std::string> input_images;       // usable image file names (sorted)
  std::vector<std::string> rejected_images;    // names with the reason, "name: reason"
  size_t images_with_keypoints = 0;            // from COLMAP's database
  size_t verified_pairs = 0;                   // two-view geometries with >= 15 inliers
  size_t registered_images = 0;                // in the chosen model
  size_t num_models = 0;                       // sub-models COLMAP produced
  size_t points3d = 0;
  std::vector<std::string> unregistered_images;
  std::string matcher;                         // matcher actually used
  std::string model_dir;                       // <work>/sparse/<k>, the largest model
  double extraction_s = 0, matching_s = 0, mapping_s = 0;
  double extraction_mib = 0, matching_mib = 0, mapping_mib = 0;  // each COLMAP process's peak resident set
};

// Lists the image files in `images_dir` (jpg, jpeg, png, tif, tiff; sorted) and checks each can be
// decoded (and that a JPEG is complete). Throws InputError when the folder has no usable image.
std::vector<std::string> ListUsableImages(const std::string& images_dir, std::vector<std::string>* rejected);

// Runs extraction, matching and mapping into `work_dir` (database.db, sparse/, logs/).
// `position_priors` (image name -> camera centre in a metric projected CRS, e.g. a GNSS CSV's easting,
// northing, height) are written into COLMAP's database as position priors; when they cover every image,
// the "auto" matcher matches each image with its spatial neighbours only (COLMAP's spatial matcher),
// otherwise with EXIF GPS when the photos carry it, otherwise in file order (sequential).
// InputError: no usable images, or "spatial" asked for without positions. ProcessingError: a COLMAP stage
// failed, or the mapper registered no or too few images (the message names the images that do not overlap).
ColmapRunReport RunColmapReconstruction(const std::string& images_dir, const std::string& work_dir,
                                        const ColmapOptions& options,
                                        const std::map<std::string, Eigen::Vector3d>& position_priors = {});

}  // namespace rivermetry
