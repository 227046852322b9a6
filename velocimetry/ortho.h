// Orthorectification of river frames onto the water plane (LSPIV's input; a product a user can check in QGIS).
//
// A north-up grid on the water plane Z = water level (row 0 = north edge, column 0 = west edge) covers the
// water pixels of the search mask whose rays meet the plane steeper than `max_incidence_deg`. Each cell keeps
// the frame pixel (original, distorted) its centre projects to: one cv::remap per frame does the resampling.
// The default cell size is the median ground footprint of the water pixels (the image's own sampling). A coarser
// grid is faster but less accurate: on the texture-only virtual river the 90th-percentile footprint (1.7 instead of
// 0.94 cm) gave LSPIV a 5.3 % median speed error instead of 2.9 % (docs/velocimetry.md). Cells
// outside the image, outside the mask or behind the camera are invalid (0 in the frames, 0 in `valid()`).
//
// Moving camera: co-registered frames (ref_from_frame homography in undistorted pixels, as PTV uses) map each
// cell's reference pixel through the inverse homography; frames with their own pose project the cells again.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/geometry.h"
#include "core/options.h"

namespace rivermetry {

struct OrthoOptions {
  double cell_size_m = 0;             // grid spacing on the water; 0: the median ground footprint of the water pixels
  double max_incidence_deg = 80;      // water pixels whose ray is flatter to the plane's normal are left out
  int64_t max_cells = 16'000'000;     // a larger grid is an InputError that says its size and what to change
  std::vector<double> bounds;         // optional [x_min, y_min, x_max, y_max] in world (default: the mask's footprint)
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (velocimetry/options.cc).
void DescribeOptions(OptionGroup g, OrthoOptions& o);

struct OrthoGrid {
  double x_min = 0, y_max = 0, cell_size_m = 0;
  int cols = 0, rows = 0;
  double z = 0;                       // the water plane's height
  Eigen::Vector2d CellCenter(double col, double row) const {
    return {x_min + (col + 0.5) * cell_size_m, y_max - (row + 0.5) * cell_size_m};
  }
  // Fractional (col, row) of a world point (cell centres at integers).
  Eigen::Vector2d CellOf(const Eigen::Vector2d& xy) const {
    return {(xy.x() - x_min) / cell_size_m - 0.5, (y_max - xy.y()) / cell_size_m - 0.5};
  }
};

struct OrthoReport {
  OrthoGrid grid;
  int64_t cells_valid = 0;
  double footprint_median_m = 0, footprint_p10_m = 0, footprint_p90_m = 0;  // of the water pixels used
  int64_t water_pixels_sampled = 0, water_pixels_too_flat = 0;
  Json ToJson() const;
};

class Orthorectifier {
 public:
  // InputError: empty mask, no water pixel steep enough, a grid above max_cells (with its size and the cell
  // size that would fit), bounds that do not overlap the water.
  Orthorectifier(const Camera& camera, const Rigid3d& cam_from_world, double water_level_m,
                 const cv::Mat& search_mask, const OrthoOptions& options);

  const OrthoGrid& grid() const { return report_.grid; }
  const OrthoReport& report() const { return report_; }
  // CV_8U, non-zero where the cell is water seen by the (reference) camera.
  const cv::Mat& valid() const { return valid_; }

  // The frame (any type cv::remap takes) resampled onto the grid with the reference pose; invalid cells 0.
  void Rectify(const cv::Mat& frame, cv::Mat* ortho) const;
  // The same over the water only (what LSPIV reads): bands of rows are resampled between their first and last
  // water cell, the other cells are 0 — on the virtual river's bank camera a third of the grid's cells.
  void RectifyWater(const cv::Mat& frame, cv::Mat* ortho) const;
  // Cells RectifyWater resamples.
  int64_t water_span_cells() const;
  // Those spans (bands of rows, each from its first to its last water cell; every water cell is in one).
  const std::vector<cv::Rect>& water_spans() const { return water_spans_; }
  // The water spans only, packed one after the other (row-major within each span): water_span_cells() values of
  // the frame's type written to `packed` (what LSPIV keeps of each frame: a third of the grid here).
  void RectifyWaterPacked(const cv::Mat& frame, uint8_t* packed) const;
  // The water spans of an ortho frame (grid-sized, CV_8U) packed as RectifyWaterPacked writes them.
  void PackWater(const cv::Mat& ortho, uint8_t* packed) const;
  // A co-registered frame: ref_from_frame maps the frame's undistorted pixels to the reference's.
  void RectifyRegistered(const cv::Mat& frame, const Eigen::Matrix3d& ref_from_frame, cv::Mat* ortho) const;
  // A frame with its own pose.
  void RectifyWithPose(const cv::Mat& frame, const Rigid3d& cam_from_world, cv::Mat* ortho) const;

  // Frame pixel (distorted) of a world point on the plane under the reference pose; false when behind the camera.
  bool WorldToPixel(const Eigen::Vector2d& xy, Eigen::Vector2d* pixel) const;

 private:
  void Remap(const cv::Mat& frame, const cv::Mat& map_x, const cv::Mat& map_y, cv::Mat* ortho) const;
  Camera camera_;
  Rigid3d cam_from_world_;
  OrthoReport report_;
  cv::Mat valid_;
  cv::Mat map_x_, map_y_;             // CV_32F frame pixel per cell (reference pose)
  cv::Mat map_fast_, map_fast_frac_;  // the same as fixed-point maps (cv::convertMaps) for the fixed camera
  cv::Mat ref_undistorted_;           // CV_64FC2: undistorted reference pixel per cell (co-registered frames)
  std::vector<cv::Rect> water_spans_;  // per band of rows: from its first to its last water cell
};

}  // namespace rivermetry
