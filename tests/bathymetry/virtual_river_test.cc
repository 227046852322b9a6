// Water level, surface and sections on the virtual river (simulation/scene.h) against its exact truth.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "bathymetry/mesh_section.h"
#include "bathymetry/section.h"
#include "bathymetry/surface.h"
#include "bathymetry/stages.h"
#include "bathymetry/water_level.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/ply.h"
#include "simulation/scene.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

PosedImage LookAt(const std::string& name, const Eigen::Vector3d& center, const Eigen::Vector3d& target) {
  PosedImage im;
  im.name = name;
  im.camera.width = 2000;
  im.camera.height = 1500;
  im.camera.fx = im.camera.fy = 1400;
  im.camera.cx = 999.5;
  im.camera.cy = 749.5;
  im.camera.k1 = -0.05;
  const Eigen::Vector3d fwd = (target - center).normalized();
  const Eigen::Vector3d right = fwd.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d down = fwd.cross(right);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << right, down, fwd;
  const Eigen::Matrix3d R = world_from_cam.transpose();
  im.cam_from_world = Rigid3d::FromMatrix(R, -R * center);
  return im;
}

// The terrain sampled on a jittered 5 cm grid (what a perfect survey and refraction correction give).
PointCloud SampleTerrain(const VirtualRiver& river, double s0, double s1, double n0, double n1, double step,
                         uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jit(-0.5 * step, 0.5 * step);
  PointCloud cloud;
  for (double s = s0; s <= s1; s += step)
    for (double n = n0; n <= n1; n += step) {
      const Eigen::Vector2d en = river.FromRiver(s + jit(rng), n + jit(rng));
      const double z = river.BedElevation(en.x(), en.y());
      cloud.xyz.emplace_back(en.x(), en.y(), z);
      cloud.classification.push_back(static_cast<uint8_t>(z < river.WaterLevel() ? PointClass::kUnderwater
                                                                                  : PointClass::kGround));
    }
  return cloud;
}

class VirtualRiverTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    river_ = new VirtualRiver(SceneOptions());
    const PointCloud cloud = SampleTerrain(*river_, -2, 42, -14, 14, 0.05, 11);
    DemOptions opt;
    opt.cell_size_m = 0.1;
    opt.epsg = 32633;
    dem_ = new Dem(BuildDem(cloud, opt));
    mesh_ = new TriangleMesh(MeshFromDem(*dem_));
    // A dense (1.5 cm) sample of the true bed in a 1 m buffer around each truth section, triangulated.
    std::vector<Eigen::Vector3d> dense;
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u01(0, 1);
    const double step = 0.015;
    for (const SectionLine& l : river_->TruthSections()) {
      const Eigen::Vector2d d = (l.b - l.a).normalized(), n(-d.y(), d.x());
      const double len = (l.b - l.a).norm() + 1.0;
      for (double t = -0.5; t <= len - 0.5; t += step)
        for (double o = -0.5; o <= 0.5; o += step) {
          const Eigen::Vector2d xy = l.a + (t + step * (u01(rng) - 0.5)) * d + (o + step * (u01(rng) - 0.5)) * n;
          dense.emplace_back(xy.x(), xy.y(), river_->BedElevation(xy.x(), xy.y()));
        }
    }
    TinOptions tin;
    tin.max_edge_m = 0.1;
    point_mesh_ = new TriangleMesh(MeshFromPoints(dense, tin));
    cloud_ = new PointCloud(cloud);
  }
  static void TearDownTestSuite() {
    delete river_;
    delete dem_;
    delete mesh_;
    delete point_mesh_;
    delete cloud_;
  }
  static VirtualRiver* river_;
  static Dem* dem_;
  static TriangleMesh* mesh_;
  static TriangleMesh* point_mesh_;
  static PointCloud* cloud_;
};
VirtualRiver* VirtualRiverTest::river_ = nullptr;
Dem* VirtualRiverTest::dem_ = nullptr;
TriangleMesh* VirtualRiverTest::mesh_ = nullptr;
TriangleMesh* VirtualRiverTest::point_mesh_ = nullptr;
PointCloud* VirtualRiverTest::cloud_ = nullptr;

