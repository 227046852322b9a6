// Accuracy assessment of a dense cloud against a reference surface grid (ESRI ASCII grid, e.g. a truth DEM
// or a surveyed DTM): vertical differences of the points over dry ground, and the coverage of the dry area
// seen by two or more cameras.
#pragma once

#include <string>
#include <vector>

#include "core/point_cloud.h"
#include "sfm/camera_network.h"

namespace rivermetry {

// ESRI ASCII grid (ncols, nrows, xllcorner|xllcenter, yllcorner|yllcenter, cellsize, NODATA_value, rows from
// the north). Counts are checked against the values present.
struct AsciiGrid {
  int ncols = 0, nrows = 0;
  double x0 = 0, y0 = 0;  // centre of the lower-left cell
  double cell = 1;
  std::vector<double> values;  // row 0 = southernmost row; NaN = no data
  double At(int col, int row) const { return values[static_cast<size_t>(row) * ncols + col]; }
  // Bilinear interpolation; NaN outside or next to no-data cells.
  double Sample(double x, double y) const;
};
AsciiGrid ReadAsciiGrid(const std::string& path);

struct DenseEvaluationOptions {
  double dry_above_m = 0;     // reference surface heights above this count as dry ground
  double coverage_cell_m = 0.5;  // cell size of the coverage test
  double margin_px = 10;      // a cell centre must project this far inside an image to count as seen
  std::string coverage_png;   // if set: map of the coverage cells (green covered, red seen twice but empty,
                              // dark grey seen by fewer than two images, black wet or outside), north up
  void Check() const;
};

struct DenseEvaluation {
  size_t points_evaluated = 0;     // dense points over dry reference cells
  double median_abs_dz_m = 0, rmse_dz_m = 0, p90_abs_dz_m = 0, mean_dz_m = 0;
  size_t dry_cells_seen_twice = 0;  // coverage cells over dry ground seen by >= 2 cameras
  size_t dry_cells_covered = 0;     // of those, cells holding at least one dense point
  double coverage = 0;
  // The same over the cells seen by two or more near-nadir images (optical axis within 20 degrees of the
  // vertical): oblique photos see far ground that only they cover.
  size_t dry_cells_seen_twice_nadir = 0, dry_cells_covered_nadir = 0;
  double coverage_nadir = 0;
};

DenseEvaluation EvaluateDenseAgainstGrid(const PointCloud& cloud, const AsciiGrid& reference,
                                         const CameraNetwork& network, const DenseEvaluationOptions& options);

}  // namespace rivermetry
