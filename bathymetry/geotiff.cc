#include "bathymetry/geotiff.h"

#include <algorithm>
#include <cmath>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include "core/error.h"
#include "core/file_util.h"

namespace rivermetry {
namespace {

std::string GdalMessage() {
  const char* m = CPLGetLastErrorMsg();
  return (m && *m) ? std::string(m) : std::string("no GDAL message");
}

}  // namespace

void WriteGeoTiff(const std::string& path, const GeoRaster& r) {
  const size_t n = size_t(std::max(0, r.cols)) * size_t(std::max(0, r.rows));
  if (r.cols <= 0 || r.rows <= 0 || r.bands.empty())
    ThrowInput("{}: raster to write is empty ({} x {}, {} bands)", path, r.cols, r.rows, r.bands.size());
  if (!(r.cell_size_m > 0) || !std::isfinite(r.x_min) || !std::isfinite(r.y_max))
    ThrowInput("{}: raster cell size {} or origin ({}, {}) is not valid", path, r.cell_size_m, r.x_min, r.y_max);
  for (const GeoRasterBand& b : r.bands)
    if (b.values.size() != n)
      ThrowInput("{}: band '{}' has {} values for {} x {} cells", path, b.description, b.values.size(), r.cols, r.rows);
  GDALAllRegister();
  OGRSpatialReference srs;
  if (r.epsg > 0 && srs.importFromEPSG(r.epsg) != OGRERR_NONE)
    ThrowInput("{}: unknown CRS EPSG:{} ({})", path, r.epsg, GdalMessage());
  GDALDriver* drv = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (!drv) ThrowProcessing("GDAL has no GTiff driver");
  AtomicFile file(path);
  char** opts = nullptr;
  opts = CSLSetNameValue(opts, "COMPRESS", "DEFLATE");
  opts = CSLSetNameValue(opts, "TILED", "YES");
  const GDALDataType type = r.byte_bands ? GDT_Byte : GDT_Float32;
  GDALDataset* ds = drv->Create(file.temp_path().c_str(), r.cols, r.rows, int(r.bands.size()), type, opts);
  CSLDestroy(opts);
  if (!ds) ThrowInput("{}: cannot create GeoTIFF ({})", path, GdalMessage());
  double gt[6] = {r.x_min, r.cell_size_m, 0.0, r.y_max, 0.0, -r.cell_size_m};
  ds->SetGeoTransform(gt);
  if (r.epsg > 0) ds->SetSpatialRef(&srs);
  CPLErr err = CE_None;
  std::vector<float> row(r.cols);
  std::vector<uint8_t> brow(r.cols);
  for (size_t k = 0; k < r.bands.size() && err == CE_None; ++k) {
    const GeoRasterBand& b = r.bands[k];
    GDALRasterBand* band = ds->GetRasterBand(int(k) + 1);
    band->SetDescription(b.description.c_str());
    if (b.has_nodata) band->SetNoDataValue(b.nodata);
    if (b.alpha) band->SetColorInterpretation(GCI_AlphaBand);
    for (int y = 0; y < r.rows && err == CE_None; ++y) {
      const float* src = b.values.data() + size_t(y) * r.cols;
      if (r.byte_bands) {
        for (int x = 0; x < r.cols; ++x)
          brow[x] = std::isfinite(src[x]) ? uint8_t(std::clamp(std::lround(src[x]), 0L, 255L)) : 0;
        err = band->RasterIO(GF_Write, 0, y, r.cols, 1, brow.data(), r.cols, 1, GDT_Byte, 0, 0);
      } else {
        std::copy(src, src + r.cols, row.begin());
        err = band->RasterIO(GF_Write, 0, y, r.cols, 1, row.data(), r.cols, 1, GDT_Float32, 0, 0);
      }
    }
  }
  GDALClose(ds);
  if (err != CE_None) ThrowProcessing("{}: writing the GeoTIFF failed ({})", path, GdalMessage());
  file.Commit();
}

}  // namespace rivermetry