// Four cameras, two on each bank, 7 m above the water, looking across the river; water-line pixels of the
// true water edge every metre on both banks with 0.5 px noise. Even stations share one id across images.
void MakeWaterLine(const VirtualRiver& r, std::vector<PosedImage>* images, std::vector<ImageObservation>* obs) {
  const double level = r.WaterLevel();
  int k = 0;
  for (double s : {12.0, 28.0})
    for (int side : {-1, 1}) {
      const Eigen::Vector2d c = r.FromRiver(s, side * 11.0), t = r.FromRiver(s, -side * 3.0);
      images->push_back(LookAt("img" + std::to_string(k++) + ".jpg", {c.x(), c.y(), level + 7}, {t.x(), t.y(), level}));
    }
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.5);
  for (double s = 4; s <= 36; s += 1.0)
    for (int side : {-1, 1}) {
      const Eigen::Vector3d p = r.WaterEdgePoint(s, side);
      const std::string id = "wl_" + std::to_string(static_cast<int>(s)) + (side < 0 ? "R" : "L");
      const bool shared = static_cast<int>(s) % 2 == 0;  // half the ids identified across images
      for (const PosedImage& im : *images) {
        const Eigen::Vector3d pc = im.cam_from_world.Apply(p);
        if (pc.z() <= 0) continue;
        const Eigen::Vector2d px = im.camera.Project(pc) + Eigen::Vector2d(noise(rng), noise(rng));
        if (!im.camera.IsInImage(px, 5)) continue;
        obs->push_back({im.name, shared ? id : id + "@" + im.name, px});
      }
    }
}

TEST_F(VirtualRiverTest, WaterLevelFromWaterLineWithinOneCentimetre) {
  const VirtualRiver& r = *river_;
  const double level = r.WaterLevel();
  std::vector<PosedImage> images;
  std::vector<ImageObservation> obs;
  MakeWaterLine(r, &images, &obs);
  // Three gross mistakes: the line marked 40 px too high, and an observation in an image without pose.
  for (int m = 0; m < 3; ++m) {
    ImageObservation bad = obs[5 + 17 * m];
    bad.id += "_bad";
    bad.pixel.y() -= 40;
    obs.push_back(bad);
  }
  obs.push_back({"no_pose.jpg", "x", {100, 100}});
  MeshRayCaster caster(*mesh_);
  const WaterLevelReport rep = EstimateWaterLevel(obs, images, nullptr, &caster);
  EXPECT_NEAR(rep.water_level_m, level, 0.01);
  EXPECT_LT(std::abs(rep.water_level_m - level), 3 * rep.uncertainty_m + 1e-4);
  EXPECT_LT(rep.uncertainty_m, 0.01);
  EXPECT_GT(rep.uncertainty_m, 0.0002);
  EXPECT_GT(rep.triangulated, 10);
  EXPECT_GT(rep.single_ray, 10);
  EXPECT_GE(rep.rejected, 3);
  ASSERT_EQ(rep.images_without_pose.size(), 1u);
  int bad_rejected = 0;
  for (const auto& w : rep.points)
    if (w.id.find("_bad") != std::string::npos) bad_rejected += !w.used;
  EXPECT_EQ(bad_rejected, 3);
  // Same with the DEM as the dry-bank surface.
  const WaterLevelReport rep_dem = EstimateWaterLevel(obs, images, dem_, nullptr);
  EXPECT_NEAR(rep_dem.water_level_m, level, 0.01);
  EXPECT_LT(std::abs(rep_dem.water_level_m - level), 3 * rep_dem.uncertainty_m);
  printf("water level error: mesh %+.4f m (u %.4f), DEM %+.4f m (u %.4f), used %d (%d triangulated), rejected %d\n",
         rep.water_level_m - level, rep.uncertainty_m, rep_dem.water_level_m - level, rep_dem.uncertainty_m, rep.used,
         rep.triangulated, rep.rejected);
  // Without any surface, single-image observations cannot be used, shared ids still are.
  const WaterLevelReport rep_tri = EstimateWaterLevel(obs, images, nullptr, nullptr);
  EXPECT_NEAR(rep_tri.water_level_m, level, 0.01);
  EXPECT_EQ(rep_tri.single_ray, 0);
  // Fewer than three usable observations is an error, a missing pose can be made one.
  std::vector<ImageObservation> two(obs.begin(), obs.begin() + 2);
  for (auto& o : two) o.id += "@single";
  EXPECT_THROW(EstimateWaterLevel(two, images, nullptr, &caster), ProcessingError);
  WaterLevelOptions strict;
  strict.error_on_missing_pose = true;
  EXPECT_THROW(EstimateWaterLevel(obs, images, nullptr, &caster, strict), InputError);
}

TEST_F(VirtualRiverTest, WaterLevelFromClassifiedCloud) {
  const CloudLevelReport rep = WaterLevelFromCloud(*cloud_);
  EXPECT_NEAR(rep.water_level_m, river_->WaterLevel(), 0.01);
  EXPECT_GT(rep.mixed_cells, 100u);
  PointCloud unclassified = *cloud_;
  unclassified.classification.clear();
  EXPECT_THROW(WaterLevelFromCloud(unclassified), InputError);
}

