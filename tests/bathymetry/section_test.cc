#include "bathymetry/section.h"

#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

// Profile along the x axis from (station, z) pairs; the section line is rotated by `angle_rad` and
// shifted to projected-CRS-sized coordinates, so stations must come out unchanged.
Profile MakeProfile(const std::vector<std::pair<double, double>>& sz, double angle_rad = 0.3) {
  const Eigen::Vector2d o(642700.0, 8304200.0), u(std::cos(angle_rad), std::sin(angle_rad));
  Profile p;
  p.line.name = "test";
  p.line.start_in_world = o + u * sz.front().first;
  p.line.end_in_world = o + u * sz.back().first;
  for (const auto& [s, z] : sz) {
    const Eigen::Vector2d xy = o + u * s;
    p.points.push_back({s - sz.front().first, Eigen::Vector3d(xy.x(), xy.y(), z)});
  }
  return p;
}

// Trapezoid: bottom width b at z = 0, side slopes m (horizontal : vertical), banks up to z = top, with a
// 1 m flat berm on each side.
Profile Trapezoid(double b, double m, double top) {
  return MakeProfile({{0, top}, {1, top}, {1 + m * top, 0}, {1 + m * top + b, 0}, {1 + 2 * m * top + b, top},
                      {2 + 2 * m * top + b, top}});
}

TEST(HydraulicGeometry, RectangularChannelMatchesClosedForm) {
  const Profile p = MakeProfile({{0, 2}, {1, 2}, {1, 0}, {5, 0}, {5, 2}, {6, 2}});
  const HydraulicGeometry g = ComputeHydraulicGeometry(p, 1.5);
  EXPECT_NEAR(g.area_m2, 6.0, 1e-12);
  EXPECT_NEAR(g.top_width_m, 4.0, 1e-12);
  EXPECT_NEAR(g.wetted_perimeter_m, 7.0, 1e-12);
  EXPECT_NEAR(g.hydraulic_radius_m, 6.0 / 7.0, 1e-12);
  EXPECT_NEAR(g.mean_depth_m, 1.5, 1e-12);
  EXPECT_NEAR(g.max_depth_m, 1.5, 1e-12);
  ASSERT_EQ(g.parts.size(), 1u);
  EXPECT_EQ(g.islands, 0);
  EXPECT_TRUE(g.complete);
  EXPECT_TRUE(g.warnings.empty());
  EXPECT_NEAR(g.parts[0].from_station_m, 1.0, 1e-12);
  EXPECT_NEAR(g.parts[0].to_station_m, 5.0, 1e-12);
}

TEST(HydraulicGeometry, TrapezoidalChannelMatchesClosedForm) {
  const double b = 3, m = 2, y = 0.8;
  const Profile p = Trapezoid(b, m, 1.5);
  const HydraulicGeometry g = ComputeHydraulicGeometry(p, y);
  EXPECT_NEAR(g.area_m2, (b + m * y) * y, 1e-12);
  EXPECT_NEAR(g.top_width_m, b + 2 * m * y, 1e-12);
  EXPECT_NEAR(g.wetted_perimeter_m, b + 2 * y * std::sqrt(1 + m * m), 1e-12);
  EXPECT_NEAR(g.max_depth_m, y, 1e-12);
  EXPECT_NEAR(WettedArea(p, y), g.area_m2, 1e-12);
}

TEST(HydraulicGeometry, VChannelMatchesClosedForm) {
  const double m = 1.5, y = 0.7;
  const Profile p = MakeProfile({{0, 2}, {m * 2, 0}, {m * 4, 2}});
  const HydraulicGeometry g = ComputeHydraulicGeometry(p, y);
  EXPECT_NEAR(g.area_m2, m * y * y, 1e-12);
  EXPECT_NEAR(g.top_width_m, 2 * m * y, 1e-12);
  EXPECT_NEAR(g.wetted_perimeter_m, 2 * y * std::sqrt(1 + m * m), 1e-12);
  EXPECT_NEAR(g.mean_depth_m, y / 2, 1e-12);
}

