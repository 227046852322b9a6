// Filtering of the corrected bed: PCL statistical outlier removal and moving-least-squares smoothing,
// applied to the underwater points only (dry points are never moved or removed).
//
// Guards against the measured PCL failures (shared PITFALLS): non-finite points are removed first
// (StatisticalOutlierRemoval keeps NaN as inliers), duplicates are merged on a fine grid (SOR is quadratic
// on duplicates), coordinates are shifted to a LocalFrame before the conversion to float pcl::PointXYZ,
// and MLS's silent drop of points with too few neighbours is counted (those points are kept unsmoothed or
// removed, as configured).
#pragma once

#include <cstddef>
#include <vector>

#include "core/config.h"
#include "core/point_cloud.h"

namespace rivermetry {

struct BedFilterOptions {
  // Points falling in the same cell of this grid (metres) are merged (the first one is kept); 0 = off.
  double dedup_cell_m = 1e-4;
  bool sor = true;             // statistical outlier removal
  int sor_mean_k = 8;          // neighbours for the mean distance
  double sor_std_mul = 2.0;    // points with mean distance > global mean + std_mul * std are removed
  bool mls = true;             // moving-least-squares smoothing
  double mls_radius_m = 0.1;   // search radius of the local polynomial fit
  int mls_polynomial_order = 2;
  // Points MLS cannot fit (fewer than 3 neighbours) are kept at their unsmoothed position (true) or removed.
  bool mls_keep_unfitted = true;
  int num_threads = 0;         // MLS threads (0: hardware concurrency)
  void Check() const;
};

struct BedFilterReport {
  size_t input = 0;               // points selected for filtering
  size_t non_finite_removed = 0;
  size_t duplicates_removed = 0;
  size_t sor_input = 0, sor_removed = 0;
  size_t mls_input = 0, mls_output = 0;  // points MLS returned (in) vs. fitted (out)
  size_t mls_unfitted_kept = 0, mls_unfitted_removed = 0;
  double mls_median_shift_m = 0.0, mls_max_shift_m = 0.0;
  size_t output = 0;              // filtered points left
  double seconds = 0.0;
  Json ToJson() const;
};

// Filters the points with `select[i] == true` (the underwater points) of `cloud` in place: removed points are
// deleted from every attribute, MLS moves the kept ones (adds scalar "mls_shift_m" = 3D displacement, 0 for
// points not moved). Points with select false are untouched. `select` is updated to the new point order.
BedFilterReport FilterBed(PointCloud* cloud, std::vector<bool>* select, const BedFilterOptions& options);

}  // namespace rivermetry
