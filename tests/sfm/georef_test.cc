#include "sfm/georef.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/sfm/synthetic_scene.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

using testing::MakeSyntheticSurvey;
using testing::SomeSimilarity;
using testing::ToArbitraryFrame;

// Perturbs the model poses a little (as an imperfect SfM solution would be) in the model frame.
void PerturbPoses(ColmapModel* m, double angle_rad, double shift, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  for (auto& [id, im] : m->images) {
    const Eigen::Vector3d axis(n(rng), n(rng), n(rng));
    const Eigen::Quaterniond dq(Eigen::AngleAxisd(angle_rad, axis.normalized()));
    im.rotation = (dq * im.rotation).normalized();
    im.translation += shift * Eigen::Vector3d(n(rng), n(rng), n(rng));
  }
}

// GNSS camera centres of the synthetic survey with 3 cm noise.
std::vector<GnssPosition> NoisyGnss(const testing::SyntheticSurvey& s) {
  std::vector<GnssPosition> gnss;
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0, 0.03);
  for (size_t i = 0; i < s.names.size(); ++i) {
    GnssPosition g;
    g.image = s.names[i];
    g.center_in_world = CameraCenterInWorld(s.cam_from_world[i]) + Eigen::Vector3d(n(rng), n(rng), n(rng));
    g.sigma_xy_m = 0.03;
    g.sigma_z_m = 0.03;
    gnss.push_back(g);
  }
  return gnss;
}

TEST(Georef, RansacSimilarityRejectsOutlier) {
  std::vector<Eigen::Vector3d> src = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0.3}, {0.5, 0.2, 0.8}, {0.3, 0.9, 0.1}};
  Sim3d truth;
  truth.scale = 7.5;
  truth.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, 2, 3).normalized()));
  truth.translation = {400000, 5600000, 50};
  std::vector<Eigen::Vector3d> dst;
  for (const auto& p : src) dst.push_back(truth.Apply(p));
  dst[4] += Eigen::Vector3d(3, 0, 0);
  Sim3d est;
  std::vector<bool> inl;
  ASSERT_TRUE(EstimateSim3dRansac(src, dst, 0.1, 1000, &est, &inl));
  EXPECT_FALSE(inl[4]);
  EXPECT_EQ(std::count(inl.begin(), inl.end(), true), 5);
  EXPECT_NEAR(est.scale, 7.5, 1e-9);
  EXPECT_LT((est.translation - truth.translation).norm(), 1e-6);
}

TEST(Georef, GcpAdjustmentRecoversTruthAndReportsCheckPoints) {
  auto s = MakeSyntheticSurvey(500, 0.09, 11);
  ColmapModel m = ToArbitraryFrame(s.model_true, SomeSimilarity(s.offset));
  PerturbPoses(&m, 0.002, 0.002, 3);
  // Points stay where the perturbed SfM would have put them only approximately: the BA fixes both.
  GeorefOptions o;
  const GeorefReport rep = Georeference(&m, s.gcps, s.gcp_obs, {}, o, "gcps.csv", "obs.csv");
  EXPECT_EQ(rep.reference, "gcp");
  EXPECT_EQ(rep.control_points_used, 7u);
  EXPECT_EQ(rep.check_points, 3u);
  EXPECT_TRUE(rep.adjusted);
  EXPECT_LT(rep.ba.tie_rms_px_after, 0.5);  // noise 0.09 px per coordinate
  // Ground sample distance: 40 m / 850 px ≈ 4.7 cm. Check points well below one GSD.
  EXPECT_LT(rep.check_rmse_xy_m, 0.01);
  EXPECT_LT(rep.check_rmse_z_m, 0.02);
  EXPECT_GT(rep.check_rmse_xy_m, 0.0);
  // Camera centres against truth.
  for (size_t i = 0; i < s.cam_from_world.size(); ++i) {
    const auto& im = m.images.at(uint32_t(i + 1));
    const Eigen::Vector3d c = CameraCenterInWorld(im.CamFromWorld());
    EXPECT_LT((c - CameraCenterInWorld(s.cam_from_world[i])).norm(), 0.05) << im.name;
  }
  // Points back in world coordinates near the truth.
  double worst = 0;
  for (const auto& [pid, p] : m.points3d) worst = std::max(worst, (p.xyz - s.points[pid - 1]).norm());
  EXPECT_LT(worst, 0.1);
  const Json j = rep.ToJson();
  EXPECT_EQ(j["gcps"].size(), 10u);
  EXPECT_NE(rep.Summary().find("check points: 3"), std::string::npos) << rep.Summary();
}