TEST_F(VirtualRiverTest, SectionsMatchTruth) {
  const VirtualRiver& r = *river_;
  MeshSectionCutter cutter(*point_mesh_);
  MeshSectionCutter dem_cutter(*mesh_);
  const double level = r.WaterLevel();
  for (const SectionLine& truth_line : r.TruthSections()) {
    ProfileLine line;
    line.name = truth_line.id;
    line.start_in_world = truth_line.a;
    line.end_in_world = truth_line.b;
    const Profile p = cutter.Cut(line);
    ASSERT_TRUE(p.gaps.empty()) << line.name;
    const HydraulicGeometry g = ComputeHydraulicGeometry(p, level);
    const SectionTruth t = r.TrueSection(truth_line, level);
    EXPECT_NEAR(g.area_m2, t.wetted_area_m2, 0.02 * t.wetted_area_m2) << line.name;
    EXPECT_NEAR(g.top_width_m, t.top_width_m, 0.05) << line.name;
    EXPECT_NEAR(g.wetted_perimeter_m, t.wetted_perimeter_m, 0.02 * t.wetted_perimeter_m) << line.name;
    EXPECT_NEAR(g.max_depth_m, t.max_depth_m, 0.03) << line.name;
    EXPECT_TRUE(g.complete) << line.name;
    // The 10 cm DEM's mesh: the area holds; the width is limited by the cell size (the bed meets the
    // water level nearly tangentially, so the edge moves by up to a cell per bank).
    const HydraulicGeometry gd = ComputeHydraulicGeometry(dem_cutter.Cut(line), level);
    EXPECT_NEAR(gd.area_m2, t.wetted_area_m2, 0.02 * t.wetted_area_m2) << line.name;
    EXPECT_NEAR(gd.top_width_m, t.top_width_m, 2 * dem_->cell_size_m) << line.name;
    // Sensitivity: the change of area with the level agrees with the truth's.
    for (const SensitivityRow& row : AreaSensitivity(p, level)) {
      if (row.delta_m == 0) continue;
      const SectionTruth td = r.TrueSection(truth_line, level + row.delta_m);
      const double d_true = td.wetted_area_m2 - t.wetted_area_m2, d_est = row.area_m2 - g.area_m2;
      EXPECT_NEAR(d_est, d_true, 0.03 * std::abs(d_true)) << line.name << " delta " << row.delta_m;
    }
  }
}

