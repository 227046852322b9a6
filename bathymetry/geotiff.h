// North-up GeoTIFF rasters through GDAL: the one writer of the project's grids (DEM, orthorectified frames,
// velocity grids). Bands are Byte or Float32, deflate-compressed and tiled, each with its description and an
// optional nodata value; the CRS is an EPSG code (0 = none recorded). QGIS opens them in place.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace rivermetry {

struct GeoRasterBand {
  std::string description;          // e.g. "elevation_m", "vx_m_s"
  std::vector<float> values;        // cols * rows, row 0 = north edge
  bool has_nodata = false;
  float nodata = -9999.0f;
  bool alpha = false;               // the alpha band (GDAL ColorInterp Alpha, TIFF ExtraSamples): 0 transparent
};

struct GeoRaster {
  double x_min = 0;                 // world X of the west edge
  double y_max = 0;                 // world Y of the north edge
  double cell_size_m = 0;
  int cols = 0, rows = 0;
  int epsg = 0;                     // CRS of X, Y (0: none recorded)
  bool byte_bands = false;          // write the bands as Byte (values clamped to 0..255) instead of Float32
  std::vector<GeoRasterBand> bands;
};

// Writes atomically. InputError for an inconsistent raster or an unknown EPSG code; ProcessingError when
// GDAL fails to write.
void WriteGeoTiff(const std::string& path, const GeoRaster& raster);

}  // namespace rivermetry
