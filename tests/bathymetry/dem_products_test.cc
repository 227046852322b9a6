#include "bathymetry/dem_products.h"

#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "bathymetry/surface.h"
#include "core/config.h"
#include "core/constants.h"
#include "core/error.h"
#include "core/file_util.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

// A planar DEM z = 100 + gx * (x - x_min) + gy * (y - y_min), 50 x 40 cells of 1 m, EPSG:32633.
Dem PlaneDem(double gx, double gy) {
  Dem d;
  d.x_min = 412000;
  d.y_max = 5654040;
  d.cell_size_m = 1.0;
  d.cols = 50;
  d.rows = 40;
  d.epsg = 32633;
  d.z.resize(size_t(d.cols) * d.rows);
  d.mask.assign(d.z.size(), uint8_t(DemCell::kMeasured));
  for (int r = 0; r < d.rows; ++r)
    for (int c = 0; c < d.cols; ++c)
      d.z[d.Index(c, r)] = 100 + gx * (d.CellCenterX(c) - d.x_min) + gy * (d.CellCenterY(r) - (d.y_max - d.rows));
  return d;
}

// GDAL's hillshade of a plane against the Lambertian formula it implements: 1 + 254 (cos(zenith) cos(slope) +
// sin(zenith) sin(slope) cos(azimuth - aspect)), light from 315 deg at 45 deg. A slope rising to the east faces
// west (aspect 270: 45 deg from the light), one rising to the north faces south (135 deg from it): this also
// checks that the GeoTIFF is read north up.
TEST(DemProducts, HillshadeOfPlanesMatchesTheLambertianFormula) {
  const double g = 0.2, slope = std::atan(g), zen = 45 * kDegToRad;
  auto expected = [&](double aspect_deg) {
    const double c = std::cos(zen) * std::cos(slope) +
                     std::sin(zen) * std::sin(slope) * std::cos((315 - aspect_deg) * kDegToRad);
    return 1 + 254 * c;
  };
  for (const auto& [gx, gy, aspect] : {std::tuple{g, 0.0, 270.0}, std::tuple{0.0, g, 180.0}}) {
    const std::string dir = testing::TempDir(fmt::format("dem_products_{}", aspect));
    WriteDemGeoTiff(dir + "/dem.tif", PlaneDem(gx, gy));
    const DemProductsReport r = WriteDemProducts(dir + "/dem.tif", dir, DemProductsOptions{});
    EXPECT_TRUE(FileExists(r.hillshade_png));
    EXPECT_FALSE(FileExists(r.hillshade_png + ".aux.xml"));
    const Dem hs = ReadDemGeoTiff(r.hillshade_tif);
    ASSERT_EQ(hs.cols, 50);
    ASSERT_EQ(hs.rows, 40);
    EXPECT_EQ(hs.epsg, 32633);
    const double centre = hs.z[hs.Index(25, 20)];
    std::cout << "hillshade of a plane facing " << aspect << " deg: " << centre << " (formula " << expected(aspect)
              << ")\n";
    EXPECT_NEAR(centre, expected(aspect), 1.0);  // GDAL writes bytes: 202 and 152 here
  }
}

// Contours of the plane rising 0.2 m per metre eastwards, 100.1 ... 109.9 m at the cell centres: the automatic
// interval is 1 m (about 10 over the relief), so 9 lines at 101 ... 109 m, each north-south at x = 5 (z - 100)
// m from the grid's west edge (linear interpolation of a plane: exact but for the DEM's Float32 values).
TEST(DemProducts, ContoursOfAPlaneAtTheNiceInterval) {
  const std::string dir = testing::TempDir("dem_products_contours");
  WriteDemGeoTiff(dir + "/dem.tif", PlaneDem(0.2, 0.0));
  const DemProductsReport r = WriteDemProducts(dir + "/dem.tif", dir, DemProductsOptions{});
  EXPECT_DOUBLE_EQ(r.contour_interval_m, 1.0);
  EXPECT_EQ(r.contour_lines, 9);
  const Json j = LoadJsonFile(r.contours_geojson);
  ASSERT_EQ(j["features"].size(), 9u);
  std::set<int> levels;
  for (const auto& f : j["features"]) {
    const double z = f["properties"]["elevation_m"].get<double>();
    levels.insert(int(std::lround(z)));
    EXPECT_NEAR(z, std::round(z), 1e-9);
    for (const auto& p : f["geometry"]["coordinates"])
      EXPECT_NEAR(p[0].get<double>(), 412000 + 5 * (z - 100), 1e-4) << z;  // the DEM is Float32: 5 um
  }
  EXPECT_EQ(levels, (std::set<int>{101, 102, 103, 104, 105, 106, 107, 108, 109}));
  DemProductsOptions o;
  o.contour_interval_m = 2.5;
  EXPECT_EQ(WriteDemProducts(dir + "/dem.tif", dir, o).contour_lines, 3);  // 102.5, 105 and 107.5 m (110 > 109.9)
}

// The depth map below a water level: the plane z = 100.1 ... 109.9 m (west to east) under a level of 105 m is
// wet in its 25 western columns, 4.9 m deep at the first (105 - 100.1), nodata east of them.
TEST(DemProducts, DepthBelowTheWaterLevel) {
  const std::string dir = testing::TempDir("dem_products_depth");
  WriteDemGeoTiff(dir + "/dem.tif", PlaneDem(0.2, 0.0));
  DemProductsOptions o;
  const DemProductsReport none = WriteDemProducts(dir + "/dem.tif", dir, o);
  EXPECT_TRUE(none.depth_tif.empty());
  EXPECT_FALSE(FileExists(dir + "/depth.tif"));
  o.water_level_m = 105.0;
  const DemProductsReport r = WriteDemProducts(dir + "/dem.tif", dir, o);
  EXPECT_EQ(r.wet_cells, 25 * 40);
  EXPECT_NEAR(r.max_depth_m, 4.9, 1e-5);
  const Dem depth = ReadDemGeoTiff(r.depth_tif);
  EXPECT_EQ(depth.epsg, 32633);
  for (int row : {0, 39})
    for (int c = 0; c < 50; ++c) {
      const double v = depth.z[depth.Index(c, row)];
      if (c < 25) EXPECT_NEAR(v, 105 - (100 + 0.2 * (c + 0.5)), 1e-5) << c;
      else EXPECT_FALSE(std::isfinite(v)) << c << " " << v;
    }
}

TEST(DemProducts, BadInputIsNamed) {
  const std::string dir = testing::TempDir("dem_products_bad");
  try {
    WriteDemProducts(dir + "/missing.tif", dir, DemProductsOptions{});
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.tif"), std::string::npos) << e.what();
  }
  DemProductsOptions o;
  o.hillshade_altitude_deg = 0;
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace rivermetry