// A GCP whose rays disagree in the unadjusted model (as on a large block straight from COLMAP) is excluded at
// first, and taken in once the tie-point adjustment has made the model consistent.
TEST(Georef, GcpsExcludedForTheirRaysInTheUnadjustedModelAreTakenInAfterTheAdjustment) {
  auto s = MakeSyntheticSurvey(500, 0.09, 11);
  ColmapModel m = ToArbitraryFrame(s.model_true, SomeSimilarity(s.offset));
  PerturbPoses(&m, 0.002, 0.002, 3);
  GeorefOptions o;
  o.max_gcp_triangulation_rms_px = 0.8;  // G2, G7 and check point G10 have 0.9-1.2 px before, 0.05 after
  const GeorefReport rep = Georeference(&m, s.gcps, s.gcp_obs, {}, o, "gcps.csv", "obs.csv");
  size_t readmitted = 0;
  for (const GcpResult& r : rep.gcps) {
    if (!r.readmitted) continue;
    ++readmitted;
    EXPECT_GT(r.rms_before_adjustment_px, o.max_gcp_triangulation_rms_px) << r.id;
    EXPECT_LT(r.reprojection_rms_px, o.max_gcp_triangulation_rms_px) << r.id;
    EXPECT_TRUE(r.excluded_reason.empty()) << r.id;
  }
  EXPECT_EQ(readmitted, 3u);
  EXPECT_EQ(rep.control_points_used, 7u);
  EXPECT_EQ(rep.check_points, 3u);
  EXPECT_LT(rep.check_rmse_xy_m, 0.01);
  EXPECT_LT(rep.check_rmse_z_m, 0.02);
  EXPECT_NE(rep.Summary().find("taken in after the adjustment"), std::string::npos) << rep.Summary();
}

// A GCP whose rays agree after the adjustment but whose surveyed coordinates are wrong stays out.
TEST(Georef, AGcpTakenInAfterTheAdjustmentMustMatchItsSurveyedCoordinates) {
  auto s = MakeSyntheticSurvey(500, 0.09, 11);
  ColmapModel m = ToArbitraryFrame(s.model_true, SomeSimilarity(s.offset));
  PerturbPoses(&m, 0.002, 0.002, 3);
  std::vector<Gcp> gcps = s.gcps;
  for (Gcp& g : gcps)
    if (g.id == "G7") g.point_in_world.x() += 2.0;  // a typo in the survey: G7 is excluded at first (0.96 px)
  GeorefOptions o;
  o.max_gcp_triangulation_rms_px = 0.8;
  const GeorefReport rep = Georeference(&m, gcps, s.gcp_obs, {}, o, "gcps.csv", "obs.csv");
  for (const GcpResult& r : rep.gcps) {
    if (r.id == "G7") {
      EXPECT_FALSE(r.readmitted);
      EXPECT_FALSE(r.used);
      EXPECT_NE(r.excluded_reason.find("from its surveyed coordinates"), std::string::npos) << r.excluded_reason;
    }
    if (r.id == "G2") EXPECT_TRUE(r.readmitted);
  }
  EXPECT_EQ(rep.control_points_used, 6u);
  EXPECT_LT(rep.check_rmse_xy_m, 0.01);
}

// When fewer than 3 control GCPs are consistent in the unadjusted model, the GNSS camera positions reference
// and adjust it first, and the GCPs are checked in the adjusted model (a 12 MP block of 154 photos: 2 of 18
// control GCPs passed in COLMAP's model).
TEST(Georef, TooFewConsistentGcpsBeforeTheAdjustmentAreCheckedAfterAdjustingWithGnss) {
  auto s = MakeSyntheticSurvey(500, 0.09, 11);
  ColmapModel m = ToArbitraryFrame(s.model_true, SomeSimilarity(s.offset));
  PerturbPoses(&m, 0.006, 0.006, 3);
  const std::vector<GnssPosition> gnss = NoisyGnss(s);
  GeorefOptions o;
  o.max_gcp_triangulation_rms_px = 0.8;
  ColmapModel m2 = m;
  GeorefOptions no_ba = o;
  no_ba.bundle_adjust = false;  // without an adjustment the GCPs cannot be checked again: the old error
  EXPECT_THROW(Georeference(&m2, s.gcps, s.gcp_obs, gnss, no_ba, "gcps.csv", "obs.csv"), InputError);
  const GeorefReport rep = Georeference(&m, s.gcps, s.gcp_obs, gnss, o, "gcps.csv", "obs.csv");
  EXPECT_EQ(rep.reference, "gcp+gnss");
  size_t readmitted = 0;
  for (const GcpResult& r : rep.gcps) readmitted += r.readmitted && !r.is_check;
  EXPECT_GE(readmitted, 5u);
  EXPECT_EQ(rep.control_points_used, 7u);
  EXPECT_EQ(rep.check_points, 3u);
  EXPECT_LT(rep.check_rmse_xy_m, 0.01);
  EXPECT_LT(rep.check_rmse_z_m, 0.02);
  EXPECT_LT(rep.camera_rmse_xy_m, 0.05);
}

