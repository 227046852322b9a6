// Search mask for particle detection: where the water surface is in the (original, distorted) frame.
//
// From a surface model (mesh or point cloud, world coordinates): the parts below the water level minus a
// buffer are projected into the image with the camera pose (with lens distortion), filled, closed
// morphologically and reduced to the largest contour (the paper's FlowVelo recipe). From a water polygon
// in world coordinates (its vertices' heights are replaced by the water level): the densified outline is
// projected and filled. Or a user's mask image (non-zero = water).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/geometry.h"
#include "core/point_cloud.h"
#include "core/options.h"

namespace rivermetry {

struct SearchMaskOptions {
  double water_level_m = 0;       // water surface height (world Z)
  double buffer_m = 0.05;         // model parts below water_level_m - buffer_m count as water
  int point_radius_px = 3;        // point clouds: each projected point paints a disc of this radius
  int closing_px = 15;            // morphological closing kernel (px, 0: none)
  bool largest_contour_only = true;
  int erode_px = 0;               // shrink the final mask (keeps templates off the banks)
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (velocimetry/options.cc).
void DescribeOptions(OptionGroup g, SearchMaskOptions& o);

struct SearchMaskReport {
  std::string source;             // "mesh", "cloud", "polygon", "image"
  int64_t elements_used = 0;      // triangles / points / polygon vertices below the level and in view
  int64_t elements_behind = 0;    // behind the camera (skipped)
  int64_t mask_pixels = 0;
  double mask_fraction = 0;       // of the image
  cv::Rect bounding_box;
};

cv::Mat MaskFromMesh(const Camera& camera, const Rigid3d& cam_from_world, const TriangleMesh& mesh,
                     const SearchMaskOptions& options, SearchMaskReport* report = nullptr);
cv::Mat MaskFromCloud(const Camera& camera, const Rigid3d& cam_from_world, const PointCloud& cloud,
                      const SearchMaskOptions& options, SearchMaskReport* report = nullptr);
// `polygon_in_world`: outline on the water (X, Y used; Z set to the water level), >= 3 vertices.
cv::Mat MaskFromWaterPolygon(const Camera& camera, const Rigid3d& cam_from_world,
                             const std::vector<Eigen::Vector2d>& polygon_in_world, const SearchMaskOptions& options,
                             SearchMaskReport* report = nullptr);
// Reads a mask image (non-zero = water); InputError when unreadable or of the wrong size.
cv::Mat ReadMaskImage(const std::string& path, int width, int height, SearchMaskReport* report = nullptr);
// Reads a polygon CSV with columns X,Y (world) in order.
std::vector<Eigen::Vector2d> ReadPolygonCsv(const std::string& path);

// Throws InputError naming `what` if the mask is empty (no water pixel).
void RequireNonEmptyMask(const cv::Mat& mask, const std::string& what);

}  // namespace rivermetry
