#include "bathymetry/dem_products.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include <fmt/format.h>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <cpl_string.h>
#include <gdal.h>
#include <gdal_alg.h>
#include <gdal_utils.h>
#include <ogr_api.h>
#include <ogr_srs_api.h>

#include "bathymetry/geotiff.h"
#include "bathymetry/surface.h"
#include "core/error.h"
#include "core/stats.h"
#include "core/file_util.h"

namespace rivermetry {

void DemProductsOptions::Check() const {
  RM_CHECK_OPTION(hillshade_azimuth_deg >= 0 && hillshade_azimuth_deg < 360, "dem_products.hillshade_azimuth_deg",
                  hillshade_azimuth_deg);
  RM_CHECK_OPTION(hillshade_altitude_deg > 0 && hillshade_altitude_deg <= 90, "dem_products.hillshade_altitude_deg",
                  hillshade_altitude_deg);
  RM_CHECK_OPTION(contour_interval_m >= 0 && std::isfinite(contour_interval_m), "dem_products.contour_interval_m",
                  contour_interval_m);
  RM_CHECK_OPTION(std::isnan(water_level_m) || std::isfinite(water_level_m), "dem_products.water_level_m",
                  water_level_m);
}

namespace {

std::string LastGdalError() {
  const char* m = CPLGetLastErrorMsg();
  return m && *m ? m : "no message";
}

// A CSL argument list for the GDAL utilities, freed with it.
struct Args {
  char** v = nullptr;
  Args& operator<<(const std::string& s) {
    v = CSLAddString(v, s.c_str());
    return *this;
  }
  ~Args() { CSLDestroy(v); }
};

double NiceInterval(double relief, int target) {
  if (!(relief > 0)) return 1.0;
  const double raw = relief / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * mag >= raw) return m * mag;
  return 10 * mag;
}

}  // namespace

