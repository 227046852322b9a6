// The three refraction corrections against the truth of the virtual river (simulation/scene.h): clear water,
// depths up to ~1 m, a nadir UAV block at 25 m with 0.4 px pixel noise. The observations are made with
// refraction/'s forward model and cross-checked against the virtual river's own Snell ray tracer.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "refraction/angle_correction.h"
#include "refraction/multimedia.h"
#include "simulation/scene.h"
#include "testing/refraction_synthetic.h"

namespace rivermetry {
namespace {

struct Errors {
  std::vector<double> abs_dz, rel, dz;
  void Add(double z, double z_true, double depth) {
    dz.push_back(z - z_true);
    abs_dz.push_back(std::abs(z - z_true));
    rel.push_back(std::abs(z - z_true) / depth);
  }
  static double Median(std::vector<double> v) {
    if (v.empty()) return NAN;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  }
  static double Quantile(std::vector<double> v, double q) {
    if (v.empty()) return NAN;
    std::sort(v.begin(), v.end());
    return v[static_cast<size_t>(q * (v.size() - 1))];
  }
  double MedianAbs() const { return Median(abs_dz); }
  double MedianRel() const { return Median(rel); }
  double Bias() const {
    double s = 0;
    for (double d : dz) s += d;
    return dz.empty() ? NAN : s / dz.size();
  }
  std::string Row(const std::string& name) const {
    return fmt::format("| {:<34} | {:>6} | {:>8.4f} | {:>6.2f} % | {:>8.4f} | {:>+8.4f} |", name, dz.size(), MedianAbs(),
                       100 * MedianRel(), Quantile(abs_dz, 0.95), Bias());
  }
};

CameraSet RiverSurvey(const VirtualRiver& river, unsigned seed) {
  SurveyGridOptions g;
  const Eigen::Vector2d c = river.FromRiver(0.5 * river.options().reach_length_m, 0.0);
  g.center_xy = c;
  g.ground_z_m = river.WaterLevel();
  g.flying_height_m = 25.0;
  g.strips = 3;
  g.strip_spacing_m = 8.0;
  g.images_per_strip = 9;
  g.along_spacing_m = 5.0;
  g.max_tilt_deg = 3.0;
  g.k1 = -0.03;
  g.seed = seed;
  return CameraSet(MakeSurveyGrid(g));
}

struct Scenario {
  std::string name;
  bool two_views;
};

TEST(VirtualRiverRefraction, ThreeMethodsAgainstTruth) {
  const VirtualRiver river{SceneOptions{}};
  const CameraSet cams = RiverSurvey(river, 11);
  const Plane water = river.WaterPlane();
  RefractiveIndices ind;
  ind.water = river.RefractiveIndex();
  const double W = river.WaterLevel();
  std::mt19937 rng(2024);
  MultimediaOptions mm;
  AngleCorrectionOptions ac, ac_median;
  ac_median.aggregation = DepthAggregation::kMedian;
  MultimediaScratch scratch;
  std::vector<double> depth_scratch;

  // True bed points on a grid in the river frame.
  std::vector<Eigen::Vector3d> bed;
  for (double s = 4.0; s <= 36.0; s += 0.8) {
    double n_lo, n_hi;
    river.WaterEdges(s, &n_lo, &n_hi);
    for (double n = n_lo; n <= n_hi; n += 0.2) {
      const Eigen::Vector2d en = river.FromRiver(s, n);
      const double depth = river.Depth(en.x(), en.y());
      if (depth < 0.05) continue;
      bed.emplace_back(en.x(), en.y(), river.BedElevation(en.x(), en.y()));
    }
  }
  ASSERT_GT(bed.size(), 1000u);
  double max_depth = 0;
  for (const auto& p : bed) max_depth = std::max(max_depth, W - p.z());
  EXPECT_GT(max_depth, 0.8);

  // Independent check of the forward model: the virtual river's ray tracer, fed the pixel that
  // ProjectThroughSurface computed, hits the same bed point.
  int checked = 0;
  for (size_t k = 0; k < bed.size(); k += 25) {
    for (size_t c = 0; c < cams.size(); c += 4) {
      Eigen::Vector2d px;
      const RegisteredImage& im = cams.image(c);
      if (!ProjectThroughSurface(im.camera, im.cam_from_world, bed[k], water, ind, &px)) continue;
      if (!im.camera.IsInImage(px)) continue;
      const TerrainHit hit = river.IntersectRay(cams.PixelRay(c, px), true);
      ASSERT_TRUE(hit.hit);
      EXPECT_TRUE(hit.underwater);
      EXPECT_LT((hit.point_in_world - bed[k]).norm(), 1e-4);
      ++checked;
    }
  }
  EXPECT_GT(checked, 50);

  std::cout << "\n| method | points | median abs dz (m) | median abs dz / depth | p95 abs dz (m) | mean dz (m) |\n"
               "|---|---|---|---|---|---|\n";
  for (const Scenario& sc : {Scenario{"all views", false}, Scenario{"two views", true}}) {
    Errors naive, multi, angle, angle_median, constant;
    std::vector<double> apparent_ratio;
    for (const Eigen::Vector3d& p : bed) {
      std::vector<Observation> obs = ObservePoint(p, cams, water, ind, 0.4, &rng, 5.0);
      if (obs.size() < 2) continue;
      if (sc.two_views) {
        // A stereo pair as in dense matching: two images of the same strip, neighbours or next-but-one.
        std::vector<Observation> pair;
        for (size_t a = 0; a + 1 < obs.size() && pair.empty(); ++a)
          for (size_t b = a + 1; b < obs.size() && b <= a + 2; ++b)
            if ((obs[a].image_id - 1) / 9 == (obs[b].image_id - 1) / 9 && obs[b].image_id - obs[a].image_id == 2) {
              pair = {obs[a], obs[b]};
              break;
            }
        if (pair.empty()) continue;
        obs = pair;
      }
      const double depth = W - p.z();
      Eigen::Vector3d apparent;
      ASSERT_TRUE(TriangulateApparentPoint(obs.data(), obs.size(), cams, &apparent));
      naive.Add(apparent.z(), p.z(), depth);
      apparent_ratio.push_back((W - apparent.z()) / depth);
      const MultimediaPoint m = TriangulateMultimediaPoint(obs.data(), obs.size(), cams, water, ind, mm, &scratch);
      ASSERT_TRUE(m.ok()) << ToString(m.status);
      multi.Add(m.point_in_world.z(), p.z(), depth);
      if (W - apparent.z() > 0) {
        const AngleCorrectedPoint a = AngleCorrectPoint(apparent, cams, water, ind, ac, &depth_scratch);
        if (a.ok()) angle.Add(a.point_in_world.z(), p.z(), depth);
        const AngleCorrectedPoint am = AngleCorrectPoint(apparent, cams, water, ind, ac_median, &depth_scratch);
        if (am.ok()) angle_median.Add(am.point_in_world.z(), p.z(), depth);
        constant.Add(W - ConstantCorrectedDepth(W - apparent.z(), ind), p.z(), depth);
      }
    }
    std::cout << naive.Row("uncorrected (" + sc.name + ")") << "\n"
              << multi.Row("multimedia (" + sc.name + ")") << "\n"
              << angle.Row("angle, Dietrich (" + sc.name + ")") << "\n"
              << angle_median.Row("angle, median (" + sc.name + ")") << "\n"
              << constant.Row("constant x1.333 (" + sc.name + ")") << "\n";
    ASSERT_GT(multi.dz.size(), 500u) << sc.name;
    // The uncorrected bed is too shallow by about a quarter of the depth.
    EXPECT_GT(naive.Bias(), 0.05) << sc.name;
    const double ratio = Errors::Median(apparent_ratio);
    EXPECT_GT(ratio, 0.65) << sc.name;
    EXPECT_LT(ratio, 0.8) << sc.name;
    EXPECT_GT(naive.MedianRel(), 0.2) << sc.name;
    // Multimedia triangulation: median |dz| <= 2 cm and <= 3 % of depth, unbiased.
    EXPECT_LE(multi.MedianAbs(), 0.02) << sc.name;
    EXPECT_LE(multi.MedianRel(), 0.03) << sc.name;
    EXPECT_LT(std::abs(multi.Bias()), 0.005) << sc.name;
    // Angle correction: <= 5 % of depth on multi-view points (what an SfM/MVS package exports). A point
    // triangulated from one oblique pair is shallower than the nadir cameras' geometry assumes, so the
    // per-camera correction over all cameras under-corrects it: reported, bounded by the constant method.
    ASSERT_GT(angle.dz.size(), multi.dz.size() / 2) << sc.name;
    if (!sc.two_views) {
      EXPECT_LE(angle.MedianRel(), 0.05) << sc.name;
    }
    EXPECT_LT(angle.MedianRel(), constant.MedianRel()) << sc.name;
    // The constant correction is reported beside them (no threshold in the issue); it must at least
    // beat no correction.
    EXPECT_LT(constant.MedianAbs(), naive.MedianAbs()) << sc.name;
  }
}

}  // namespace
}  // namespace rivermetry
