#include <cmath>
#include <iostream>
#include <random>

#include <gtest/gtest.h>

#include "core/constants.h"
#include "core/error.h"
#include "refraction/multimedia.h"
#include "testing/refraction_synthetic.h"

namespace rivermetry {
namespace {

constexpr double kDeg = kPi / 180.0;

// Nadir images 25 m above `origin`: `strips` strips 8 m apart of 3 images 6 m apart.
std::vector<RegisteredImage> SmallGrid(const Eigen::Vector3d& origin, double k1 = 0.0, int strips = 2) {
  SurveyGridOptions o;
  o.center_xy = origin.head<2>();
  o.ground_z_m = origin.z();
  o.strips = strips;
  o.images_per_strip = 3;
  o.along_spacing_m = 6.0;
  o.strip_spacing_m = 8.0;
  o.k1 = k1;
  o.k2 = k1 != 0 ? 0.02 : 0.0;
  return MakeSurveyGrid(o);
}

CameraSet SmallNetwork(const Eigen::Vector3d& origin, double k1 = 0.0) { return CameraSet(SmallGrid(origin, k1)); }

TEST(IntersectRaysLeastSquares, RecoversTheCommonPoint) {
  const Eigen::Vector3d p(400012.25, 5600003.5, 99.1);
  std::vector<Ray> rays;
  for (const Eigen::Vector3d& o : {Eigen::Vector3d(400000, 5600000, 100), Eigen::Vector3d(400030, 5600010, 100),
                                  Eigen::Vector3d(400010, 5599980, 100)})
    rays.push_back({o, (p - o).normalized()});
  Eigen::Vector3d x;
  double rms = -1;
  ASSERT_TRUE(IntersectRaysLeastSquares(rays, &x, &rms));
  EXPECT_LT((x - p).norm(), 1e-9);
  EXPECT_LT(rms, 1e-9);
  rays.resize(1);
  EXPECT_FALSE(IntersectRaysLeastSquares(rays, &x, &rms));
  rays.push_back(rays[0]);
  rays[1].origin += Eigen::Vector3d(1e-3, 0, 0);  // parallel rays
  EXPECT_FALSE(IntersectRaysLeastSquares(rays, &x, &rms));
}

// Synthetic refracted rays (exact double pixels -> pixel ray -> Snell at the surface) meet in the true point
// to 1e-6 m, in projected-CRS coordinates and with lens distortion, from two rays and from all rays.
TEST(MultimediaTriangulation, RefractedRaysRecoverSyntheticPointTo1e6) {
  const Eigen::Vector3d origin(412000, 5654000, 100.35);
  for (double k1 : {0.0, -0.08}) {
    const CameraSet cams = SmallNetwork(origin, k1);
    const Plane water = Plane::Horizontal(origin.z());
    RefractiveIndices ind;
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-4, 4), d(0.02, 1.5);
    double worst = 0;
    for (int k = 0; k < 200; ++k) {
      const Eigen::Vector3d p = origin + Eigen::Vector3d(u(rng), u(rng), -d(rng));
      std::vector<Ray> rays;
      for (size_t c = 0; c < cams.size(); ++c) {
        Eigen::Vector2d px;
        ASSERT_TRUE(ProjectThroughSurface(cams.image(c).camera, cams.image(c).cam_from_world, p, water, ind, &px));
        const UnderwaterRay uw = RefractRayAtSurface(cams.PixelRay(c, px), water, ind, 89 * kDeg);
        ASSERT_TRUE(uw.ok());
        rays.push_back(uw.ray_in_world);
      }
      Eigen::Vector3d x;
      double rms = 1;
      ASSERT_TRUE(IntersectRaysLeastSquares(rays, &x, &rms));
      worst = std::max(worst, (x - p).norm());
      EXPECT_LT(rms, 1e-6);
      rays.resize(2);
      ASSERT_TRUE(IntersectRaysLeastSquares(rays, &x, &rms));
      worst = std::max(worst, (x - p).norm());
    }
    EXPECT_LT(worst, 1e-6) << "k1 " << k1;
  }
}

// The same through TriangulateMultimediaPoint from PointCloud observations, whose pixels are floats
// (~2.4e-4 px rounding at x ~ 4000 px, i.e. a few micrometres on the bed).
TEST(MultimediaTriangulation, RecoversPointFromFloatObservations) {
  const Eigen::Vector3d origin(412000, 5654000, 100.35);
  for (double k1 : {0.0, -0.08}) {
    const CameraSet cams = SmallNetwork(origin, k1);
    const Plane water = Plane::Horizontal(origin.z());
    RefractiveIndices ind;
    MultimediaOptions opt;
    MultimediaScratch scratch;
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-4, 4), d(0.02, 1.5);
    for (int k = 0; k < 100; ++k) {
      const Eigen::Vector3d p = origin + Eigen::Vector3d(u(rng), u(rng), -d(rng));
      std::vector<Observation> obs = ObservePoint(p, cams, water, ind, 0.0, &rng);
      ASSERT_GE(obs.size(), 2u);
      const MultimediaPoint all = TriangulateMultimediaPoint(obs.data(), obs.size(), cams, water, ind, opt, &scratch);
      ASSERT_TRUE(all.ok()) << ToString(all.status);
      EXPECT_LT((all.point_in_world - p).norm(), 2e-5) << "k1 " << k1;
      EXPECT_EQ(all.ray_count, static_cast<int>(obs.size()));
      EXPECT_LT(all.rms_ray_distance_m, 2e-5);
      const MultimediaPoint two = TriangulateMultimediaPoint(obs.data(), 2, cams, water, ind, opt, &scratch);
      ASSERT_TRUE(two.ok());
      EXPECT_LT((two.point_in_world - p).norm(), 5e-5);
      // Ignoring refraction (ordinary triangulation) puts the point too high: the apparent depth is ~3/4.
      Eigen::Vector3d apparent;
      ASSERT_TRUE(TriangulateApparentPoint(obs.data(), obs.size(), cams, &apparent));
      const double ratio = (origin.z() - apparent.z()) / (origin.z() - p.z());
      EXPECT_GT(ratio, 0.6);
      EXPECT_LT(ratio, 0.78);
    }
  }
}

