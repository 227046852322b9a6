// Products of the DEM that a survey hands over, made by GDAL's own DEM utilities (no hand-written versions):
// the hillshade (GDALDEMProcessing "hillshade": Lambertian shading of the slope and aspect) as a GeoTIFF and a
// PNG of the same grid (the report's map background), and contour lines (GDALContourGenerateEx) as GeoJSON
// LineStrings with their elevation, in the DEM's CRS; with a water level, the depth map (level minus bed where
// the bed is below it) as a GeoTIFF. QGIS opens them all.
#pragma once

#include <cstdint>
#include <limits>
#include <string>

#include "core/options.h"

namespace rivermetry {

struct DemProductsOptions {
  bool enabled = true;                // write hillshade.tif, hillshade.png and contours.geojson beside dem.tif
  double hillshade_azimuth_deg = 315; // light from this azimuth (clockwise from north)
  double hillshade_altitude_deg = 45; // light this high above the horizon
  double contour_interval_m = 0;      // 0: the nice step (1, 2, 2.5, 5 x 10^k) giving about 10 contours over the
                                      // DEM's relief (2nd to 98th percentile of its cells)
  // depth.tif: water level minus bed, m, where the bed is below the level (nodata elsewhere); not written when
  // NaN. `rivermetry run` sets it from the water level stage unless given.
  double water_level_m = std::numeric_limits<double>::quiet_NaN();
  void Check() const;
};
void DescribeOptions(OptionGroup g, DemProductsOptions& o);

struct DemProductsReport {
  std::string hillshade_tif, hillshade_png, contours_geojson, depth_tif;  // depth_tif: "" without a level
  double max_depth_m = 0;
  int64_t wet_cells = 0;
  double contour_interval_m = 0;
  int contour_lines = 0;
};

// From a DEM GeoTIFF (band 1 = elevation, with its nodata). InputError for an unreadable DEM; ProcessingError
// when a GDAL utility fails.
DemProductsReport WriteDemProducts(const std::string& dem_tif, const std::string& out_dir,
                                   const DemProductsOptions& options);

}  // namespace rivermetry
