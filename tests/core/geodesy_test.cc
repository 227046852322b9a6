#include "core/geodesy.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace rivermetry {
namespace {

// Published example of GeographicLib's UTMUPS documentation (Baghdad): 33.3 N, 44.4 E -> 38n 444140.54 3684706.36.
TEST(Geodesy, UtmMatchesPublishedExample) {
  const UtmCoordinate u = GeographicToUtm({33.3, 44.4, 0});
  EXPECT_EQ(u.zone, 38);
  EXPECT_TRUE(u.northern);
  EXPECT_NEAR(u.easting_m, 444140.54, 0.01);
  EXPECT_NEAR(u.northing_m, 3684706.36, 0.01);
}

// The central meridian of a zone maps to E = 500000 and the equator to N = 0 (north) / 10,000,000 (south).
TEST(Geodesy, UtmFalseOriginDefinitions) {
  const UtmCoordinate a = GeographicToUtm({0.0, 15.0, 0});  // central meridian of zone 33
  EXPECT_EQ(a.zone, 33);
  EXPECT_NEAR(a.easting_m, 500000.0, 1e-6);
  EXPECT_NEAR(a.northing_m, 0.0, 1e-6);
  const UtmCoordinate s = GeographicToUtm({-1e-9, 15.0, 0});
  EXPECT_FALSE(s.northern);
  EXPECT_NEAR(s.northing_m, 10000000.0, 1e-3);
  // Scale factor 0.9996 on the central meridian: 1 degree of latitude near the equator ~ 110574.4 m * 0.9996.
  const UtmCoordinate b = GeographicToUtm({1.0, 15.0, 0});
  EXPECT_NEAR(b.northing_m, 110574.388 * 0.9996, 0.5);
}

TEST(Geodesy, RoundTripAndForcedZone) {
  const Geographic g{51.0493, 13.7381, 112.5};  // Dresden
  const UtmCoordinate u = GeographicToUtm(g);
  EXPECT_EQ(u.zone, 33);
  const Geographic back = UtmToGeographic(u);
  EXPECT_NEAR(back.latitude_deg, g.latitude_deg, 1e-10);
  EXPECT_NEAR(back.longitude_deg, g.longitude_deg, 1e-10);
  EXPECT_DOUBLE_EQ(back.height_m, 112.5);
  const UtmCoordinate u32 = GeographicToUtm(g, 32);
  EXPECT_EQ(u32.zone, 32);
  EXPECT_GT(u32.easting_m, 800000);
  EXPECT_EQ(UtmEpsg(33, true), 32633);
  int z; bool n;
  ASSERT_TRUE(ParseUtmEpsg("EPSG:32735", &z, &n));
  EXPECT_EQ(z, 35);
  EXPECT_FALSE(n);
  EXPECT_FALSE(ParseUtmEpsg("EPSG:28992", &z, &n));
}

TEST(Geodesy, EnuShowsEarthCurvature) {
  const Geographic o{51.0, 13.7, 100.0};
  const LocalEnu enu(o);
  // 1 km due north on the ellipsoid surface height 100: up drops by d^2 / (2R) ~ 0.0785 m.
  const Geographic north{51.0 + 1000.0 / 111229.0, 13.7, 100.0};
  const Eigen::Vector3d v = enu.Forward(north);
  EXPECT_NEAR(v.x(), 0.0, 1e-6);
  EXPECT_NEAR(v.y(), 1000.0, 1.0);
  EXPECT_NEAR(v.z(), -0.0785, 0.002);
  const Geographic back = enu.Reverse(v);
  EXPECT_NEAR(back.latitude_deg, north.latitude_deg, 1e-11);
}

TEST(Geodesy, BadLatitudeIsAnInputError) {
  EXPECT_THROW(GeographicToUtm({91.0, 0, 0}), InputError);
  EXPECT_THROW(GeographicToUtm({std::nan(""), 0, 0}), InputError);
}

}  // namespace
}  // namespace rivermetry