TEST(HydraulicGeometry, IslandSplitsTwoSubChannels) {
  // Two V channels (m = 1, depth 1 below z = 1) separated by an island at z = 1.2.
  const Profile p = MakeProfile({{0, 2}, {2, 0}, {3.2, 1.2}, {4.4, 0}, {6.4, 2}});
  const double h = 0.9;
  const HydraulicGeometry g = ComputeHydraulicGeometry(p, h);
  ASSERT_EQ(g.parts.size(), 2u);
  EXPECT_EQ(g.islands, 1);
  EXPECT_TRUE(g.complete);
  // Each V: slopes 1:1 on both sides, depth 0.9 -> A = 0.81, B = 1.8, P = 2 * 0.9 * sqrt(2).
  for (const WettedPart& w : g.parts) {
    EXPECT_NEAR(w.area_m2, 0.81, 1e-12);
    EXPECT_NEAR(w.top_width_m, 1.8, 1e-12);
    EXPECT_NEAR(w.wetted_perimeter_m, 1.8 * std::sqrt(2.0), 1e-12);
    EXPECT_FALSE(w.open_start || w.open_end);
  }
  EXPECT_NEAR(g.area_m2, 1.62, 1e-12);
  EXPECT_NEAR(g.top_width_m, 3.6, 1e-12);
  EXPECT_NEAR(g.parts[0].to_station_m, 2.9, 1e-12);
  EXPECT_NEAR(g.parts[1].from_station_m, 3.5, 1e-12);
  // Above the island: one channel.
  const HydraulicGeometry g2 = ComputeHydraulicGeometry(p, 1.5);
  EXPECT_EQ(g2.parts.size(), 1u);
  EXPECT_EQ(g2.islands, 0);
}

TEST(HydraulicGeometry, LevelBelowBedGivesZeroWithWarning) {
  const HydraulicGeometry g = ComputeHydraulicGeometry(Trapezoid(3, 2, 1.5), -0.1);
  EXPECT_EQ(g.area_m2, 0.0);
  EXPECT_EQ(g.top_width_m, 0.0);
  EXPECT_EQ(g.hydraulic_radius_m, 0.0);
  ASSERT_EQ(g.warnings.size(), 1u);
  EXPECT_NE(g.warnings[0].find("below the whole bed"), std::string::npos);
}

TEST(HydraulicGeometry, LevelAboveBanksIsFlaggedIncomplete) {
  const HydraulicGeometry g = ComputeHydraulicGeometry(Trapezoid(3, 2, 1.5), 2.0);
  EXPECT_FALSE(g.complete);
  ASSERT_EQ(g.parts.size(), 1u);
  EXPECT_TRUE(g.parts[0].open_start);
  EXPECT_TRUE(g.parts[0].open_end);
  EXPECT_EQ(g.warnings.size(), 2u);
}

TEST(HydraulicGeometry, GapInsideWaterIsNotBridged) {
  Profile p = Trapezoid(3, 2, 1.5);  // bottom from station 4 to 7
  // Remove the bottom between stations 5 and 6: the points there are replaced by a gap.
  std::vector<ProfilePoint> pts;
  for (const auto& q : p.points) pts.push_back(q);
  ProfilePoint a = pts[2], b = pts[3];
  a.station_m = 5; b.station_m = 6;
  pts.insert(pts.begin() + 3, {a, b});
  p.points = pts;
  p.gaps.push_back({5, 6});
  const double y = 0.8;
  const HydraulicGeometry g = ComputeHydraulicGeometry(p, y);
  ASSERT_EQ(g.parts.size(), 2u);
  EXPECT_FALSE(g.complete);
  EXPECT_NEAR(g.unknown_wetted_width_m, 1.0, 1e-12);
  EXPECT_NEAR(g.area_m2, (3 + 2 * y) * y - 1.0 * y, 1e-12);
  EXPECT_NEAR(g.top_width_m, 3 + 2 * 2 * y - 1.0, 1e-12);
  EXPECT_TRUE(std::isnan(p.ElevationAt(5.5)));
  EXPECT_NEAR(p.ElevationAt(4.5), 0.0, 1e-12);
}