TEST(Georef, GnssOnlyReferencesModelAndReportsCameraResiduals) {
  auto s = MakeSyntheticSurvey(400, 0.09, 5);
  ColmapModel m = ToArbitraryFrame(s.model_true, SomeSimilarity(s.offset));
  const std::vector<GnssPosition> gnss = NoisyGnss(s);
  GeorefOptions o;
  const GeorefReport rep = Georeference(&m, {}, {}, gnss, o);
  EXPECT_EQ(rep.reference, "gnss");
  ASSERT_EQ(rep.cameras.size(), 12u);
  EXPECT_LT(rep.camera_rmse_xy_m, 0.05);
  EXPECT_LT(rep.camera_rmse_z_m, 0.05);
  // The GCPs (not used) land within a few cm.
  for (const auto& g : s.gcps) {
    std::vector<std::pair<uint32_t, Eigen::Vector2d>> obs;
    for (const auto& ob : s.gcp_obs)
      if (ob.id == g.id) obs.emplace_back(uint32_t(m.FindImage(ob.image)), ob.pixel);
    Eigen::Vector3d p;
    ASSERT_TRUE(TriangulateInModel(m, obs, &p, nullptr, nullptr));
    EXPECT_LT((p - g.point_in_world).norm(), 0.25) << g.id;  // 3 cm GNSS noise over a 30 m block, 40 m high
  }
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Georef, DegenerateInputsAreClearErrors) {
  auto s = MakeSyntheticSurvey(200, 0.0, 9);
  const ColmapModel base = ToArbitraryFrame(s.model_true, SomeSimilarity(s.offset));
  GeorefOptions o;
  o.bundle_adjust = false;
  // Observation id without a GCP.
  {
    ColmapModel m = base;
    auto obs = s.gcp_obs;
    obs.push_back({s.names[0], "G99", {10, 10}});
    const std::string e = ErrorOf([&]() { Georeference(&m, s.gcps, obs, {}, o, "gcps.csv", "obs.csv"); });
    EXPECT_NE(e.find("G99"), std::string::npos) << e;
    EXPECT_NE(e.find("obs.csv"), std::string::npos) << e;
  }
  // Fewer than three usable control GCPs: keep only G1 and G2 observed twice, G3 once.
  {
    ColmapModel m = base;
    std::vector<Gcp> gcps(s.gcps.begin(), s.gcps.begin() + 3);
    std::vector<ImageObservation> obs;
    std::map<std::string, int> count;
    for (const auto& ob : s.gcp_obs)
      if ((ob.id == "G1" || ob.id == "G2" || ob.id == "G3") && count[ob.id] < (ob.id == "G3" ? 1 : 2)) {
        obs.push_back(ob);
        ++count[ob.id];
      }
    const std::string e = ErrorOf([&]() { Georeference(&m, gcps, obs, {}, o, "gcps.csv", "obs.csv"); });
    EXPECT_NE(e.find("only 2 usable control GCP"), std::string::npos) << e;
    EXPECT_NE(e.find("'G3': seen in 1 registered image"), std::string::npos) << e;
  }
  // Collinear GCPs.
  {
    ColmapModel m = base;
    auto gcps = s.gcps;
    std::vector<Gcp> line;
    std::vector<ImageObservation> obs;
    for (int i = 0; i < 4; ++i) {
      Gcp g;
      g.id = "L" + std::to_string(i);
      const double x = 2.0 + 8.0 * i, y = 2.0 + 5.0 * i;
      g.point_in_world = Eigen::Vector3d(x, y, 1.0 + 0.1 * i) + s.offset;
      line.push_back(g);
      for (const auto& [id, im] : s.model_true.images) {
        const Eigen::Vector2d px = s.camera.Project(im.CamFromWorld().Apply(g.point_in_world));
        if (px.allFinite() && s.camera.IsInImage(px)) obs.push_back({im.name, g.id, px});
      }
    }
    const std::string e = ErrorOf([&]() { Georeference(&m, line, obs, {}, o, "gcps.csv", "obs.csv"); });
    EXPECT_NE(e.find("collinear"), std::string::npos) << e;
  }
  // No reference at all.
  {
    ColmapModel m = base;
    EXPECT_THROW(Georeference(&m, {}, {}, {}, o), InputError);
  }
  // GCPs but no observations.
  {
    ColmapModel m = base;
    const std::string e = ErrorOf([&]() { Georeference(&m, s.gcps, {}, {}, o, "gcps.csv", "obs.csv"); });
    EXPECT_NE(e.find("no observation"), std::string::npos) << e;
  }
}

