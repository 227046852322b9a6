// The topo-bathymetric surface: a DEM (regular north-up grid) from the merged dry + corrected underwater
// cloud, GeoTIFF I/O with the CRS, and a triangulated surface mesh (CGAL 2.5D Delaunay, in surface_tin.cc).
//
// DEM layout: `cols` x `rows` cells of `cell_size_m`, row 0 at the north (top) edge, row-major. Cell (c, r)
// covers X in [x_min + c s, x_min + (c+1) s) and Y in (y_max - (r+1) s, y_max - r s]; its value belongs to
// the cell centre. A cell's value is a robust statistic (median by default) of the points falling in it.
// Empty cells inside small holes (a hole = a 4-connected set of empty cells not touching the grid border)
// are filled when the hole fits in `max_gap_fill_m`, and flagged kFilled in the mask; larger holes stay
// empty (no data), so a surface is never invented where nothing was measured.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "bathymetry/geotiff.h"
#include "core/geometry.h"
#include "core/point_cloud.h"
#include "core/options.h"

namespace rivermetry {

enum class DemCell : uint8_t {
  kEmpty = 0,     // no data
  kMeasured = 1,  // statistic of the points in the cell
  kFilled = 2,    // interpolated across a small gap
};

enum class DemStatistic { kMedian, kMean, kMin, kMax };
// "median", "mean", "min", "max" (InputError otherwise).
DemStatistic ParseDemStatistic(const std::string& name);
const char* ToString(DemStatistic s);

struct Dem {
  double x_min = 0.0;        // world X of the grid's west edge
  double y_max = 0.0;        // world Y of the grid's north edge
  double cell_size_m = 0.0;
  int cols = 0;
  int rows = 0;
  std::vector<double> z;            // cols*rows, NaN where empty
  std::vector<uint8_t> mask;        // DemCell codes
  std::vector<uint32_t> count;      // points per cell (0 for filled/empty); may be empty after reading
  int epsg = 0;                     // CRS of X, Y (0 = unknown)

  size_t Index(int c, int r) const { return static_cast<size_t>(r) * cols + c; }
  double CellCenterX(int c) const { return x_min + (c + 0.5) * cell_size_m; }
  double CellCenterY(int r) const { return y_max - (r + 0.5) * cell_size_m; }
  // Cell containing (x, y); false outside the grid.
  bool CellOf(double x, double y, int* c, int* r) const;
  // Bilinear interpolation between cell centres; nearest-cell value where a neighbour is empty; NaN
  // outside the grid or on an empty cell.
  double Sample(double x, double y) const;
  bool Valid(int c, int r) const { return mask[Index(c, r)] != static_cast<uint8_t>(DemCell::kEmpty); }
  size_t CountCells(DemCell kind) const;
};

struct DemOptions {
  double cell_size_m = 0.10;              // grid spacing
  DemStatistic statistic = DemStatistic::kMedian;  // robust per-cell statistic
  int min_points_per_cell = 1;            // cells with fewer points are empty
  double max_gap_fill_m = 0.5;            // holes whose bounding box fits in this size are filled (0: none)
  // Point classes left out (the water surface itself and underwater points that could not be corrected).
  std::vector<uint8_t> exclude_classes = {static_cast<uint8_t>(PointClass::kWater),
                                          static_cast<uint8_t>(PointClass::kUncorrected)};
  int epsg = 0;                           // CRS recorded in the DEM (GeoTIFF); 0 = unknown
  int64_t max_cells = int64_t(1) << 28;   // guard against a tiny cell size over a large extent
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (bathymetry/options.cc).
void DescribeOptions(OptionGroup g, DemOptions& o);

struct DemReport {
  size_t points_in = 0;
  size_t points_used = 0;
  size_t points_excluded_class = 0;
  size_t cells_measured = 0;
  size_t cells_filled = 0;
  size_t cells_empty = 0;
  size_t holes_filled = 0;
  size_t holes_left = 0;       // interior holes larger than max_gap_fill_m, left empty
  double seconds = 0.0;
};

// Grid aligned to multiples of the cell size. Throws InputError for an empty cloud, non-finite points or
// options; ProcessingError when no cell gets enough points.
Dem BuildDem(const PointCloud& cloud, const DemOptions& options, DemReport* report = nullptr);

// GeoTIFF (GDAL, deflate-compressed): band 1 "elevation_m" Float32 (nodata -9999), band 2 "mask" Float32
// with the DemCell codes (0 empty, 1 measured, 2 filled), north-up geotransform, CRS EPSG:dem.epsg when
// > 0 (QGIS shows the DEM in place). Throws InputError for an unknown EPSG code.
void WriteDemGeoTiff(const std::string& path, const Dem& dem);
// The DEM's grid (origin, cell size, size, CRS) as a raster without bands, for rasters on the same grid.
GeoRaster RasterGridOf(const Dem& dem);
// Reads a north-up single- or two-band GeoTIFF (nodata -> empty). Throws InputError naming the file.
Dem ReadDemGeoTiff(const std::string& path);

// First intersection of a ray with the DEM surface (bilinear), searching up to max_distance_m along the
// ray with a step of a quarter cell and refining by bisection. False when the ray misses.
bool IntersectRayDem(const Dem& dem, const Ray& ray, double max_distance_m, Eigen::Vector3d* point_in_world);

// ---- Meshes (CGAL, surface_tin.cc) ----------------------------------------------------------------------

struct TinOptions {
  // Triangles with an edge longer than this are dropped, so holes and concave outlines are not bridged.
  // For DEM meshes: in cells (1.5 keeps the grid's diagonals at sqrt(2) = 1.41 cells). For point meshes: m.
  double max_edge_cells = 1.5;
  double max_edge_m = 0.5;
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (bathymetry/options.cc).
void DescribeOptions(OptionGroup g, TinOptions& o);

struct TinReport {
  size_t vertices = 0;
  size_t faces = 0;
  size_t faces_dropped_long_edge = 0;
  double seconds = 0.0;
};

// 2.5D Delaunay triangulation of the valid DEM cell centres (measured and filled).
TriangleMesh MeshFromDem(const Dem& dem, const TinOptions& options = {}, TinReport* report = nullptr);
// 2.5D Delaunay triangulation of points (x, y unique; duplicates in plan are merged by CGAL).
TriangleMesh MeshFromPoints(const std::vector<Eigen::Vector3d>& points, const TinOptions& options = {},
                            TinReport* report = nullptr);

}  // namespace rivermetry