TEST(HydraulicGeometry, SensitivityMatchesClosedForm) {
  const double b = 3, m = 2, y = 0.8;
  const Profile p = Trapezoid(b, m, 1.5);
  const auto rows = AreaSensitivity(p, y);
  ASSERT_EQ(rows.size(), 7u);
  const double a0 = (b + m * y) * y;
  for (const SensitivityRow& r : rows) {
    const double yy = y + r.delta_m;
    EXPECT_NEAR(r.area_m2, (b + m * yy) * yy, 1e-12);
    EXPECT_NEAR(r.area_change_percent, 100 * ((b + m * yy) * yy - a0) / a0, 1e-9);
  }
  EXPECT_NEAR(rows.front().delta_m, -0.03, 1e-15);
  EXPECT_NEAR(rows.back().delta_m, 0.03, 1e-15);
}

TEST(HydraulicGeometry, RejectsBadProfiles) {
  Profile p = MakeProfile({{0, 1}, {1, 0}, {2, 1}});
  EXPECT_THROW(ComputeHydraulicGeometry(p, std::nan("")), InputError);
  p.points[1].station_m = 3;
  EXPECT_THROW(ComputeHydraulicGeometry(p, 0.5), InputError);
  p.points.resize(1);
  EXPECT_THROW(ComputeHydraulicGeometry(p, 0.5), InputError);
}

TEST(SurveyProfile, ProjectsPointsOntoTheLine) {
  // A V channel surveyed along a line at 35 degrees, points listed in shuffled order, with 2 cm offsets.
  const Eigen::Vector2d o(500000, 5600000), u(std::cos(0.61), std::sin(0.61)), n(-u.y(), u.x());
  std::vector<Eigen::Vector3d> pts;
  const double st[] = {0, 4, 1, 3, 2};
  for (double s : st) {
    const Eigen::Vector2d xy = o + s * u + 0.02 * n;
    pts.emplace_back(xy.x(), xy.y(), std::abs(s - 2.0));
  }
  ProfileLine line;
  line.name = "v";
  line.start_in_world = o;
  line.end_in_world = o + 4 * u;
  const Profile p = ProfileFromSurvey(pts, line);
  ASSERT_EQ(p.points.size(), 5u);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(p.points[i].station_m, i, 1e-9);
  EXPECT_NEAR(ComputeHydraulicGeometry(p, 1.0).area_m2, 1.0, 1e-9);
  SurveyProfileOptions opt;
  opt.max_offset_m = 0.01;
  EXPECT_THROW(ProfileFromSurvey(pts, line, opt), InputError);
}

// Independent check on real surveyed points: trapezoid integration of depth over the cumulative
// horizontal distance between consecutive points, written here without the library.
double HandIntegratedArea(const std::vector<Eigen::Vector3d>& pts, double h) {
  double area = 0, s = 0;
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    const double ds = (pts[i + 1].head<2>() - pts[i].head<2>()).norm();
    const double d0 = h - pts[i].z(), d1 = h - pts[i + 1].z();
    if (d0 >= 0 && d1 >= 0) {
      area += 0.5 * (d0 + d1) * ds;
    } else if (d0 > 0 || d1 > 0) {
      const double wet = std::max(d0, d1);
      const double frac = wet / (std::abs(d0) + std::abs(d1));
      area += 0.5 * wet * frac * ds;
    }
    s += ds;
  }
  return area;
}

TEST(SurveyProfile, NgwerereAreaEqualsHandIntegration) {
  RM_REQUIRE_SHARED_DATA("ngwerere");
  for (const char* f : {"ngwerere_cross_section.csv", "ngwerere_cross_section_2.csv"}) {
    const auto pts = ReadSurveyPointsCsv(shared_data_dir + "/ngwerere/" + f);
    const Profile p = ProfileFromSurvey(pts, LineThroughEnds(pts, f));
    for (double h : {1182.2, 1182.05}) {  // pyorc's z_0, and a lower level with islands
      const double hand = HandIntegratedArea(pts, h);
      const HydraulicGeometry g = ComputeHydraulicGeometry(p, h);
      ASSERT_GT(hand, 0.0);
      EXPECT_NEAR(g.area_m2, hand, 0.005 * hand) << f << " at " << h;
      EXPECT_TRUE(g.complete) << f;
    }
  }
}

