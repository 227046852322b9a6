// The gauging-station generator on reduced settings: truth files consistent with the virtual river.
#include "simulation/station.h"

#include <cmath>
#include <filesystem>
#include <set>

#include <gtest/gtest.h>

#include "core/config.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/time_util.h"
#include "simulation/render.h"

namespace fs = std::filesystem;

namespace rivermetry {
namespace {

StationOptions Reduced() {
  StationOptions o = StationPreset();
  o.survey_photos = false;                 // the survey is GenerateSurvey's, tested in survey_test.cc
  o.stage_offsets_m = {-0.25, 0.3};
  o.videos_per_level = 1;
  o.survey.video_width = 320;
  o.survey.video_height = 180;
  o.survey.video_focal_px = 235.0;
  o.survey.video.duration_s = 0.4;
  o.survey.video.particles.count = 40;
  o.survey.video.reference_supersampling = 1;
  o.gauge_interval_min = 30.0;
  return o;
}

class ReducedStation : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(std::string(RIVERMETRY_BINARY_DIR) + "/test_tmp/simulation/station");
    fs::remove_all(*dir_);
    report_ = new StationReport(GenerateStation(Reduced(), *dir_));
  }
  static void TearDownTestSuite() {
    delete report_;
    delete dir_;
  }
  static std::string* dir_;
  static StationReport* report_;
};
std::string* ReducedStation::dir_ = nullptr;
StationReport* ReducedStation::report_ = nullptr;

TEST_F(ReducedStation, WritesTheDocumentedFiles) {
  for (const char* f : {"station.yaml", "gauge.csv", "sections.geojson", "cameras/station_camera.yaml",
                        "cameras/station_pose.json", "videos/station_gcp_observations.csv", "truth/station.json",
                        "truth/rating_curve.csv", "videos/station_20260601T000000Z.mp4",
                        "videos/station_20260601T060000Z.mp4", "truth/tracks_station_20260601T060000Z.csv",
                        "frames/station_20260601T060000Z_0000.png"})
    EXPECT_TRUE(FileExists(JoinPath(*dir_, f))) << f;
  EXPECT_FALSE(fs::exists(JoinPath(*dir_, ".station_render")));
  EXPECT_GT(FileSizeBytes(JoinPath(*dir_, "videos/station_20260601T000000Z.mp4")), 1000u);
  const std::string yaml = ReadFileToString(JoinPath(*dir_, "station.yaml"));
  for (const char* key : {"name: virtual-station", "crs: EPSG:32633", "output_dir: station_out", "survey:",
                          "  inputs: {photos: photos", "sections: sections.geojson", "- glob: videos/station_*.mp4",
                          "time: {from: filename, pattern: \"station_%Y%m%dT%H%M%SZ\"}",
                          "camera: cameras/station_camera.yaml",
                          "gcp_observations: videos/station_gcp_observations.csv", "method: ptv", "levels:",
                          "  gauge: gauge.csv"})
    EXPECT_NE(yaml.find(key), std::string::npos) << key;
}

