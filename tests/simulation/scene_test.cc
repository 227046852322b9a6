#include "simulation/scene.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/simulation/trapezoid_discharge.h"

namespace rivermetry {
namespace {

using testing::TrapezoidDischarge;

TEST(VirtualRiver, MassIsConservedAlongTheReach) {
  const VirtualRiver river{SceneOptions{}};
  for (double s : {0.0, 3.7, 11.2, 19.9, 28.4, 35.0, 40.0}) {
    EXPECT_NEAR(TrapezoidDischarge(river, s, 20000), 2.0, 2.0 * 2e-4) << "s = " << s;
    double n_lo, n_hi;
    river.WaterEdges(s, &n_lo, &n_hi);
    EXPECT_NEAR(river.StreamFunction(s, n_lo), 0.0, 1e-12);
    EXPECT_NEAR(river.StreamFunction(s, n_hi), 2.0, 1e-9);
  }
}

TEST(VirtualRiver, ShapeIsAsymmetricAndVariesAlongTheReach) {
  const VirtualRiver river{SceneOptions{}};
  double min_w = 1e9, max_w = 0, min_thalweg = 1, max_thalweg = 0, max_depth = 0;
  for (double s = 0; s <= 40; s += 0.5) {
    double n_lo, n_hi;
    river.WaterEdges(s, &n_lo, &n_hi);
    EXPECT_LT(n_lo, 0);
    EXPECT_GT(n_hi, 0);
    min_w = std::min(min_w, n_hi - n_lo);
    max_w = std::max(max_w, n_hi - n_lo);
    double best = 0, best_xi = 0;
    for (int i = 1; i < 400; ++i) {
      const double n = n_lo + (n_hi - n_lo) * i / 400.0;
      const Eigen::Vector2d en = river.FromRiver(s, n);
      const double d = river.Depth(en.x(), en.y());
      if (d > best) best = d, best_xi = i / 400.0;
    }
    max_depth = std::max(max_depth, best);
    min_thalweg = std::min(min_thalweg, best_xi);
    max_thalweg = std::max(max_thalweg, best_xi);
  }
  EXPECT_GT(max_w - min_w, 1.0);
  EXPECT_LT(max_w, 12.0);
  EXPECT_GT(min_w, 8.0);
  EXPECT_GT(max_thalweg - min_thalweg, 0.1);
  EXPECT_GT(max_depth, 0.85);
  EXPECT_LE(max_depth, 1.0 + 1e-12);
}

TEST(VirtualRiver, BedIsContinuousAtTheWaterEdges) {
  const VirtualRiver river{SceneOptions{}};
  for (double s : {1.0, 9.0, 17.5, 33.0}) {
    for (int side : {-1, 1}) {
      const Eigen::Vector3d edge = river.WaterEdgePoint(s, side);
      const Eigen::Vector2d out_dir = side * river.AcrossDirection();
      for (double eps : {1e-3, 1e-5}) {
        const Eigen::Vector2d in = edge.head<2>() - eps * out_dir, outp = edge.head<2>() + eps * out_dir;
        EXPECT_NEAR(river.BedElevation(in.x(), in.y()), river.WaterLevel(), 2.0 * eps);
        EXPECT_NEAR(river.BedElevation(outp.x(), outp.y()), river.WaterLevel(), 2.0 * eps);
        EXPECT_GT(river.BedElevation(outp.x(), outp.y()), river.WaterLevel());
        EXPECT_LT(river.BedElevation(in.x(), in.y()), river.WaterLevel());
      }
    }
  }
}

// IsWet decides from the water edges alone (the video renderer's per-pixel test); it must agree with
// Depth() > 0 everywhere, including within 1e-9 m of an edge, at the reference stage and at another one.
TEST(VirtualRiver, IsWetAgreesWithThePositiveDepth) {
  SceneOptions low;
  low.stage_offset_m = -0.3;
  for (const SceneOptions& so : {SceneOptions{}, low}) {
    const VirtualRiver river{so};
    size_t wet = 0, n = 0;
    for (double s = -5.0; s <= river.options().reach_length_m + 5.0; s += 0.37)
      for (double a = -0.8 * river.options().mean_width_m; a <= 0.8 * river.options().mean_width_m; a += 0.013) {
        const Eigen::Vector2d en = river.FromRiver(s, a);
        ASSERT_EQ(river.IsWet(en.x(), en.y()), river.Depth(en.x(), en.y()) > 0) << s << " " << a;
        wet += river.IsWet(en.x(), en.y());
        ++n;
      }
    EXPECT_GT(wet, n / 4);
    EXPECT_LT(wet, n);
    for (double s : {1.0, 17.5, 33.0})
      for (int side : {-1, 1})
        for (double eps : {-1e-9, 0.0, 1e-9}) {
          const Eigen::Vector3d edge = river.WaterEdgePoint(s, side);
          const Eigen::Vector2d p = edge.head<2>() + eps * side * river.AcrossDirection();
          EXPECT_EQ(river.IsWet(p.x(), p.y()), river.Depth(p.x(), p.y()) > 0) << s << " " << side << " " << eps;
        }
  }
}

TEST(VirtualRiver, VelocityIsZeroOnLandAndDownstreamInTheWater) {
  const VirtualRiver river{SceneOptions{}};
  const Eigen::Vector2d land = river.FromRiver(10.0, 8.0);
  EXPECT_EQ(river.SurfaceVelocity(land.x(), land.y()).norm(), 0.0);
  const Eigen::Vector2d mid = river.FromRiver(10.0, 0.5);
  const Eigen::Vector2d v = river.SurfaceVelocity(mid.x(), mid.y());
  EXPECT_GT(v.dot(river.FlowDirection()), 0.2);
  EXPECT_LT(v.norm(), 2.0);
}

TEST(VirtualRiver, SectionTruthMatchesIndependentIntegration) {
  const VirtualRiver river{SceneOptions{}};
  for (const SectionLine& line : river.TruthSections()) {
    const SectionTruth t = river.TrueSection(line);
    // Independent fine trapezoid of sampled profiles.
    const auto samples = river.SampleSection(line, 0.0005);
    double area = 0, q = 0, width = 0, perimeter = 0;
    for (size_t i = 1; i < samples.size(); ++i) {
      const auto& a = samples[i - 1];
      const auto& b = samples[i];
      const double dl = b.station_m - a.station_m;
      area += 0.5 * dl * (a.depth_m + b.depth_m);
      q += 0.5 * dl * river.VelocityCoefficient() *
           (a.depth_m * a.normal_velocity_m_s + b.depth_m * b.normal_velocity_m_s);
      if (a.depth_m > 0 || b.depth_m > 0) {
        width += dl;
        perimeter += std::hypot(dl, b.point_in_world.z() - a.point_in_world.z());
      }
    }
    EXPECT_NEAR(t.wetted_area_m2, area, 1e-3 * area) << line.id;
    EXPECT_NEAR(t.discharge_m3s, q, 1e-3 * q) << line.id;
    EXPECT_NEAR(t.top_width_m, width, 0.002) << line.id;
    EXPECT_NEAR(t.wetted_perimeter_m, perimeter, 0.002) << line.id;
    // Mass conservation: every bank-to-bank line carries Q, including the oblique one.
    EXPECT_NEAR(t.discharge_m3s, river.Discharge(), 1e-3 * river.Discharge()) << line.id;
    EXPECT_NEAR(t.hydraulic_radius_m, t.wetted_area_m2 / t.wetted_perimeter_m, 1e-12);
    EXPECT_GT(t.max_depth_m, t.mean_depth_m);
  }
}

TEST(VirtualRiver, LowerStageGivesSmallerSection) {
  const VirtualRiver river{SceneOptions{}};
  const SectionLine line = river.TruthSections()[1];
  const SectionTruth full = river.TrueSection(line);
  const SectionTruth low = river.TrueSection(line, river.WaterLevel() - 0.2);
  EXPECT_LT(low.wetted_area_m2, full.wetted_area_m2);
  EXPECT_LT(low.top_width_m, full.top_width_m);
  EXPECT_NEAR(low.max_depth_m, full.max_depth_m - 0.2, 1e-6);
}

TEST(SnellRefraction, NormalIncidenceIsUnchangedAndAnglesObeySnell) {
  Eigen::Vector3d r;
  ASSERT_TRUE(RefractDirection(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ(), 1.0, 1.333, &r));
  EXPECT_NEAR((r + Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-15);
  const double ti = 0.6;
  ASSERT_TRUE(RefractDirection(Eigen::Vector3d(std::sin(ti), 0, -std::cos(ti)), Eigen::Vector3d::UnitZ(), 1.0, 1.333, &r));
  EXPECT_NEAR(std::sin(ti), 1.333 * std::hypot(r.x(), r.y()), 1e-14);
  EXPECT_FALSE(RefractDirection(Eigen::Vector3d(std::sin(1.2), 0, -std::cos(1.2)), Eigen::Vector3d::UnitZ(), 1.333,
                                1.0, &r));
}

// The point on the water surface where the refracted ray from c reaches the bed point b, found
// independently by bisection on Snell's law in the vertical plane through c and b.
Eigen::Vector3d SnellSurfacePoint(const Eigen::Vector3d& c, const Eigen::Vector3d& b, double level, double n_water) {
  const Eigen::Vector2d horiz = b.head<2>() - c.head<2>();
  const double dist = horiz.norm();
  const double h_air = c.z() - level, h_water = level - b.z();
  double lo = 0, hi = dist;
  for (int i = 0; i < 200; ++i) {
    const double x = 0.5 * (lo + hi);
    const double sin_i = x / std::hypot(x, h_air);
    const double sin_t = (dist - x) / std::hypot(dist - x, h_water);
    (sin_i - n_water * sin_t < 0 ? lo : hi) = x;
  }
  const double x = 0.5 * (lo + hi);
  const Eigen::Vector2d p = c.head<2>() + x * horiz / dist;
  return {p.x(), p.y(), level};
}

TEST(VirtualRiver, RayTracingRefractsAtTheSurfaceAndHitsTheBed) {
  const VirtualRiver river{SceneOptions{}};
  const Eigen::Vector2d cxy = river.FromRiver(15.0, -12.0);
  const Eigen::Vector3d cam(cxy.x(), cxy.y(), river.WaterLevel() + 20.0);
  for (double s : {5.0, 14.0, 22.0}) {
    for (double n : {-3.0, 0.0, 2.5}) {
      const Eigen::Vector2d bxy = river.FromRiver(s, n);
      const Eigen::Vector3d bed(bxy.x(), bxy.y(), river.BedElevation(bxy.x(), bxy.y()));
      ASSERT_LT(bed.z(), river.WaterLevel());
      const Eigen::Vector3d p = SnellSurfacePoint(cam, bed, river.WaterLevel(), river.RefractiveIndex());
      Ray ray{cam, (p - cam).normalized()};
      const TerrainHit hit = river.IntersectRay(ray, true);
      ASSERT_TRUE(hit.hit);
      EXPECT_TRUE(hit.underwater);
      EXPECT_LT((hit.point_in_world - bed).norm(), 1e-3) << "s " << s << " n " << n;
      EXPECT_LT((hit.water_entry_in_world - p).norm(), 1e-9);
      const double sin_i = std::hypot(ray.direction.x(), ray.direction.y());
      const double sin_t = std::hypot(hit.direction_in_water.x(), hit.direction_in_water.y());
      EXPECT_NEAR(sin_i, river.RefractiveIndex() * sin_t, 1e-12);
      // Without refraction the ray goes deeper/further: it misses the bed point.
      const TerrainHit straight = river.IntersectRay(ray, false);
      ASSERT_TRUE(straight.hit);
      EXPECT_GT((straight.point_in_world - bed).norm(), 0.01);
    }
  }
}

TEST(VirtualRiver, RayTracingHitsLandPointsExactly) {
  const VirtualRiver river{SceneOptions{}};
  const Eigen::Vector2d cxy = river.FromRiver(20.0, 3.0);
  const Eigen::Vector3d cam(cxy.x(), cxy.y(), river.WaterLevel() + 25.0);
  const auto gcps = river.Gcps();
  ASSERT_GE(gcps.size(), 8u);
  int checks = 0;
  for (const Gcp& g : gcps) {
    checks += g.is_check;
    const TerrainHit hit = river.IntersectRay({cam, (g.point_in_world - cam).normalized()});
    ASSERT_TRUE(hit.hit);
    EXPECT_FALSE(hit.underwater);
    EXPECT_LT((hit.point_in_world - g.point_in_world).norm(), 1e-6) << g.id;
    EXPECT_GT(g.point_in_world.z(), river.WaterLevel() + 0.3);
  }
  EXPECT_EQ(checks, 2);
  // A ray to the sky misses.
  EXPECT_FALSE(river.IntersectRay({cam, Eigen::Vector3d(0, 0.1, 1).normalized()}).hit);
}

TEST(SceneOptions, CheckNamesTheField) {
  SceneOptions o;
  o.max_depth_m = -1;
  try {
    o.Check();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("max_depth_m"), std::string::npos);
  }
  SceneOptions p;
  p.velocity_coefficient = 1.5;
  EXPECT_THROW(VirtualRiver{p}, InputError);
}

}  // namespace
}  // namespace rivermetry