// pyorc's GeoJSON of the same surveyed points in CRS84 (lon, lat): projected to UTM 35S they must
// coincide with the CSV (EPSG:32735) and give the same wetted area.
TEST(SurveyProfile, NgwerereGeoJsonProjectsOntoTheCsvPoints) {
  RM_REQUIRE_SHARED_DATA("ngwerere");
  const std::string d = shared_data_dir + "/ngwerere/";
  const auto csv = ReadSurveyPointsCsv(d + "ngwerere_cross_section.csv");
  const auto geo = ReadSurveyPoints(d + "cross_section1.geojson", 32735);
  ASSERT_EQ(geo.size(), csv.size());
  double max_d = 0;
  for (size_t i = 0; i < csv.size(); ++i) max_d = std::max(max_d, (geo[i] - csv[i]).norm());
  EXPECT_LT(max_d, 0.01);
  const double a_csv = WettedArea(ProfileFromSurvey(csv, LineThroughEnds(csv)), 1182.2);
  const double a_geo = WettedArea(ProfileFromSurvey(geo, LineThroughEnds(geo)), 1182.2);
  EXPECT_NEAR(a_geo, a_csv, 0.005 * a_csv);
  EXPECT_THROW(ReadSurveyPoints(d + "cross_section1.geojson", 0), InputError);      // geographic, no CRS given
  EXPECT_THROW(ReadSurveyPoints(d + "cross_section1.geojson", 32633), InputError);  // wrong hemisphere
}

TEST(SectionLines, ReadsGeoJsonLineStrings) {
  const std::string dir = testing::TempDir("bathy_geojson");
  const std::string path = dir + "/lines.geojson";
  WriteFileAtomic(path, R"({"type":"FeatureCollection","features":[
    {"type":"Feature","properties":{"name":"XS1"},"geometry":{"type":"LineString","coordinates":[[0,0],[5,0.1],[10,0]]}},
    {"type":"Feature","properties":{"id":7},"geometry":{"type":"LineString","coordinates":[[1,2,3],[4,6,3]]}}]})");
  const auto lines = ReadSectionLinesGeoJson(path);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0].name, "XS1");
  EXPECT_EQ(lines[1].name, "7");
  EXPECT_NEAR(lines[0].length_m(), 10.0, 1e-12);
  EXPECT_NEAR(lines[1].length_m(), 5.0, 1e-12);
  EXPECT_THROW(ReadSectionLinesGeoJson(path, 0.05), InputError);  // the first line bends by 0.1 m
  WriteFileAtomic(path, R"({"type":"Point","coordinates":[1,2]})");
  EXPECT_THROW(ReadSectionLinesGeoJson(path), InputError);
  EXPECT_THROW(ParseSectionLine("1,2,3", "a", "--line"), InputError);
  EXPECT_NEAR(ParseSectionLine("0,0,3,4", "a", "--line").length_m(), 5.0, 1e-12);
}

TEST(SectionOutputs, ProfileCsvRoundTripKeepsGaps) {
  Profile p = MakeProfile({{0, 2}, {1, 1}, {2, 0.5}, {3, 1}, {4, 2}});
  p.gaps.push_back({1, 2});
  const std::string dir = testing::TempDir("bathy_csv");
  WriteProfileCsv(dir + "/p.csv", p);
  const Profile q = ReadProfileCsv(dir + "/p.csv");
  ASSERT_EQ(q.points.size(), p.points.size());
  ASSERT_EQ(q.gaps.size(), 1u);
  EXPECT_NEAR(q.gaps[0].from_station_m, 1.0, 1e-4);
  EXPECT_NEAR(q.gaps[0].to_station_m, 2.0, 1e-4);
  EXPECT_NEAR(WettedArea(q, 1.5), WettedArea(p, 1.5), 1e-3);
  WriteSectionPlot(dir + "/p.svg", {&p, &q}, {"a", "b"}, 1.5, "test");
  const std::string svg = ReadFileToString(dir + "/p.svg");
  EXPECT_NE(svg.find("<svg"), std::string::npos);
}

}  // namespace
}  // namespace rivermetry