// The file-in / file-out chain: cloud PLY -> surface (GeoTIFF + mesh) -> water level (cameras.json +
// observations CSV) -> sections (GeoJSON lines, water_level.json), as `rivermetry run` chains them.
TEST_F(VirtualRiverTest, StagesChainThroughFiles) {
  const VirtualRiver& r = *river_;
  const std::string dir = testing::TempDir("bathy_stages");
  WritePlyPointCloud(dir + "/cloud.ply", *cloud_);
  SurfaceStageOptions so;
  so.dem.cell_size_m = 0.1;
  so.dem.epsg = 32633;
  const SurfaceStageReport sr = RunSurfaceStage(dir + "/cloud.ply", so, dir + "/surface");
  EXPECT_EQ(ReadDemGeoTiff(sr.dem_path).epsg, 32633);
  EXPECT_TRUE(FileExists(dir + "/surface/options.json"));
  EXPECT_GT(sr.tin.faces, 100000u);

  std::vector<PosedImage> images;
  std::vector<ImageObservation> obs;
  MakeWaterLine(r, &images, &obs);
  WriteJsonFile(dir + "/cameras.json", PosedImagesToJson(images));
  WriteImageObservations(dir + "/waterline.csv", obs);
  WaterLevelStageInputs wi;
  wi.observations_csv = dir + "/waterline.csv";
  wi.cameras_json = dir + "/cameras.json";
  wi.mesh_ply = sr.mesh_path;
  wi.cloud_ply = dir + "/cloud.ply";
  const WaterLevelStageReport wr = RunWaterLevelStage(wi, {}, dir + "/level");
  EXPECT_NEAR(wr.level.water_level_m, r.WaterLevel(), 0.01);
  ASSERT_TRUE(wr.has_cloud_check);
  EXPECT_NEAR(wr.cloud.water_level_m, r.WaterLevel(), 0.01);
  const Json wj = LoadJsonFile(dir + "/level/water_level.json");
  EXPECT_NEAR(wj["water_level_m"].get<double>(), wr.level.water_level_m, 1e-12);
  EXPECT_TRUE(wj.contains("standard_uncertainty_m"));
  // Single rays on a DEM gridded from a cloud (as the pipeline can do with the SfM dense cloud).
  wi.mesh_ply.clear();
  wi.cloud_ply.clear();
  wi.surface_cloud_ply = dir + "/cloud.ply";
  const WaterLevelStageReport wr2 = RunWaterLevelStage(wi, {}, dir + "/level2");
  EXPECT_NEAR(wr2.level.water_level_m, r.WaterLevel(), 0.01);
  EXPECT_GT(wr2.level.single_ray, 10);

  // Section lines as GeoJSON, plus one that misses the mesh (reported, not fatal).
  Json fc = {{"type", "FeatureCollection"}, {"features", Json::array()}};
  const auto truth = r.TruthSections();
  for (const SectionLine& l : truth)
    fc["features"].push_back({{"type", "Feature"},
                              {"properties", {{"name", l.id}}},
                              {"geometry", {{"type", "LineString"}, {"coordinates", {{l.a.x(), l.a.y()}, {l.b.x(), l.b.y()}}}}}});
  const Eigen::Vector2d fa = r.FromRiver(300, -5), fb = r.FromRiver(300, 5);
  fc["features"].push_back({{"type", "Feature"},
                            {"properties", {{"name", "far away"}}},
                            {"geometry", {{"type", "LineString"}, {"coordinates", {{fa.x(), fa.y()}, {fb.x(), fb.y()}}}}}});
  WriteJsonFile(dir + "/lines.geojson", fc);
  SectionStageInputs si;
  si.mesh_ply = sr.mesh_path;
  si.lines = ReadSectionLines(dir + "/lines.geojson");
  si.water_level_json = dir + "/level/water_level.json";
  const SectionStageReport xr = RunSectionStage(si, {}, dir + "/sections");
  ASSERT_EQ(xr.sections.size(), truth.size());
  for (size_t k = 0; k < truth.size(); ++k) {
    const SectionTruth t = r.TrueSection(truth[k], r.WaterLevel());
    // The level here is the estimated one: allow its error times the top width on top of 2 %.
    const double tol = 0.02 * t.wetted_area_m2 + std::abs(xr.water_level_m - r.WaterLevel()) * t.top_width_m;
    EXPECT_NEAR(xr.sections[k].geometry.area_m2, t.wetted_area_m2, tol) << truth[k].id;
    EXPECT_EQ(xr.sections[k].sensitivity.size(), 7u);
    EXPECT_TRUE(FileExists(dir + "/sections/" + truth[k].id + "_profile.csv"));
    EXPECT_TRUE(FileExists(dir + "/sections/" + truth[k].id + ".svg"));
  }
  bool missed = false;
  for (const auto& w : xr.warnings) missed |= w.find("misses the mesh") != std::string::npos;
  EXPECT_TRUE(missed);
  // The discharge stage reads the profile CSV back.
  const Profile back = ReadProfileCsv(dir + "/sections/" + truth[0].id + "_profile.csv");
  EXPECT_NEAR(WettedArea(back, xr.water_level_m), xr.sections[0].geometry.area_m2, 1e-3);
  // A surveyed profile (RTK points every 0.25 m along XS1) with the mesh: both are computed and drawn.
  std::vector<std::vector<std::string>> rows;
  for (const SectionSample& q : r.SampleSection(truth[0], 0.25))
    rows.push_back({fmt::format("{:.4f}", q.point_in_world.x()), fmt::format("{:.4f}", q.point_in_world.y()),
                    fmt::format("{:.4f}", q.point_in_world.z())});
  WriteCsv(dir + "/rtk.csv", {"x", "y", "z"}, rows);
  SectionStageInputs both;
  both.mesh_ply = sr.mesh_path;
  both.survey_csv = dir + "/rtk.csv";
  both.lines = {si.lines[0]};
  both.water_level_m = r.WaterLevel();
  const SectionStageReport br = RunSectionStage(both, {}, dir + "/both");
  ASSERT_EQ(br.sections.size(), 1u);
  ASSERT_TRUE(br.sections[0].has_survey);
  const SectionTruth t0 = r.TrueSection(truth[0], r.WaterLevel());
  EXPECT_NEAR(br.sections[0].survey_geometry.area_m2, t0.wetted_area_m2, 0.02 * t0.wetted_area_m2);
  EXPECT_NEAR(br.sections[0].geometry.area_m2, t0.wetted_area_m2, 0.02 * t0.wetted_area_m2);
  EXPECT_NE(ReadFileToString(dir + "/both/" + truth[0].id + ".svg").find("surveyed profile"), std::string::npos);
  EXPECT_TRUE(FileExists(dir + "/both/" + truth[0].id + "_survey_profile.csv"));
  // Only lines that miss: a processing error; no water level: an input error.
  si.lines = {si.lines.back()};
  EXPECT_THROW(RunSectionStage(si, {}, dir + "/none"), ProcessingError);
  si.water_level_json.clear();
  EXPECT_THROW(RunSectionStage(si, {}, dir + "/none"), InputError);
}

}  // namespace
}  // namespace rivermetry