TEST(MultimediaTriangulation, RejectsGrazingRaysUnknownImagesAndTooFewRays) {
  const Eigen::Vector3d origin(0, 0, 10);
  const CameraSet cams = SmallNetwork(origin);
  const Plane water = Plane::Horizontal(origin.z());
  RefractiveIndices ind;
  MultimediaScratch scratch;
  std::mt19937 rng(1);
  const Eigen::Vector3d p = origin + Eigen::Vector3d(1, 1, -0.5);
  std::vector<Observation> obs = ObservePoint(p, cams, water, ind, 0.0, &rng);
  ASSERT_GE(obs.size(), 4u);
  MultimediaOptions opt;
  opt.max_incidence_deg = 1.0;  // every ray is steeper than that from nadir except none
  MultimediaPoint r = TriangulateMultimediaPoint(obs.data(), obs.size(), cams, water, ind, opt, &scratch);
  EXPECT_EQ(r.status, MultimediaStatus::kTooFewRays);
  EXPECT_EQ(r.rejected_grazing, static_cast<int>(obs.size()));
  opt = MultimediaOptions();
  std::vector<Observation> unknown = obs;
  for (auto& o : unknown) o.image_id += 1000;
  r = TriangulateMultimediaPoint(unknown.data(), unknown.size(), cams, water, ind, opt, &scratch);
  EXPECT_EQ(r.status, MultimediaStatus::kTooFewRays);
  EXPECT_EQ(r.rejected_unknown_image, static_cast<int>(obs.size()));
  r = TriangulateMultimediaPoint(obs.data(), 1, cams, water, ind, opt, &scratch);
  EXPECT_EQ(r.status, MultimediaStatus::kTooFewRays);
  r = TriangulateMultimediaPoint(obs.data(), 0, cams, water, ind, opt, &scratch);
  EXPECT_EQ(r.status, MultimediaStatus::kNoObservations);
  // The same observation twice: zero triangulation angle.
  std::vector<Observation> same = {obs[0], obs[0]};
  r = TriangulateMultimediaPoint(same.data(), same.size(), cams, water, ind, opt, &scratch);
  EXPECT_EQ(r.status, MultimediaStatus::kDegenerate);
  // A dry point's observations (no refraction) triangulated through a surface above it meet above it? No:
  // observations of a point 1 m ABOVE the water give refracted rays meeting above the surface.
  const Eigen::Vector3d dry = origin + Eigen::Vector3d(1, 1, 1.0);
  std::vector<Observation> dry_obs = ObservePoint(dry, cams, water, ind, 0.0, &rng);
  r = TriangulateMultimediaPoint(dry_obs.data(), dry_obs.size(), cams, water, ind, opt, &scratch);
  EXPECT_EQ(r.status, MultimediaStatus::kAboveSurface);
  opt.max_incidence_deg = 95;
  EXPECT_THROW(opt.Check(), InputError);
}

