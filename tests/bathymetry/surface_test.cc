#include "bathymetry/surface.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "bathymetry/mesh_section.h"
#include "bathymetry/section.h"
#include "core/error.h"
#include "core/file_util.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

// A straight trapezoidal channel at UTM-sized coordinates: axis direction `along`, across coordinate c,
// bottom width 4 m at z = 100, side slopes 2:1 up to z = 101.5 at |c| = 5, flat banks beyond.
struct Channel {
  Eigen::Vector2d origin{642700.0, 8304200.0};
  double angle = 0.4;
  Eigen::Vector2d along() const { return {std::cos(angle), std::sin(angle)}; }
  Eigen::Vector2d across() const { return {-std::sin(angle), std::cos(angle)}; }
  double Bed(double c) const {
    const double a = std::abs(c);
    if (a <= 2) return 100.0;
    if (a <= 5) return 100.0 + (a - 2) / 2.0;
    return 101.5;
  }
  Eigen::Vector2d Xy(double s_along, double c) const { return origin + s_along * along() + c * across(); }
  // Section across the channel at `s_along`, from c = -6 to c = +6.
  ProfileLine Section(double s_along, const std::string& name = "xs") const {
    ProfileLine l;
    l.name = name;
    l.start_in_world = Xy(s_along, -6);
    l.end_in_world = Xy(s_along, 6);
    return l;
  }
  // Random points over along in [0, 10], across in [-6.5, 6.5]; points in `holes` (centre along/across,
  // radius) are left out.
  PointCloud Sample(size_t n, const std::vector<Eigen::Vector3d>& holes = {}, uint32_t seed = 7) const {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> ua(0, 10), uc(-6.5, 6.5);
    PointCloud cloud;
    while (cloud.size() < n) {
      const double a = ua(rng), c = uc(rng);
      bool skip = false;
      for (const auto& h : holes) skip |= std::hypot(a - h.x(), c - h.y()) < h.z();
      if (skip) continue;
      const Eigen::Vector2d xy = Xy(a, c);
      cloud.xyz.emplace_back(xy.x(), xy.y(), Bed(c));
    }
    return cloud;
  }
};

TEST(Dem, MedianPerCellAndGapsFilledOnlyWhenSmall) {
  const Channel ch;
  // A 0.2 m hole on the bank (filled) and a 2 m hole in the channel bed (left empty).
  const PointCloud cloud = ch.Sample(200000, {{3.0, 5.5, 0.1}, {7.0, 0.0, 1.0}});
  DemOptions opt;
  opt.cell_size_m = 0.05;
  opt.max_gap_fill_m = 0.5;
  opt.epsg = 32735;
  DemReport rep;
  const Dem dem = BuildDem(cloud, opt, &rep);
  EXPECT_EQ(rep.points_used, cloud.size());
  EXPECT_GE(rep.holes_filled, 1u);
  EXPECT_GE(rep.holes_left, 1u);
  EXPECT_GT(rep.cells_filled, 0u);
  // The big hole's centre stays empty; the small hole's centre is filled with the bank height.
  const Eigen::Vector2d big = ch.Xy(7.0, 0.0), small = ch.Xy(3.0, 5.5);
  int c, r;
  ASSERT_TRUE(dem.CellOf(big.x(), big.y(), &c, &r));
  EXPECT_EQ(dem.mask[dem.Index(c, r)], static_cast<uint8_t>(DemCell::kEmpty));
  ASSERT_TRUE(dem.CellOf(small.x(), small.y(), &c, &r));
  EXPECT_EQ(dem.mask[dem.Index(c, r)], static_cast<uint8_t>(DemCell::kFilled));
  EXPECT_NEAR(dem.z[dem.Index(c, r)], 101.5, 1e-9);
  // Measured cells on planar parts agree with the bed at the cell centre.
  double max_err = 0;
  for (int rr = 0; rr < dem.rows; ++rr)
    for (int cc = 0; cc < dem.cols; ++cc) {
      const size_t k = dem.Index(cc, rr);
      if (dem.mask[k] != 1) continue;
      const Eigen::Vector2d d = Eigen::Vector2d(dem.CellCenterX(cc), dem.CellCenterY(rr)) - ch.origin;
      const double across = d.dot(ch.across());
      const double a = std::abs(across);
      if (std::abs(a - 2) < 0.1 || std::abs(a - 5) < 0.1) continue;  // cells on a kink
      max_err = std::max(max_err, std::abs(dem.z[k] - ch.Bed(across)));
    }
  EXPECT_LT(max_err, 0.02);
}

