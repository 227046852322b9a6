#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/constants.h"
#include "core/error.h"
#include "refraction/snell.h"

namespace rivermetry {
namespace {

constexpr double kDeg = kPi / 180.0;

Eigen::Vector3d DownwardAtIncidence(double incidence_rad, double azimuth_rad) {
  return Eigen::Vector3d(std::sin(incidence_rad) * std::cos(azimuth_rad), std::sin(incidence_rad) * std::sin(azimuth_rad),
                         -std::cos(incidence_rad));
}

TEST(SnellRefraction, NormalIncidenceIsUnchanged) {
  Eigen::Vector3d t;
  ASSERT_TRUE(SnellRefract(Eigen::Vector3d(0, 0, -1), Eigen::Vector3d::UnitZ(), 1.0, 1.333, &t));
  EXPECT_NEAR((t - Eigen::Vector3d(0, 0, -1)).norm(), 0.0, 1e-15);
  RefractiveIndices ind;
  Ray air{Eigen::Vector3d(3, 4, 25), Eigen::Vector3d(0, 0, -1)};
  const UnderwaterRay uw = RefractRayAtSurface(air, Plane::Horizontal(10.0), ind, 80 * kDeg);
  ASSERT_TRUE(uw.ok());
  EXPECT_NEAR((uw.ray_in_world.origin - Eigen::Vector3d(3, 4, 10)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((uw.ray_in_world.direction - Eigen::Vector3d(0, 0, -1)).norm(), 0.0, 1e-15);
  EXPECT_NEAR(uw.incidence_angle_rad, 0.0, 1e-7);
  EXPECT_NEAR(uw.refraction_angle_rad, 0.0, 1e-7);
}

// Angle pairs from n_air sin(i) = n_water sin(t): 30 deg -> 22.0301 deg, 45 -> 32.0367, 60 -> 40.5176,
// 10 -> 7.4851 (n = 1.333; values computed independently with Python's math.asin).
TEST(SnellRefraction, KnownAnglePairs) {
  const double cases[][2] = {{30.0, 22.030109}, {45.0, 32.036723}, {60.0, 40.517591}, {10.0, 7.485120}};
  for (const auto& c : cases) {
    for (double az : {0.0, 1.0, 2.5, -2.0}) {
      Eigen::Vector3d t;
      ASSERT_TRUE(SnellRefract(DownwardAtIncidence(c[0] * kDeg, az), Eigen::Vector3d::UnitZ(), 1.0, 1.333, &t));
      EXPECT_NEAR(t.norm(), 1.0, 1e-14);
      const double t_deg = std::acos(-t.z()) / kDeg;
      EXPECT_NEAR(t_deg, c[1], 1e-6) << "incidence " << c[0];
      // Snell holds exactly and the refracted ray stays in the plane of incidence (same azimuth).
      EXPECT_NEAR(std::sin(c[0] * kDeg), 1.333 * std::sin(std::acos(-t.z())), 1e-13);
      EXPECT_NEAR(std::atan2(t.y(), t.x()), az, 1e-12);
    }
  }
}

TEST(SnellRefraction, TotalInternalReflectionImpossibleFromAir) {
  for (double deg = 0.0; deg < 90.0; deg += 0.5) {
    Eigen::Vector3d t;
    EXPECT_TRUE(SnellRefract(DownwardAtIncidence(deg * kDeg, 0.3), Eigen::Vector3d::UnitZ(), 1.0, 1.333, &t));
    EXPECT_LT(std::acos(-t.z()), std::asin(1.0 / 1.333) + 1e-12);  // never past the critical angle
  }
  // From water into air it does happen past the critical angle (48.6 deg).
  Eigen::Vector3d up_t;
  const double critical = std::asin(1.0 / 1.333);
  Eigen::Vector3d up(std::sin(critical + 0.01), 0, std::cos(critical + 0.01));
  EXPECT_FALSE(SnellRefract(up, -Eigen::Vector3d::UnitZ(), 1.333, 1.0, &up_t));
  Eigen::Vector3d up2(std::sin(critical - 0.01), 0, std::cos(critical - 0.01));
  EXPECT_TRUE(SnellRefract(up2, -Eigen::Vector3d::UnitZ(), 1.333, 1.0, &up_t));
}

TEST(SnellRefraction, ReversibleLightPath) {
  // Refracting air->water then reversing the water ray water->air gives back the reversed air ray.
  Eigen::Vector3d t, back;
  const Eigen::Vector3d d = DownwardAtIncidence(37 * kDeg, 0.7);
  ASSERT_TRUE(SnellRefract(d, Eigen::Vector3d::UnitZ(), 1.0, 1.333, &t));
  ASSERT_TRUE(SnellRefract(-t, -Eigen::Vector3d::UnitZ(), 1.333, 1.0, &back));
  EXPECT_NEAR((back + d).norm(), 0.0, 1e-14);
}

TEST(SnellRefraction, GrazingAndBadRaysRejected) {
  RefractiveIndices ind;
  const Plane water = Plane::Horizontal(0.0);
  Ray grazing{Eigen::Vector3d(0, 0, 10), DownwardAtIncidence(80 * kDeg, 0)};
  EXPECT_EQ(RefractRayAtSurface(grazing, water, ind, 75 * kDeg).status, SurfaceRayStatus::kGrazing);
  EXPECT_TRUE(RefractRayAtSurface(grazing, water, ind, 85 * kDeg).ok());
  Ray upward{Eigen::Vector3d(0, 0, 10), Eigen::Vector3d(0, 0, 1)};
  EXPECT_EQ(RefractRayAtSurface(upward, water, ind, 85 * kDeg).status, SurfaceRayStatus::kMissesSurface);
  Ray below{Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(0, 0, -1)};
  EXPECT_EQ(RefractRayAtSurface(below, water, ind, 85 * kDeg).status, SurfaceRayStatus::kOriginBelowSurface);
}

TEST(SnellRefraction, IndicesChecked) {
  RefractiveIndices ind;
  ind.water = 0.9;
  EXPECT_THROW(ind.Check(), InputError);
  ind.water = std::nan("");
  EXPECT_THROW(ind.Check(), InputError);
  ind.water = 1.34;
  EXPECT_NO_THROW(ind.Check());
}

TEST(SurfaceEntryPoint, SatisfiesSnellAndLiesOnThePath) {
  RefractiveIndices ind;
  const Plane water = Plane::Horizontal(137.5);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-30, 30), depth(0.01, 2.0), height(5, 60);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d cam(400000 + u(rng), 5600000 + u(rng), 137.5 + height(rng));
    const Eigen::Vector3d pt(400000 + u(rng), 5600000 + u(rng), 137.5 - depth(rng));
    Eigen::Vector3d e;
    ASSERT_TRUE(SurfaceEntryPoint(cam, pt, water, ind, &e));
    EXPECT_NEAR(e.z(), 137.5, 1e-9);
    const Eigen::Vector3d a = (e - cam).normalized(), w = (pt - e).normalized();
    const double sin_a = std::hypot(a.x(), a.y()), sin_w = std::hypot(w.x(), w.y());
    // Coordinates near 5.6e6 m carry ~1e-9 m rounding: the angle error is that over the shorter leg.
    EXPECT_NEAR(sin_a, 1.333 * sin_w, 2e-9 / (pt - e).norm());
    // The refracted ray of the air ray through e passes through the point.
    const UnderwaterRay uw = RefractRayAtSurface(Ray{cam, a}, water, ind, 89.9 * kDeg);
    ASSERT_TRUE(uw.ok());
    const Eigen::Vector3d v = pt - uw.ray_in_world.origin;
    EXPECT_NEAR((v - uw.ray_in_world.direction * uw.ray_in_world.direction.dot(v)).norm(), 0.0, 1e-7);
  }
  // In a local frame the solver is exact to rounding.
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d cam(u(rng), u(rng), 137.5 + height(rng));
    const Eigen::Vector3d pt(u(rng), u(rng), 137.5 - depth(rng));
    Eigen::Vector3d e;
    ASSERT_TRUE(SurfaceEntryPoint(cam, pt, water, ind, &e));
    const Eigen::Vector3d a = (e - cam).normalized(), w = (pt - e).normalized();
    EXPECT_NEAR(std::hypot(a.x(), a.y()), 1.333 * std::hypot(w.x(), w.y()), 1e-11);
  }
  Eigen::Vector3d e;
  EXPECT_FALSE(SurfaceEntryPoint(Eigen::Vector3d(0, 0, 130), Eigen::Vector3d(0, 0, 120), water, ind, &e));
  EXPECT_FALSE(SurfaceEntryPoint(Eigen::Vector3d(0, 0, 150), Eigen::Vector3d(0, 0, 140), water, ind, &e));
}

TEST(ProjectThroughSurface, InvertsThePixelRay) {
  Camera cam;
  cam.width = 4000;
  cam.height = 3000;
  cam.fx = cam.fy = 3000;
  cam.cx = 1999.5;
  cam.cy = 1499.5;
  cam.k1 = -0.05;
  cam.k2 = 0.01;
  Eigen::Matrix3d world_from_cam;
  world_from_cam << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  const Eigen::Vector3d center(10, 20, 25);
  const Rigid3d cam_from_world = Rigid3d::FromMatrix(world_from_cam.transpose(), -world_from_cam.transpose() * center);
  const Plane water = Plane::Horizontal(0.0);
  RefractiveIndices ind;
  for (const Eigen::Vector3d& pt : {Eigen::Vector3d(10, 20, -1), Eigen::Vector3d(18, 14, -0.4), Eigen::Vector3d(1, 29, -2)}) {
    Eigen::Vector2d px;
    ASSERT_TRUE(ProjectThroughSurface(cam, cam_from_world, pt, water, ind, &px));
    const UnderwaterRay uw = RefractRayAtSurface(PixelRayInWorld(cam, cam_from_world, px), water, ind, 89 * kDeg);
    ASSERT_TRUE(uw.ok());
    const Eigen::Vector3d v = pt - uw.ray_in_world.origin;
    EXPECT_NEAR((v - uw.ray_in_world.direction * uw.ray_in_world.direction.dot(v)).norm(), 0.0, 1e-8);
  }
}

}  // namespace
}  // namespace rivermetry