TEST(MultimediaTriangulation, CeresRefinementIsConsistentAndReducesReprojectionError) {
  const Eigen::Vector3d origin(412000, 5654000, 100.35);
  const CameraSet cams = SmallNetwork(origin, -0.05);
  const Plane water = Plane::Horizontal(origin.z());
  RefractiveIndices ind;
  MultimediaScratch scratch;
  std::mt19937 rng(9);
  MultimediaOptions closed, refined;
  closed.compute_reprojection_error = true;
  refined.refine_reprojection = true;
  const Eigen::Vector3d p = origin + Eigen::Vector3d(0.5, -1.0, -0.8);
  // Noise-free: the refinement stays at the exact point.
  std::vector<Observation> exact = ObservePoint(p, cams, water, ind, 0.0, &rng);
  const MultimediaPoint r0 = TriangulateMultimediaPoint(exact.data(), exact.size(), cams, water, ind, refined, &scratch);
  ASSERT_TRUE(r0.ok());
  EXPECT_LT((r0.point_in_world - p).norm(), 1e-6);
  EXPECT_LT(r0.reprojection_rms_px, 1e-3);
  // Noisy: the refined point has a reprojection error no larger than the closed form's.
  int better_or_equal = 0;
  double sum_closed = 0, sum_refined = 0;
  for (int k = 0; k < 20; ++k) {
    std::vector<Observation> noisy = ObservePoint(p, cams, water, ind, 0.5, &rng);
    const MultimediaPoint a = TriangulateMultimediaPoint(noisy.data(), noisy.size(), cams, water, ind, closed, &scratch);
    const MultimediaPoint b = TriangulateMultimediaPoint(noisy.data(), noisy.size(), cams, water, ind, refined, &scratch);
    ASSERT_TRUE(a.ok());
    ASSERT_TRUE(b.ok());
    EXPECT_LT((b.point_in_world - p).norm(), 0.02);
    better_or_equal += b.reprojection_rms_px <= a.reprojection_rms_px + 1e-9;
    sum_closed += a.reprojection_rms_px;
    sum_refined += b.reprojection_rms_px;
  }
  EXPECT_EQ(better_or_equal, 20);
  EXPECT_LE(sum_refined, sum_closed);
  // The closed form minimises distances in object space, not pixels, so with cameras at very different
  // distances (here 3 m and 60 m above the water) the refinement lowers the reprojection error measurably.
  std::vector<RegisteredImage> mixed;
  for (int k = 0; k < 4; ++k) {
    RegisteredImage im = cams.image(k);
    const double height = k % 2 == 0 ? 3.0 : 60.0;
    const Eigen::Vector3d c = CameraCenterInWorld(im.cam_from_world);
    const Eigen::Vector3d c_new(p.x() + (k < 2 ? -1.0 : 1.5) * (height / 10.0), p.y() + 0.3 * k, origin.z() + height);
    im.cam_from_world.translation = -(im.cam_from_world.rotation * c_new);
    (void)c;
    mixed.push_back(im);
  }
  const CameraSet mixed_set(mixed);
  double mixed_closed = 0, mixed_refined = 0;
  for (int k = 0; k < 20; ++k) {
    std::vector<Observation> noisy = ObservePoint(p, mixed_set, water, ind, 0.5, &rng);
    ASSERT_GE(noisy.size(), 3u);
    const MultimediaPoint a = TriangulateMultimediaPoint(noisy.data(), noisy.size(), mixed_set, water, ind, closed, &scratch);
    const MultimediaPoint b = TriangulateMultimediaPoint(noisy.data(), noisy.size(), mixed_set, water, ind, refined, &scratch);
    ASSERT_TRUE(a.ok());
    ASSERT_TRUE(b.ok());
    mixed_closed += a.reprojection_rms_px;
    mixed_refined += b.reprojection_rms_px;
  }
  std::cout << "reprojection RMS sum: closed form " << mixed_closed << " px, refined " << mixed_refined << " px\n";
  EXPECT_LT(mixed_refined, 0.95 * mixed_closed);
}