TEST(Georef, WrongObservationIsExcludedNotFatal) {
  auto s = MakeSyntheticSurvey(300, 0.04, 13);
  ColmapModel m = ToArbitraryFrame(s.model_true, SomeSimilarity(s.offset));
  auto obs = s.gcp_obs;
  // Move every observation of G5 by 40 px: a mis-identified marker.
  for (auto& ob : obs)
    if (ob.id == "G5") ob.pixel += Eigen::Vector2d(40, -25);
  GeorefOptions o;
  const GeorefReport rep = Georeference(&m, s.gcps, obs, {}, o, "gcps.csv", "obs.csv");
  const auto it = std::find_if(rep.gcps.begin(), rep.gcps.end(), [](const GcpResult& r) { return r.id == "G5"; });
  ASSERT_NE(it, rep.gcps.end());
  EXPECT_FALSE(it->used);
  EXPECT_FALSE(it->excluded_reason.empty());
  EXPECT_LT(rep.check_rmse_xy_m, 0.01);
}

// Tie points on a river bed seen through a flat water surface at `level` (world Z): every view sees the
// point where its refracted ray leaves the water (Snell, n = 1.333), so the observations of one bed point
// fit no single 3D position. Returns the water-line observations (points on the level contour) as well.
std::vector<ImageObservation> Submerge(testing::SyntheticSurvey* s, double level, ColmapModel* model) {
  const double n = 1.333;
  auto apparent = [&](const Eigen::Vector3d& c, const Eigen::Vector3d& p) {
    const double d = level - p.z(), h = c.z() - level;
    Eigen::Vector2d dir = (c - p).head<2>();
    const double D = dir.norm();
    if (D < 1e-9) return Eigen::Vector3d(p.x(), p.y(), level);
    dir /= D;
    double lo = 0, hi = D;  // horizontal offset of the exit point from the bed point, towards the camera
    for (int it = 0; it < 100; ++it) {
      const double x = 0.5 * (lo + hi);
      const double f = (D - x) / std::hypot(D - x, h) - n * x / std::hypot(x, d);
      (f > 0 ? lo : hi) = x;
    }
    const Eigen::Vector2d e = p.head<2>() + 0.5 * (lo + hi) * dir;
    return Eigen::Vector3d(e.x(), e.y(), level);
  };
  for (auto& [pid, pt] : model->points3d) {
    const Eigen::Vector3d p = s->points[pid - 1];
    if (p.z() >= level) continue;
    for (const auto& te : pt.track) {
      ColmapImage& im = model->images.at(te.image_id);
      const Eigen::Vector3d c = CameraCenterInWorld(im.CamFromWorld());
      im.points2d[te.point2d_idx].xy = PixelToKeypoint(s->camera.Project(im.CamFromWorld().Apply(apparent(c, p))));
    }
  }
  // Water-line points: the level contour of the ground, found by bisection along x on lines of constant y.
  std::vector<ImageObservation> wl;
  int k = 0;
  for (double y = -8; y <= 26; y += 2.0) {
    for (double x0 = -10; x0 < 40; x0 += 1.0) {
      const double z0 = testing::GroundZ(x0, y) + s->offset.z() - level, z1 = testing::GroundZ(x0 + 1, y) + s->offset.z() - level;
      if ((z0 < 0) == (z1 < 0)) continue;
      double a = x0, b = x0 + 1;
      for (int it = 0; it < 60; ++it) {
        const double m = 0.5 * (a + b);
        ((testing::GroundZ(m, y) + s->offset.z() - level < 0) == (z0 < 0) ? a : b) = m;
      }
      const Eigen::Vector3d w = Eigen::Vector3d(0.5 * (a + b), y, 0) + s->offset;
      const Eigen::Vector3d q(w.x(), w.y(), level);
      const std::string id = "WL" + std::to_string(++k);
      for (const auto& [iid, im] : s->model_true.images) {
        const Eigen::Vector2d px = s->camera.Project(im.CamFromWorld().Apply(q));
        if (px.allFinite() && s->camera.IsInImage(px, 2.0)) wl.push_back({im.name, id, px});
      }
    }
  }
  return wl;
}