TEST_F(ReducedStation, DischargeOfEveryVideoIsTheRatingCurvesAtItsTrueLevel) {
  const Json truth = LoadJsonFile(JoinPath(*dir_, "truth/station.json"));
  const StationOptions o = Reduced();
  const VirtualRiver reference(o.survey.scene);
  ASSERT_EQ(truth["videos"].size(), 2u);
  const CsvTable rating = CsvTable::Read(JoinPath(*dir_, "truth/rating_curve.csv"));
  const int ch = rating.Column("h_m"), cq = rating.Column("Q_m3s");
  EXPECT_NEAR(rating.Number(0, ch), reference.CeaseToFlowLevel(), 1e-6);
  EXPECT_EQ(rating.Number(0, cq), 0.0);
  EXPECT_NEAR(rating.Number(rating.rows() - 1, ch), reference.BankFullLevel(), 0.01);
  EXPECT_NEAR(truth["rating_curve"]["K"].get<double>(), reference.RatingCoefficient(), 1e-12);
  EXPECT_NEAR(truth["rating_curve"]["h0_m"].get<double>(), reference.CeaseToFlowLevel(), 1e-12);
  for (size_t i = 0; i < truth["videos"].size(); ++i) {
    const Json& v = truth["videos"][i];
    const double level = v["level_m"], q = v["discharge_m3s"];
    EXPECT_NEAR(level, o.survey.scene.water_level_m + o.stage_offsets_m[i], 1e-12);
    EXPECT_NEAR(q, reference.RatingDischarge(level), 1e-12 * q);
    // The same value in the rating table (its rows are whole centimetres; these levels are too).
    bool found = false;
    for (size_t r = 0; r < rating.rows(); ++r) {
      if (std::abs(rating.Number(r, ch) - level) > 1e-6) continue;
      EXPECT_NEAR(rating.Number(r, cq), q, 2e-6);
      found = true;
    }
    EXPECT_TRUE(found) << level;
    // And the flux of the velocity field at that stage.
    SceneOptions so = o.survey.scene;
    so.stage_offset_m = v["stage_offset_m"];
    const VirtualRiver river(so);
    EXPECT_NEAR(river.TrueSection(river.TruthSections()[1]).discharge_m3s, q, 1e-3 * q);
    EXPECT_EQ(report_->videos[i].discharge_m3s, q);
  }
  EXPECT_EQ(truth["videos"][0]["time"], "2026-06-01T00:00:00Z");
  EXPECT_EQ(truth["videos"][1]["time"], "2026-06-01T06:00:00Z");
}

TEST_F(ReducedStation, GaugeReadsTheTrueLevelWithinItsNoiseAtTheVideoTimes) {
  const Json truth = LoadJsonFile(JoinPath(*dir_, "truth/station.json"));
  const CsvTable g = CsvTable::Read(JoinPath(*dir_, "gauge.csv"));
  const int ct = g.Column("time"), cl = g.Column("level_m"), cu = g.Column("u_level_m");
  ASSERT_EQ(g.rows(), 13u);  // 6 h every 30 min
  const double sigma = Reduced().gauge_sigma_m;
  int matched = 0;
  double lo = 1e9, hi = -1e9;
  for (size_t r = 0; r < g.rows(); ++r) {
    EXPECT_EQ(g.Number(r, cu), sigma);
    EXPECT_EQ(*ParseIsoTime(g.Cell(r, ct)) - *ParseIsoTime("2026-06-01T00:00:00Z"), double(r) * 1800);
    lo = std::min(lo, g.Number(r, cl)), hi = std::max(hi, g.Number(r, cl));
    for (const Json& v : truth["videos"]) {
      if (v["time"] != g.Cell(r, ct)) continue;
      EXPECT_NEAR(g.Number(r, cl), v["level_m"].get<double>(), 5 * sigma);
      ++matched;
    }
  }
  EXPECT_EQ(matched, 2);
  // Between the videos the level moves smoothly from one to the other (plus noise).
  EXPECT_GT(lo, truth["videos"][0]["level_m"].get<double>() - 5 * sigma);
  EXPECT_LT(hi, truth["videos"][1]["level_m"].get<double>() + 5 * sigma);
}