DemProductsReport WriteDemProducts(const std::string& dem_tif, const std::string& out_dir,
                                   const DemProductsOptions& o) {
  o.Check();
  GDALAllRegister();
  GDALDatasetH dem = GDALOpen(dem_tif.c_str(), GA_ReadOnly);
  if (!dem) ThrowInput("{}: cannot open the DEM ({})", dem_tif, LastGdalError());
  struct Closer {
    GDALDatasetH d;
    ~Closer() { GDALClose(d); }
  } close_dem{dem};
  GDALRasterBandH band = GDALGetRasterBand(dem, 1);
  if (!band) ThrowInput("{}: the DEM has no band", dem_tif);
  EnsureDirectory(out_dir);
  DemProductsReport rep;

  // Hillshade (GeoTIFF), then its PNG.
  rep.hillshade_tif = JoinPath(out_dir, "hillshade.tif");
  {
    AtomicFile file(rep.hillshade_tif);
    Args a;
    a << "-of" << "GTiff" << "-co" << "COMPRESS=DEFLATE" << "-compute_edges" << "-az"
      << fmt::format("{}", o.hillshade_azimuth_deg) << "-alt" << fmt::format("{}", o.hillshade_altitude_deg);
    GDALDEMProcessingOptions* opts = GDALDEMProcessingOptionsNew(a.v, nullptr);
    int usage_error = 0;
    GDALDatasetH hs = GDALDEMProcessing(file.temp_path().c_str(), dem, "hillshade", nullptr, opts, &usage_error);
    GDALDEMProcessingOptionsFree(opts);
    if (!hs || usage_error) ThrowProcessing("{}: GDAL hillshade failed ({})", dem_tif, LastGdalError());
    GDALClose(hs);
    file.Commit();
  }
  rep.hillshade_png = JoinPath(out_dir, "hillshade.png");
  {
    GDALDatasetH hs = GDALOpen(rep.hillshade_tif.c_str(), GA_ReadOnly);
    if (!hs) ThrowProcessing("{}: cannot reopen ({})", rep.hillshade_tif, LastGdalError());
    AtomicFile file(rep.hillshade_png);
    Args a;
    a << "-of" << "PNG";
    GDALTranslateOptions* opts = GDALTranslateOptionsNew(a.v, nullptr);
    int usage_error = 0;
    GDALDatasetH png = GDALTranslate(file.temp_path().c_str(), hs, opts, &usage_error);
    GDALTranslateOptionsFree(opts);
    GDALClose(hs);
    if (!png || usage_error) ThrowProcessing("{}: GDAL PNG export failed ({})", rep.hillshade_png, LastGdalError());
    GDALClose(png);
    std::error_code ec;  // the PNG driver's sidecar: the grid is in hillshade.tif
    std::filesystem::remove(file.temp_path() + ".aux.xml", ec);
    file.Commit();
  }

  // Contours at a nice interval over the DEM's relief.
  int has_nodata = 0;
  const double nodata = GDALGetRasterNoDataValue(band, &has_nodata);
  if (o.contour_interval_m > 0) {
    rep.contour_interval_m = o.contour_interval_m;
  } else {  // the relief between the 2nd and 98th percentiles: a few outlying cells do not set the interval
    const int cols = GDALGetRasterBandXSize(band), rows = GDALGetRasterBandYSize(band);
    std::vector<float> z(size_t(cols) * rows);
    if (GDALRasterIO(band, GF_Read, 0, 0, cols, rows, z.data(), cols, rows, GDT_Float32, 0, 0) != CE_None)
      ThrowInput("{}: cannot read the elevations ({})", dem_tif, LastGdalError());
    std::vector<double> valid;
    for (float v : z)
      if (std::isfinite(v) && !(has_nodata && v == float(nodata))) valid.push_back(v);
    if (valid.empty()) ThrowInput("{}: the DEM has no elevation (every cell nodata)", dem_tif);
    rep.contour_interval_m = NiceInterval(Quantile(valid, 0.98) - Quantile(valid, 0.02), 10);
  }
  rep.contours_geojson = JoinPath(out_dir, "contours.geojson");
  {
    AtomicFile file(rep.contours_geojson);
    GDALDriverH drv = GDALGetDriverByName("GeoJSON");
    if (!drv) ThrowProcessing("GDAL has no GeoJSON driver");
    GDALDatasetH out = GDALCreate(drv, file.temp_path().c_str(), 0, 0, 0, GDT_Unknown, nullptr);
    if (!out) ThrowProcessing("{}: cannot create ({})", rep.contours_geojson, LastGdalError());
    OGRSpatialReferenceH srs = nullptr;
    if (const char* wkt = GDALGetProjectionRef(dem); wkt && *wkt) srs = OSRNewSpatialReference(wkt);
    OGRLayerH layer = GDALDatasetCreateLayer(out, "contours", srs, wkbLineString, nullptr);
    if (srs) OSRDestroySpatialReference(srs);
    if (!layer) {
      GDALClose(out);
      ThrowProcessing("{}: cannot create its layer ({})", rep.contours_geojson, LastGdalError());
    }
    OGRFieldDefnH id = OGR_Fld_Create("id", OFTInteger), elev = OGR_Fld_Create("elevation_m", OFTReal);
    OGR_L_CreateField(layer, id, TRUE);
    OGR_L_CreateField(layer, elev, TRUE);
    OGR_Fld_Destroy(id);
    OGR_Fld_Destroy(elev);
    Args a;
    a << fmt::format("LEVEL_INTERVAL={}", rep.contour_interval_m) << "ID_FIELD=0" << "ELEV_FIELD=1";
    if (has_nodata) a << fmt::format("NODATA={}", nodata);
    const CPLErr err = GDALContourGenerateEx(band, layer, a.v, nullptr, nullptr);
    GDALClose(out);
    if (err != CE_None) ThrowProcessing("{}: GDAL contours failed ({})", dem_tif, LastGdalError());
    file.Commit();
  }
  // Counted in the file written (the GeoJSON writer does not count while it writes).
  if (GDALDatasetH back = GDALOpenEx(rep.contours_geojson.c_str(), GDAL_OF_VECTOR, nullptr, nullptr, nullptr)) {
    if (OGRLayerH l = GDALDatasetGetLayer(back, 0)) rep.contour_lines = int(OGR_L_GetFeatureCount(l, TRUE));
    GDALClose(back);
  } else {
    ThrowProcessing("{}: cannot reopen ({})", rep.contours_geojson, LastGdalError());
  }
  // Depth below the water level.
  if (std::isfinite(o.water_level_m)) {
    const Dem d = ReadDemGeoTiff(dem_tif);
    GeoRaster r = RasterGridOf(d);
    GeoRasterBand b;
    b.description = "depth_m";
    b.has_nodata = true;
    b.values.assign(d.z.size(), b.nodata);
    for (size_t k = 0; k < d.z.size(); ++k)
      if (std::isfinite(d.z[k]) && d.z[k] < o.water_level_m) {
        b.values[k] = float(o.water_level_m - d.z[k]);
        rep.max_depth_m = std::max(rep.max_depth_m, o.water_level_m - d.z[k]);
        ++rep.wet_cells;
      }
    r.bands.push_back(std::move(b));
    rep.depth_tif = JoinPath(out_dir, "depth.tif");
    WriteGeoTiff(rep.depth_tif, r);
  }
  return rep;
}

}  // namespace rivermetry
