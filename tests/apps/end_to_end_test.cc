// The small virtual river end to end through `rivermetry run` (the real COLMAP included), checked against
// the truth; then the caching contract on the real chain. One generation + one run for the whole suite.
#include <filesystem>

#include <gtest/gtest.h>

#include "apps/demo.h"
#include "apps/project.h"
#include "apps/run_project.h"
#include "core/file_util.h"
#include "simulation/survey.h"
#include "tests/test_util.h"

namespace fs = std::filesystem;

namespace rivermetry {
namespace {

// Tolerances for the `small` preset (640x480 photos at ~5 cm GSD, 640x360 videos of 2.5 s). Measured over
// runs here (COLMAP with 2 threads is not deterministic), since the underwater tie points stay out of the
// SfM adjustment: water level +0.0 cm; wetted areas -1.7 .. -6.4 %; section discharges -2.5 .. -18.8 % (the
// worst at sections with few tracks from the short clips: 175-195 tracks in all); mean discharge -8.7 ..
// -10.5 %; mean surface speed -0.5 .. +4.9 %. The accuracy targets of the issues are measured on the reach
// preset (`rivermetry demo`, README: mean discharge +0.4 %); these bounds keep the chain honest and catch
// regressions (the bed 4 cm too high before that fix gave areas down to -12 %) without failing on spread.
constexpr double kAreaTolerance = 0.10;
constexpr double kSectionQTolerance = 0.22;
constexpr double kMeanQTolerance = 0.15;
constexpr double kSpeedTolerance = 0.07;

class EndToEnd : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::TempDir("end_to_end"));
    SurveyOptions o = SurveyPreset("small");
    GenerateSurvey(o, *dir_ + "/survey");
    project_file_ = new std::string(WriteVirtualRiverProject(*dir_ + "/survey", *dir_ + "/run"));
    first_ = new RunResult(RunProject(ReadProject(*project_file_), {}));
    first_->summary["velocities_csv"] = *dir_ + "/run/ptv/velocities_all.csv";
    comparison_ = new Json(CompareWithTruth(*dir_ + "/survey", first_->summary, &text_));
    std::cout << text_;
  }
  static void TearDownTestSuite() {
    delete first_;
    delete comparison_;
    delete project_file_;
    delete dir_;
  }
  static const Json& Row(const std::string& prefix) {
    for (const auto& r : (*comparison_)["rows"])
      if (r["quantity"].get<std::string>().rfind(prefix, 0) == 0) return r;
    ADD_FAILURE() << "no comparison row " << prefix;
    static Json empty = Json{{"measured", 0.0}, {"true", 1.0}};
    return empty;
  }
  static double RelErr(const Json& r) {
    return (r["measured"].get<double>() - r["true"].get<double>()) / r["true"].get<double>();
  }
  static std::string* dir_;
  static std::string* project_file_;
  static RunResult* first_;
  static Json* comparison_;
  static std::string text_;
};
std::string* EndToEnd::dir_ = nullptr;
std::string* EndToEnd::project_file_ = nullptr;
RunResult* EndToEnd::first_ = nullptr;
Json* EndToEnd::comparison_ = nullptr;
std::string EndToEnd::text_;

TEST_F(EndToEnd, EveryStageRanAndWroteItsOutputs) {
  ASSERT_EQ(first_->stages.size(), 7u);
  for (const auto& s : first_->stages) EXPECT_FALSE(s.skipped) << s.name;
  for (const char* f : {"sfm/cameras.json", "sfm/dense.ply", "water_level/water_level.json",
                        "refraction/refraction_cloud.ply", "surface/dem.tif", "surface/mesh.ply", "sections/sections.json",
                        "ptv/velocities_all.csv", "report/report.html", "report/summary.json"})
    EXPECT_TRUE(FileExists(*dir_ + "/run/" + f)) << f;
  // The report says what each correcting stage did.
  const std::string html = ReadFileToString(*dir_ + "/run/report/report.html");
  for (const char* text : {"Tie points seen through the water", "Refraction correction", "underwater points corrected",
                           "left out in favour of near-vertical rays"})
    EXPECT_NE(html.find(text), std::string::npos) << text;
}

TEST_F(EndToEnd, WaterLevelWithinOneCentimetre) {
  const Json& r = Row("water level");
  EXPECT_NEAR(r["measured"].get<double>(), r["true"].get<double>(), 0.01);
}

TEST_F(EndToEnd, WettedAreaAndDischargeAgainstTruth) {
  int sections = 0;
  for (const auto& r : (*comparison_)["rows"]) {
    const std::string q = r["quantity"];
    if (q.find("wetted area") != std::string::npos) {
      ++sections;
      EXPECT_LT(std::abs(RelErr(r)), kAreaTolerance) << q;
    }
    if (q.find(" discharge (m") != std::string::npos) {
      EXPECT_LT(std::abs(RelErr(r)), kSectionQTolerance) << q;
    }
  }
  EXPECT_GE(sections, 4);
  EXPECT_LT(std::abs(RelErr(Row("discharge, mean over sections"))), kMeanQTolerance);
}

TEST_F(EndToEnd, MeanSurfaceSpeedAgainstTheTrueFieldAtTheTracks) {
  const Json& r = Row("mean surface speed");
  EXPECT_LT(std::abs(RelErr(r)), kSpeedTolerance);
}

TEST_F(EndToEnd, UnchangedProjectSkipsEveryStageAndOneOptionRerunsOnlyItsStage) {
  const RunResult again = RunProject(ReadProject(*project_file_), {});
  for (const auto& s : again.stages) EXPECT_TRUE(s.skipped) << s.name << " re-ran although nothing changed";
  // Change one discharge option: only discharge re-runs.
  std::string y = ReadFileToString(*project_file_);
  y += "discharge:\n  station_count: 31\n";
  WriteFileAtomic(*project_file_, y);
  const RunResult changed = RunProject(ReadProject(*project_file_), {});
  for (const auto& s : changed.stages) EXPECT_EQ(s.skipped, s.name != "discharge") << s.name;
}

}  // namespace
}  // namespace rivermetry
