// The virtual river at other stages (SceneOptions::stage_offset_m): same bed, water edges on the bed at the
// new level, exact mass conservation at the rating curve's discharge.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/simulation/trapezoid_discharge.h"
#include "simulation/scene.h"

namespace rivermetry {
namespace {

SceneOptions AtOffset(double offset_m) {
  SceneOptions o;
  o.stage_offset_m = offset_m;
  return o;
}

using testing::TrapezoidDischarge;

class Stage : public ::testing::TestWithParam<double> {};

TEST_P(Stage, FluxThroughEveryBankToBankLineIsTheRatingDischarge) {
  const VirtualRiver river(AtOffset(GetParam()));
  const double q = river.RatingDischarge(river.WaterLevel());
  EXPECT_DOUBLE_EQ(river.Discharge(), q);
  EXPECT_GT(q, 0.0);
  // The four perpendicular truth sections and the oblique one (the flux of u_n counts there).
  for (const SectionLine& line : river.TruthSections()) {
    const SectionTruth t = river.TrueSection(line);
    EXPECT_NEAR(t.discharge_m3s, q, 1e-3 * q) << line.id;
    EXPECT_NEAR(t.water_level_m, river.WaterLevel(), 0.0);
  }
  // Lines across at other stations, integrated independently (streamwise flux only: they are along n).
  for (double s : {2.3, 17.0, 38.9}) EXPECT_NEAR(TrapezoidDischarge(river, s, 4000), q, 1e-3 * q) << "s = " << s;
  // The stream function runs from 0 to Q between the edges.
  double n_lo, n_hi;
  river.WaterEdges(13.0, &n_lo, &n_hi);
  EXPECT_EQ(river.StreamFunction(13.0, n_lo), 0.0);
  EXPECT_EQ(river.StreamFunction(13.0, n_hi), q);
}

TEST_P(Stage, BedIsTheLevelZeroBedAtRandomWetAndDryPoints) {
  const VirtualRiver ref{SceneOptions{}};
  const VirtualRiver river(AtOffset(GetParam()));
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> us(-5.0, 45.0), un(-10.0, 10.0);
  int wet = 0, dry = 0;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector2d en = ref.FromRiver(us(rng), un(rng));
    EXPECT_EQ(river.BedElevation(en.x(), en.y()), ref.BedElevation(en.x(), en.y()));
    const double depth = river.Depth(en.x(), en.y());
    (depth > 0 ? wet : dry) += 1;
    // Depth is the level above the bed where wet.
    if (depth > 0) {
      EXPECT_NEAR(depth, river.WaterLevel() - river.BedElevation(en.x(), en.y()), 1e-12);
    } else {
      EXPECT_GE(river.BedElevation(en.x(), en.y()), river.WaterLevel() - 1e-12);
    }
  }
  EXPECT_GT(wet, 20);
  EXPECT_GT(dry, 20);
}

TEST_P(Stage, WaterEdgesLieOnTheBedAtTheNewLevelAndDepthIsContinuous) {
  const VirtualRiver river(AtOffset(GetParam()));
  const double level = river.WaterLevel();
  for (double s : {1.0, 9.0, 17.5, 20.0, 26.3, 33.0, 39.5}) {
    for (int side : {-1, 1}) {
      const Eigen::Vector3d edge = river.WaterEdgePoint(s, side);
      EXPECT_EQ(edge.z(), level);
      EXPECT_NEAR(river.BedElevation(edge.x(), edge.y()), level, 1e-9) << "s = " << s << " side " << side;
      const Eigen::Vector2d out_dir = side * river.AcrossDirection();
      for (double eps : {1e-3, 1e-5}) {
        const Eigen::Vector2d in = edge.head<2>() - eps * out_dir, outp = edge.head<2>() + eps * out_dir;
        EXPECT_GT(river.Depth(in.x(), in.y()), 0.0);
        EXPECT_LT(river.Depth(in.x(), in.y()), 2.0 * eps);
        EXPECT_EQ(river.Depth(outp.x(), outp.y()), 0.0);
        EXPECT_GT(river.BedElevation(outp.x(), outp.y()), level);
      }
    }
    // Depth continuity across the section (including the kinks at the level-0 edges): steps of 1 mm change
    // the depth by at most the steepest bed slope (< 1) times 1 mm.
    double n_lo, n_hi;
    river.WaterEdges(s, &n_lo, &n_hi);
    double prev = 0.0;
    for (double n = n_lo - 0.05; n <= n_hi + 0.05; n += 1e-3) {
      const Eigen::Vector2d en = river.FromRiver(s, n);
      const double d = river.Depth(en.x(), en.y());
      EXPECT_LT(std::abs(d - prev), 1e-3) << "s = " << s << " n = " << n;
      prev = d;
    }
  }
}

TEST_P(Stage, SurfaceVelocityIsManningLikeAcrossTheSection) {
  // u_s = c(s) depth^(2/3) exactly: the ratio is the same at every wet point of a cross-section.
  const VirtualRiver river(AtOffset(GetParam()));
  double n_lo, n_hi;
  river.WaterEdges(21.0, &n_lo, &n_hi);
  double c0 = -1;
  for (int i = 1; i < 20; ++i) {
    const double n = n_lo + (n_hi - n_lo) * i / 20.0;
    const Eigen::Vector2d en = river.FromRiver(21.0, n);
    const double c = river.SurfaceVelocityRiver(21.0, n).x() / std::pow(river.Depth(en.x(), en.y()), 2.0 / 3.0);
    if (c0 < 0) c0 = c;
    EXPECT_NEAR(c, c0, 1e-7 * c0);  // world coordinates round to ~1e-9 m at a northing of 5.65e6 m
  }
  // Zero on dry ground.
  const Eigen::Vector2d dry = river.FromRiver(21.0, n_hi + 0.2);
  EXPECT_EQ(river.SurfaceVelocity(dry.x(), dry.y()).norm(), 0.0);
}

TEST_P(Stage, RaysSeeTheWaterAtTheNewLevelOverFloodedBanksAndNotOverExposedBed) {
  // Vertical rays from 10 m above: through the water surface at the stage wherever the point is wet
  // (flooded bank at high stages), straight onto the bed where it is dry (exposed bed at low stages).
  const VirtualRiver river(AtOffset(GetParam()));
  const VirtualRiver ref{SceneOptions{}};
  int flooded_bank = 0, exposed_bed = 0;
  for (double s = 3.0; s < 38.0; s += 2.9) {
    double n_lo, n_hi, r_lo, r_hi;
    river.WaterEdges(s, &n_lo, &n_hi);
    ref.WaterEdges(s, &r_lo, &r_hi);
    for (double n = std::min(n_lo, r_lo) - 0.3; n <= std::max(n_hi, r_hi) + 0.3; n += 0.173) {
      const Eigen::Vector2d en = river.FromRiver(s, n);
      const double bed = river.BedElevation(en.x(), en.y());
      const TerrainHit hit = river.IntersectRay({Eigen::Vector3d(en.x(), en.y(), river.WaterLevel() + 10.0),
                                                 -Eigen::Vector3d::UnitZ()});
      ASSERT_TRUE(hit.hit);
      EXPECT_NEAR(hit.point_in_world.z(), bed, 1e-6);
      const bool wet = river.Depth(en.x(), en.y()) > 0;
      EXPECT_EQ(hit.underwater, wet) << "s = " << s << " n = " << n;
      if (wet) {
        EXPECT_NEAR(hit.water_entry_in_world.z(), river.WaterLevel(), 1e-12);
      }
      flooded_bank += wet && (n < r_lo || n > r_hi);
      exposed_bed += !wet && n > r_lo && n < r_hi;
    }
  }
  EXPECT_GT(GetParam() > 0 ? flooded_bank : exposed_bed, 10);
}

INSTANTIATE_TEST_SUITE_P(Offsets, Stage, ::testing::Values(-0.3, 0.3, 0.8));

TEST(Stage, StagePathConvergesToTheAnalyticPathAtZeroOffset) {
  // The stage path (root-found edges, quadrature of depth^(5/3)) against the level-0 analytic path.
  const VirtualRiver ref{SceneOptions{}};
  for (double offset : {-1e-7, 1e-7}) {
    const VirtualRiver river(AtOffset(offset));
    EXPECT_NEAR(river.Discharge(), ref.Discharge(), 1e-5 * ref.Discharge());
    for (double s : {4.0, 15.5, 27.0}) {
      double a_lo, a_hi, b_lo, b_hi;
      ref.WaterEdges(s, &a_lo, &a_hi);
      river.WaterEdges(s, &b_lo, &b_hi);
      EXPECT_NEAR(a_lo, b_lo, 2e-3);
      EXPECT_NEAR(a_hi, b_hi, 2e-3);
      for (int i = 1; i < 10; ++i) {
        const double n = a_lo + (a_hi - a_lo) * i / 10.0;
        const Eigen::Vector2d en = ref.FromRiver(s, n);
        EXPECT_NEAR(river.Depth(en.x(), en.y()), ref.Depth(en.x(), en.y()), 2e-7);
        EXPECT_NEAR(river.StreamFunction(s, n), ref.StreamFunction(s, n), 1e-5);
        const Eigen::Vector2d va = ref.SurfaceVelocity(en.x(), en.y()), vb = river.SurfaceVelocity(en.x(), en.y());
        EXPECT_NEAR((va - vb).norm(), 0.0, 1e-4 * va.norm() + 1e-6) << "s = " << s << " n = " << n;
      }
    }
  }
}

TEST(Stage, ZeroOffsetKeepsTheAnalyticDefinition) {
  SceneOptions o;
  const VirtualRiver river(o);
  EXPECT_EQ(river.WaterLevel(), o.water_level_m);
  EXPECT_EQ(river.Discharge(), o.discharge_m3s);
  EXPECT_EQ(river.WaterPlane().d, Plane::Horizontal(o.water_level_m).d);
}

TEST(RatingCurve, IsMonotoneZeroAtTheLowestBedPointAndPassesTheReferencePoint) {
  const SceneOptions o;
  const VirtualRiver river(o);
  EXPECT_NEAR(river.RatingDischarge(o.water_level_m), o.discharge_m3s, 1e-12 * o.discharge_m3s);
  const double h0 = river.CeaseToFlowLevel();
  // h0 is the lowest bed point of the reference section.
  const SectionLine rs = river.RatingSection();
  double lowest = 1e300;
  for (int i = 0; i <= 200000; ++i) {
    const Eigen::Vector2d p = rs.a + (rs.b - rs.a) * (i / 200000.0);
    lowest = std::min(lowest, river.BedElevation(p.x(), p.y()));
  }
  EXPECT_NEAR(h0, lowest, 1e-6);
  EXPECT_EQ(river.RatingDischarge(h0), 0.0);
  EXPECT_EQ(river.RatingDischarge(h0 - 0.1), 0.0);
  double prev = 0.0;
  for (double h = h0 + 0.01; h <= river.BankFullLevel(); h += 0.01) {
    const double q = river.RatingDischarge(h);
    EXPECT_GT(q, prev) << "h = " << h;
    prev = q;
  }
  // Also finely around the reference level, where the bed's slope jumps at the level-0 edges.
  prev = 0.0;
  for (double h = o.water_level_m - 0.01; h <= o.water_level_m + 0.01; h += 2e-4) {
    const double q = river.RatingDischarge(h);
    EXPECT_GT(q, prev) << "h = " << h;
    prev = q;
  }
  // The conveyance is the integral of depth^(5/3) over the section (independent trapezoid, 0.1 mm).
  const double level = o.water_level_m + 0.4;
  double conveyance = 0.0;
  const double len = (rs.b - rs.a).norm();
  const int m = int(len / 1e-4);
  for (int i = 0; i <= m; ++i) {
    const Eigen::Vector2d p = rs.a + (rs.b - rs.a) * (double(i) / m);
    conveyance += (i == 0 || i == m ? 0.5 : 1.0) * std::pow(std::max(0.0, level - river.BedElevation(p.x(), p.y())), 5.0 / 3.0);
  }
  conveyance *= len / m;
  EXPECT_NEAR(river.RatingDischarge(level), river.RatingCoefficient() * conveyance, 1e-6 * river.RatingDischarge(level));
  // The reference section spans the water bank to bank up to bank-full.
  const Eigen::Vector2d a = river.ToRiver(rs.a.x(), rs.a.y()), b = river.ToRiver(rs.b.x(), rs.b.y());
  EXPECT_GT(river.BedElevation(rs.a.x(), rs.a.y()), river.BankFullLevel());
  EXPECT_GT(river.BedElevation(rs.b.x(), rs.b.y()), river.BankFullLevel());
  EXPECT_NEAR(a.x(), 0.5 * o.reach_length_m, 1e-9);
  EXPECT_NEAR(b.x(), 0.5 * o.reach_length_m, 1e-9);
  // Q at a scene's stage is the curve's value; the given discharge scales the curve.
  SceneOptions high = o;
  high.stage_offset_m = 0.5;
  EXPECT_DOUBLE_EQ(VirtualRiver(high).Discharge(), river.RatingDischarge(o.water_level_m + 0.5));
  high.discharge_m3s = 3.0;
  EXPECT_NEAR(VirtualRiver(high).Discharge(), 1.5 * river.RatingDischarge(o.water_level_m + 0.5), 1e-9);
}

TEST(RatingCurve, BankFullIsWhereTheBanksStillContainTheWater) {
  const SceneOptions o;
  EXPECT_NEAR(o.BankFullOffsetM(), o.floodplain_height_m * std::sqrt(1 - 1.47 * 0.06 / 0.5) - 0.06, 1e-12);
  EXPECT_GT(o.BankFullOffsetM(), 1.0);
  EXPECT_LT(o.BankFullOffsetM(), o.floodplain_height_m - o.bank_bump_m);
  // Just below bank-full the banks still rise monotonically beyond the edges (no pond behind a hump).
  SceneOptions high = o;
  high.stage_offset_m = o.BankFullOffsetM() - 1e-3;
  const VirtualRiver river(high);
  for (double s = 0.0; s <= 40.0; s += 0.37) {
    double n_lo, n_hi;
    river.WaterEdges(s, &n_lo, &n_hi);
    for (int side : {-1, 1}) {
      double prev = river.WaterLevel();
      for (double d = 1e-3; d < 6.0; d += 0.01) {
        const Eigen::Vector2d en = river.FromRiver(s, side < 0 ? n_lo - d : n_hi + d);
        const double z = river.BedElevation(en.x(), en.y());
        EXPECT_GT(z, river.WaterLevel());
        if (z < o.water_level_m + o.BankFullOffsetM()) {
          EXPECT_GT(z, prev);
        }
        prev = z;
      }
    }
  }
}

TEST(RatingCurve, StagesOutsideTheBanksOrBelowTheBedAreInputErrorsNamingTheField) {
  for (double offset : {1.2, 1.05, -0.7, std::nan("")}) {
    SceneOptions o;
    o.stage_offset_m = offset;
    try {
      VirtualRiver river(o);
      ADD_FAILURE() << "no error for stage_offset_m = " << offset;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("stage_offset_m"), std::string::npos) << e.what();
    }
  }
  const VirtualRiver river{SceneOptions{}};
  EXPECT_THROW(river.RatingDischarge(river.BankFullLevel() + 0.01), InputError);
  EXPECT_THROW(river.RatingDischarge(std::nan("")), InputError);
}

}  // namespace
}  // namespace rivermetry