TEST(Dem, GeoTiffRoundTripKeepsValuesMaskAndCrs) {
  const Channel ch;
  const PointCloud cloud = ch.Sample(20000, {{5.0, 0.0, 1.0}});
  DemOptions opt;
  opt.cell_size_m = 0.2;
  opt.epsg = 32735;
  const Dem dem = BuildDem(cloud, opt);
  const std::string dir = testing::TempDir("bathy_geotiff");
  WriteDemGeoTiff(dir + "/dem.tif", dem);
  const Dem back = ReadDemGeoTiff(dir + "/dem.tif");
  EXPECT_EQ(back.epsg, 32735);
  EXPECT_EQ(back.cols, dem.cols);
  EXPECT_EQ(back.rows, dem.rows);
  EXPECT_DOUBLE_EQ(back.x_min, dem.x_min);
  EXPECT_DOUBLE_EQ(back.y_max, dem.y_max);
  EXPECT_DOUBLE_EQ(back.cell_size_m, dem.cell_size_m);
  for (size_t k = 0; k < dem.z.size(); ++k) {
    ASSERT_EQ(back.mask[k], dem.mask[k]) << k;
    if (dem.mask[k]) {
      ASSERT_NEAR(back.z[k], dem.z[k], 2e-5);
    }
  }
  Dem bad = dem;
  bad.epsg = 999999;
  EXPECT_THROW(WriteDemGeoTiff(dir + "/bad.tif", bad), InputError);
  EXPECT_FALSE(FileExists(dir + "/bad.tif"));
  WriteFileAtomic(dir + "/junk.tif", "not a tiff");
  EXPECT_THROW(ReadDemGeoTiff(dir + "/junk.tif"), InputError);
}

TEST(Dem, RejectsBadInput) {
  PointCloud empty;
  EXPECT_THROW(BuildDem(empty, DemOptions()), InputError);
  PointCloud one;
  one.xyz.emplace_back(0, 0, std::nan(""));
  EXPECT_THROW(BuildDem(one, DemOptions()), InputError);
  DemOptions opt;
  opt.cell_size_m = -1;
  one.xyz[0].z() = 1;
  EXPECT_THROW(BuildDem(one, opt), InputError);
  PointCloud wide;
  wide.xyz = {{0, 0, 0}, {1e5, 1e5, 0}};
  opt.cell_size_m = 0.01;
  EXPECT_THROW(BuildDem(wide, opt), InputError);
}

TEST(Dem, RayIntersectionHitsTheBank) {
  const Channel ch;
  DemOptions opt;
  opt.cell_size_m = 0.05;
  const Dem dem = BuildDem(ch.Sample(200000), opt);
  // A camera 8 m above the far bank looks at a point on the near slope (across = -3.5, z = 100.75).
  const Eigen::Vector2d target_xy = ch.Xy(5.0, -3.5), cam_xy = ch.Xy(4.0, 6.0);
  const Eigen::Vector3d target(target_xy.x(), target_xy.y(), 100.75), cam(cam_xy.x(), cam_xy.y(), 109.5);
  Ray ray{cam, (target - cam).normalized()};
  Eigen::Vector3d hit;
  ASSERT_TRUE(IntersectRayDem(dem, ray, 100.0, &hit));
  EXPECT_LT((hit - target).norm(), 0.01);
  const TriangleMesh mesh = MeshFromDem(dem);
  MeshRayCaster caster(mesh);
  ASSERT_TRUE(caster.Intersect(ray, 100.0, &hit));
  EXPECT_LT((hit - target).norm(), 0.01);
  // Looking up into the sky misses.
  Ray up{cam, Eigen::Vector3d(0.1, 0, 1).normalized()};
  EXPECT_FALSE(IntersectRayDem(dem, up, 100.0, &hit));
  EXPECT_FALSE(caster.Intersect(up, 100.0, &hit));
}

