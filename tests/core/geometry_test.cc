#include "core/geometry.h"

#include <random>

#include <gtest/gtest.h>

#include "core/camera.h"
#include "core/constants.h"

namespace rivermetry {
namespace {

TEST(RayPlane, HitInFront) {
  Ray r{{0, 0, 10}, Eigen::Vector3d(0.6, 0, -0.8)};
  const RayPlaneHit h = IntersectRayPlane(r, Plane::Horizontal(2.0));
  ASSERT_EQ(h.status, RayPlaneStatus::kHit);
  EXPECT_NEAR(h.t, 10.0, 1e-12);
  EXPECT_NEAR(h.point.x(), 6.0, 1e-12);
  EXPECT_NEAR(h.point.z(), 2.0, 1e-12);
  EXPECT_NEAR(h.incidence_angle_rad, std::acos(0.8), 1e-12);
}

TEST(RayPlane, BehindTheOriginIsReported) {
  Ray r{{0, 0, 10}, Eigen::Vector3d(0, 0, 1)};  // looking up, water below
  const RayPlaneHit h = IntersectRayPlane(r, Plane::Horizontal(2.0));
  EXPECT_EQ(h.status, RayPlaneStatus::kBehind);
  EXPECT_FALSE(h.ok());
  EXPECT_LT(h.t, 0);
}

TEST(RayPlane, ParallelAndGrazingAreReported) {
  Ray r{{0, 0, 10}, Eigen::Vector3d(1, 0, 0)};
  EXPECT_EQ(IntersectRayPlane(r, Plane::Horizontal(2.0)).status, RayPlaneStatus::kParallel);
  Ray g{{0, 0, 10}, Eigen::Vector3d(1, 0, -0.01).normalized()};
  EXPECT_EQ(IntersectRayPlane(g, Plane::Horizontal(2.0)).status, RayPlaneStatus::kHit);
  EXPECT_EQ(IntersectRayPlane(g, Plane::Horizontal(2.0), std::cos(85.0 * kPi / 180)).status,
            RayPlaneStatus::kParallel);
}

TEST(Rigid3d, InverseAndComposition) {
  const Rigid3d a(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())), {1, -2, 3});
  const Rigid3d b(Eigen::Quaterniond(Eigen::AngleAxisd(-1.1, Eigen::Vector3d(0, 1, 0))), {0.5, 0, -7});
  const Eigen::Vector3d x(4, 5, 6);
  EXPECT_NEAR((a.Inverse().Apply(a.Apply(x)) - x).norm(), 0, 1e-12);
  EXPECT_NEAR(((a * b).Apply(x) - a.Apply(b.Apply(x))).norm(), 0, 1e-12);
}

TEST(Sim3d, UmeyamaRecoversTheSimilarity) {
  Sim3d truth;
  truth.scale = 2.5;
  truth.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, -0.4, 1).normalized()));
  truth.translation = {412000.0, 5654000.0, 100.0};
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 5);
  std::vector<Eigen::Vector3d> src, dst;
  for (int i = 0; i < 10; ++i) {
    src.emplace_back(n(rng), n(rng), n(rng));
    dst.push_back(truth.Apply(src.back()));
  }
  Sim3d est;
  ASSERT_TRUE(EstimateSim3d(src, dst, &est));
  EXPECT_NEAR(est.scale, 2.5, 1e-9);
  for (size_t i = 0; i < src.size(); ++i) EXPECT_NEAR((est.Apply(src[i]) - dst[i]).norm(), 0, 1e-6);
  const Eigen::Vector3d p(1, 2, 3);
  EXPECT_NEAR((est.Inverse().Apply(est.Apply(p)) - p).norm(), 0, 1e-9);
}

TEST(Sim3d, CollinearOrTooFewPointsAreDegenerate) {
  std::vector<Eigen::Vector3d> src = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}};
  Sim3d est;
  EXPECT_FALSE(EstimateSim3d(src, src, &est));
  EXPECT_FALSE(EstimateSim3d({{0, 0, 0}, {1, 0, 0}}, {{0, 0, 0}, {1, 0, 0}}, &est));
}

TEST(Sim3d, TransformPoseKeepsProjections) {
  Camera cam;
  cam.width = 640; cam.height = 480; cam.fx = cam.fy = 500; cam.cx = 319.5; cam.cy = 239.5;
  const Rigid3d cam_from_old(Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX())), {0.1, 0.2, 3});
  Sim3d new_from_old;
  new_from_old.scale = 3.0;
  new_from_old.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()));
  new_from_old.translation = {100, 200, 300};
  const Rigid3d cam_from_new = new_from_old.TransformPose(cam_from_old);
  const Eigen::Vector3d p_old(0.3, -0.2, 1.0);
  const Eigen::Vector2d a = cam.Project(cam_from_old.Apply(p_old));
  const Eigen::Vector2d b = cam.Project(cam_from_new.Apply(new_from_old.Apply(p_old)));
  EXPECT_NEAR((a - b).norm(), 0, 1e-9);
}

TEST(TriangulateRays, IntersectsExactRaysAndRejectsParallel) {
  const Eigen::Vector3d X(3, -1, 2);
  std::vector<Ray> rays;
  for (const Eigen::Vector3d& o : {Eigen::Vector3d(0, 0, 10), Eigen::Vector3d(5, 0, 10), Eigen::Vector3d(0, 4, 9)})
    rays.push_back({o, (X - o).normalized()});
  Eigen::Vector3d p;
  double rms = 1;
  ASSERT_TRUE(TriangulateRays(rays, &p, &rms));
  EXPECT_NEAR((p - X).norm(), 0, 1e-9);
  EXPECT_NEAR(rms, 0, 1e-9);
  std::vector<Ray> par = {{{0, 0, 0}, {0, 0, 1}}, {{1, 0, 0}, {0, 0, 1}}};
  EXPECT_FALSE(TriangulateRays(par, &p));
  EXPECT_FALSE(TriangulateRays({rays[0]}, &p));
}

TEST(PixelRay, GoesThroughTheProjectedPoint) {
  Camera cam;
  cam.width = 640; cam.height = 480; cam.fx = cam.fy = 500; cam.cx = 319.5; cam.cy = 239.5; cam.k1 = -0.1;
  const Rigid3d cam_from_world(Eigen::Quaterniond(Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX())), {-412000, 5654000, 130});
  const Eigen::Vector3d X(412001.0, 5654002.0, 100.0);
  const Eigen::Vector2d px = cam.Project(cam_from_world.Apply(X));
  ASSERT_TRUE(cam.IsInImage(px));
  const Ray r = PixelRayInWorld(cam, cam_from_world, px);
  const Eigen::Vector3d v = X - r.origin;
  EXPECT_NEAR((v - r.direction * r.direction.dot(v)).norm(), 0, 1e-6);
  EXPECT_GT(r.direction.dot(v), 0);
}

}  // namespace
}  // namespace rivermetry