TEST(Georef, UnderwaterTiePointsAreKeptOutOfTheAdjustment) {
  auto s = MakeSyntheticSurvey(1500, 0.09, 21);
  const double level = s.offset.z() + 0.6;  // about two thirds of the ground under water
  ColmapModel world = s.model_true;
  const std::vector<ImageObservation> wl = Submerge(&s, level, &world);
  size_t wet = 0;
  for (const auto& [pid, p] : world.points3d) wet += s.points[pid - 1].z() < level;
  ASSERT_GT(wet, world.points3d.size() / 3);
  ASSERT_GT(wl.size(), 20u);

  auto camera_error = [&](const ColmapModel& m) {
    double worst = 0;
    for (size_t i = 0; i < s.cam_from_world.size(); ++i)
      worst = std::max(worst, (CameraCenterInWorld(m.images.at(uint32_t(i + 1)).CamFromWorld()) -
                               CameraCenterInWorld(s.cam_from_world[i])).norm());
    return worst;
  };
  auto run = [&](GeorefOptions o, const std::vector<ImageObservation>& waterline, double* cam_err) {
    ColmapModel m = ToArbitraryFrame(world, SomeSimilarity(s.offset));
    PerturbPoses(&m, 0.002, 0.002, 3);
    const GeorefReport r = Georeference(&m, s.gcps, s.gcp_obs, {}, o, "gcps.csv", "obs.csv", waterline);
    *cam_err = camera_error(m);
    return r;
  };
  GeorefOptions keep;
  keep.exclude_underwater_tie_points = false;
  double err_keep = 0, err_given = 0, err_wl = 0;
  const GeorefReport r_keep = run(keep, wl, &err_keep);
  EXPECT_FALSE(r_keep.underwater.applied);
  EXPECT_EQ(r_keep.ba.num_points_excluded, 0u);

  GeorefOptions given;
  given.water_level_m = level;
  const GeorefReport r_given = run(given, {}, &err_given);
  EXPECT_TRUE(r_given.underwater.applied);
  EXPECT_EQ(r_given.underwater.level_source, "given");
  EXPECT_GE(r_given.ba.num_points_excluded, wet);  // the margin also takes the points just above the level
  EXPECT_EQ(r_given.ba.num_points_retriangulated, r_given.ba.num_points_excluded);

  const GeorefReport r_wl = run(GeorefOptions(), wl, &err_wl);
  EXPECT_TRUE(r_wl.underwater.applied);
  EXPECT_EQ(r_wl.underwater.level_source, "water-line observations");
  EXPECT_NEAR(r_wl.underwater.water_level_m, level, 0.02);
  EXPECT_GT(r_wl.underwater.waterline_points, 10u);

  // GSD 4.7 cm. Dry tie points alone: the check points and cameras are as good as without water.
  for (const GeorefReport* r : {&r_given, &r_wl}) {
    EXPECT_LT(r->check_rmse_xy_m, 0.01);
    EXPECT_LT(r->check_rmse_z_m, 0.02);
    EXPECT_LT(r->ba.tie_rms_px_after, 0.5);
  }
  EXPECT_LT(err_given, 0.05);
  EXPECT_LT(err_wl, 0.05);
  // Kept in, the refracted points bend the block: the cameras move away from the truth. (On this 40 m high
  // block the check points barely notice; on the virtual river reach, 14 m high, they move by 3 cm, see
  // docs/sfm.md.)
  EXPECT_GT(err_keep, 2 * std::max(err_given, err_wl)) << err_keep << " " << err_given << " " << err_wl;
  EXPECT_NE(r_wl.Summary().find("underwater tie points:"), std::string::npos);
  EXPECT_TRUE(r_wl.ToJson()["underwater_tie_points"]["applied"].get<bool>());
}

}  // namespace
}  // namespace rivermetry