TEST_F(ReducedStation, GcpObservationsAreDryVisibleGcpsAtTheirTrueProjections) {
  const Json truth = LoadJsonFile(JoinPath(*dir_, "truth/station.json"));
  const StationOptions o = Reduced();
  const VirtualRiver reference(o.survey.scene);
  const VideoViewOptions view = DefaultVideoViews(reference, o.survey).front();
  const auto gcp_of = [&](const std::string& id) {
    for (const Gcp& c : reference.Gcps())
      if (c.id == id) return c;
    ADD_FAILURE() << id;
    return Gcp();
  };
  // Checks one file: ids once each, dry at `level` by the margin, pixels the true projections.
  const auto check = [&](const std::string& file, double level) {
    const std::vector<ImageObservation> obs = ReadImageObservations(JoinPath(*dir_, file));
    std::set<std::string> ids;
    for (const ImageObservation& ob : obs) {
      ids.insert(ob.id);
      const Gcp g = gcp_of(ob.id);
      EXPECT_GT(g.point_in_world.z(), level + o.gcp_dry_margin_m) << ob.id << " in " << file;
      const Eigen::Vector2d px = view.camera.Project(view.cam_from_world.Apply(g.point_in_world));
      EXPECT_NEAR((px - ob.pixel).norm(), 0.0, 1e-3) << ob.id;
    }
    EXPECT_EQ(ids.size(), obs.size());
    return ids;
  };
  // The survey day's file: enough GCPs for a resection, near-bank ones included.
  const std::set<std::string> survey_day = check("videos/station_gcp_observations.csv", o.survey.scene.water_level_m);
  EXPECT_GE(survey_day.size(), 6u);
  bool near_field = false;  // a near-bank target low in the frame (the far bank is a thin band at the top)
  for (const ImageObservation& ob : ReadImageObservations(JoinPath(*dir_, "videos/station_gcp_observations.csv")))
    near_field |= ob.pixel.y() > 0.5 * view.camera.height;
  EXPECT_TRUE(near_field);
  for (const Json& v : truth["videos"]) {
    const double level = v["level_m"];
    const std::set<std::string> ids = check(v["gcp_observations"].get<std::string>(), level);
    EXPECT_EQ(ids.size(), v["gcps_observed"].get<size_t>());
    const auto dry = v["dry_gcps"].get<std::vector<std::string>>();
    for (const std::string& id : ids) EXPECT_NE(std::find(dry.begin(), dry.end(), id), dry.end()) << id;
    // Every dry GCP the survey day saw is seen (the water never hides a dry target from above).
    for (const std::string& id : survey_day) {
      if (gcp_of(id).point_in_world.z() > level + o.gcp_dry_margin_m) {
        EXPECT_TRUE(ids.count(id)) << id;
      }
    }
    // Every video's dry list is exactly the GCPs above its water by the margin; the same pose in every video.
    size_t n_dry = 0;
    for (const Gcp& c : reference.Gcps()) n_dry += c.point_in_world.z() > level + o.gcp_dry_margin_m;
    EXPECT_EQ(dry.size(), n_dry);
    EXPECT_EQ(v["pose"]["tvec"], truth["pose"]["tvec"]);
    EXPECT_EQ(v["pose"]["qvec_wxyz"], truth["pose"]["qvec_wxyz"]);
  }
}

TEST(StationOptions, BadValuesAreInputErrorsNamingTheField) {
  const auto error_of = [](StationOptions o) {
    try {
      o.Check();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  StationOptions o = StationPreset();
  EXPECT_EQ(error_of(o), "");
  o.stage_offsets_m = {0.0, 1.1};
  EXPECT_NE(error_of(o).find("stage_offset_m"), std::string::npos) << error_of(o);
  o.stage_offsets_m = {0.3, 0.0};
  EXPECT_NE(error_of(o).find("stage_offsets_m"), std::string::npos) << error_of(o);
  o = StationPreset();
  o.start_time = "2026-06-31T00:00:00Z";
  EXPECT_NE(error_of(o).find("start_time"), std::string::npos) << error_of(o);
  o = StationPreset();
  o.videos_per_level = 3;
  EXPECT_NE(error_of(o).find("videos_per_level"), std::string::npos) << error_of(o);
  SimulateRequest q;
  q.preset = "station";
  q.videos = false;
  EXPECT_THROW(StationOptionsOf(q), InputError);
  q.videos = true;
  EXPECT_THROW(SurveyOptionsOf(q), InputError);  // the station is not one survey
  EXPECT_EQ(StationOptionsOf(q).survey.scene.water_level_m, SceneOptions().water_level_m);
}

}  // namespace
}  // namespace rivermetry