TEST(Tin, GridTriangulationHasTwoFacesPerCell) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 11; ++i)
    for (int j = 0; j < 11; ++j) pts.emplace_back(500000 + i * 0.1 + 1e-4 * j, 5600000 + j * 0.1, 0.01 * i);
  TinOptions opt;
  opt.max_edge_m = 0.2;
  TinReport rep;
  const TriangleMesh m = MeshFromPoints(pts, opt, &rep);
  EXPECT_EQ(m.vertices.size(), 121u);
  EXPECT_EQ(m.faces.size(), 200u);
  // Counter-clockwise seen from above.
  for (const auto& f : m.faces) {
    const Eigen::Vector3d a = m.vertices[f[0]], b = m.vertices[f[1]], c = m.vertices[f[2]];
    EXPECT_GT((b - a).cross(c - a).z(), 0.0);
  }
}

TEST(MeshSection, CutMatchesTrapezoidClosedForm) {
  const Channel ch;
  DemOptions opt;
  opt.cell_size_m = 0.05;
  const Dem dem = BuildDem(ch.Sample(200000), opt);
  TinReport tr;
  const TriangleMesh mesh = MeshFromDem(dem, {}, &tr);
  EXPECT_GT(tr.faces, 80000u);
  MeshSectionCutter cutter(mesh);
  EXPECT_EQ(cutter.rejected_faces(), 0u);
  const double y = 0.8;
  for (double s : {2.0, 5.0, 8.3}) {
    SectionCutReport rep;
    const Profile p = cutter.Cut(ch.Section(s), {}, &rep);
    EXPECT_TRUE(p.gaps.empty()) << s;
    ASSERT_GE(p.points.size(), 100u);
    EXPECT_NEAR(p.points.front().station_m, 0.0, 1e-9);
    EXPECT_NEAR(p.points.back().station_m, 12.0, 1e-9);
    const HydraulicGeometry g = ComputeHydraulicGeometry(p, 100.0 + y);
    const double area = (4 + 2 * y) * y, width = 4 + 4 * y;
    EXPECT_NEAR(g.area_m2, area, 0.01 * area) << s;
    EXPECT_NEAR(g.top_width_m, width, 0.02) << s;
    EXPECT_NEAR(g.wetted_perimeter_m, 4 + 2 * y * std::sqrt(5.0), 0.05) << s;
    EXPECT_TRUE(g.complete);
  }
}

TEST(MeshSection, HolesAndMissesAreGapsNotBridged) {
  const Channel ch;
  DemOptions opt;
  opt.cell_size_m = 0.05;
  opt.max_gap_fill_m = 0.3;
  const Dem dem = BuildDem(ch.Sample(200000, {{5.0, 0.0, 1.0}}), opt);
  const TriangleMesh mesh = MeshFromDem(dem);
  MeshSectionCutter cutter(mesh);
  const Profile p = cutter.Cut(ch.Section(5.0));
  ASSERT_EQ(p.gaps.size(), 1u);
  EXPECT_NEAR(p.gaps[0].from_station_m, 5.0, 0.1);
  EXPECT_NEAR(p.gaps[0].to_station_m, 7.0, 0.1);
  const HydraulicGeometry g = ComputeHydraulicGeometry(p, 100.8);
  EXPECT_FALSE(g.complete);
  EXPECT_NEAR(g.unknown_wetted_width_m, 2.0, 0.15);
  // A line far from the mesh: no points, one gap over the whole line.
  ProfileLine far;
  far.name = "far";
  far.start_in_world = ch.Xy(50, -6);
  far.end_in_world = ch.Xy(50, 6);
  const Profile q = cutter.Cut(far);
  EXPECT_TRUE(q.points.empty());
  ASSERT_EQ(q.gaps.size(), 1u);
  EXPECT_NEAR(q.gaps[0].to_station_m, 12.0, 1e-9);
  // A line longer than the mesh: gaps at both ends.
  ProfileLine longer;
  longer.start_in_world = ch.Xy(5, -8);
  longer.end_in_world = ch.Xy(5, 8);
  const Profile r = cutter.Cut(ch.Section(3.0));
  const Profile l = cutter.Cut(longer);
  EXPECT_TRUE(r.gaps.empty());
  ASSERT_GE(l.gaps.size(), 2u);
  EXPECT_NEAR(l.gaps.front().from_station_m, 0.0, 1e-9);
  EXPECT_NEAR(l.gaps.back().to_station_m, 16.0, 1e-9);
}

}  // namespace
}  // namespace rivermetry