// Rays near the vertical are preferred: an oblique observation that is off (as the projection of a fused
// apparent point into an oblique photo is under water) is left out when enough near-vertical rays remain,
// and kept when the point has no other.
TEST(MultimediaTriangulation, PrefersNearVerticalRaysWhenEnoughRemain) {
  const Eigen::Vector3d origin(412000, 5654000, 100.35);
  std::vector<RegisteredImage> images = SmallGrid(origin, 0.0, 1);
  // An oblique photo 20 m to the south, 12 m above the water, looking at the block centre (~59 deg incidence).
  RegisteredImage oblique = images.front();
  oblique.image_id = 99;
  {
    const Eigen::Vector3d c = origin + Eigen::Vector3d(0, -20, 12);
    const Eigen::Vector3d z = (origin - c).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    Eigen::Matrix3d R;
    R.row(0) = x;
    R.row(1) = z.cross(x);
    R.row(2) = z;
    oblique.cam_from_world = Rigid3d::FromMatrix(R, -R * c);
  }
  images.push_back(oblique);
  const CameraSet cams(images);
  const Plane water = Plane::Horizontal(origin.z());
  RefractiveIndices ind;
  MultimediaScratch scratch;
  std::mt19937 rng(2);
  const Eigen::Vector3d p = origin + Eigen::Vector3d(0.5, -0.5, -0.6);
  std::vector<Observation> obs = ObservePoint(p, cams, water, ind, 0.0, &rng);
  ASSERT_EQ(obs.size(), 4u);
  ASSERT_EQ(obs.back().image_id, 99);
  obs.back().y += 4.0f;  // the oblique observation is 4 px off
  MultimediaOptions opt;  // preferred_max_incidence_deg 40 by default
  const MultimediaPoint preferred = TriangulateMultimediaPoint(obs.data(), obs.size(), cams, water, ind, opt, &scratch);
  ASSERT_TRUE(preferred.ok());
  EXPECT_EQ(preferred.ray_count, 3);
  EXPECT_EQ(preferred.dropped_oblique, 1);
  EXPECT_LT((preferred.point_in_world - p).norm(), 5e-5);
  opt.preferred_max_incidence_deg = 0;  // every ray up to max_incidence_deg (70)
  const MultimediaPoint all = TriangulateMultimediaPoint(obs.data(), obs.size(), cams, water, ind, opt, &scratch);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all.ray_count, 4);
  EXPECT_GT((all.point_in_world - p).norm(), 2e-3);
  // One near-vertical ray and the oblique one: the oblique ray is needed, and kept.
  opt = MultimediaOptions();
  obs.back().y -= 4.0f;
  const std::vector<Observation> two = {obs.front(), obs.back()};
  const MultimediaPoint kept = TriangulateMultimediaPoint(two.data(), two.size(), cams, water, ind, opt, &scratch);
  ASSERT_TRUE(kept.ok());
  EXPECT_EQ(kept.ray_count, 2);
  EXPECT_EQ(kept.dropped_oblique, 0);
  EXPECT_LT((kept.point_in_world - p).norm(), 5e-5);
  opt.preferred_max_incidence_deg = 95;
  EXPECT_THROW(opt.Check(), InputError);
}

}  // namespace
}  // namespace rivermetry
