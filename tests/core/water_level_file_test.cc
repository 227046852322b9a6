#include "core/water_level_file.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

std::string ErrorOf(const std::string& text) {
  try {
    WaterLevelFileFromJson(Json::parse(text), "wl.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(WaterLevelFile, RoundTripWithDetails) {
  const std::string path = testing::TempDir("core_water_level_file") + "/water_level.json";
  WaterLevelFile w;
  w.water_level_m = 100.352;
  w.standard_uncertainty_m = 0.004;
  w.source = "water-line observations";
  // The struct's values win over the same keys in the details; other details are kept in order.
  WriteWaterLevelFile(path, w, Json{{"water_level_m", 1.0}, {"used", 12}, {"std_m", 9.0}, {"warnings", Json::array()}});
  const Json j = LoadJsonFile(path);
  EXPECT_EQ(j.begin().key(), "water_level_m");
  EXPECT_EQ(j["used"], 12);
  EXPECT_FALSE(j.contains("std_m"));
  const WaterLevelFile r = ReadWaterLevelFile(path);
  EXPECT_EQ(r.water_level_m, 100.352);
  EXPECT_EQ(r.standard_uncertainty_m, 0.004);
  EXPECT_EQ(r.source, "water-line observations");
}

TEST(WaterLevelFile, OptionalKeysAndOlderSpellings) {
  const WaterLevelFile a = WaterLevelFileFromJson(Json::parse(R"({"water_level_m": 101})"), "wl.json");
  EXPECT_EQ(a.water_level_m, 101.0);
  EXPECT_FALSE(a.has_standard_uncertainty());
  EXPECT_EQ(a.source, "");
  EXPECT_FALSE(WaterLevelFileToJson(a).contains("standard_uncertainty_m"));
  EXPECT_FALSE(WaterLevelFileToJson(a).contains("source"));
  EXPECT_EQ(WaterLevelFileFromJson(Json::parse(R"({"water_level_m": 1, "water_level_std_m": 0.02})"), "w").standard_uncertainty_m, 0.02);
  EXPECT_EQ(WaterLevelFileFromJson(Json::parse(R"({"water_level_m": 1, "std_m": 0.03})"), "w").standard_uncertainty_m, 0.03);
  EXPECT_EQ(WaterLevelFileFromJson(Json::parse(R"({"water_level_m": 1, "uncertainty_m": 0})"), "w").standard_uncertainty_m, 0.0);
}

TEST(WaterLevelFile, BadInputNamesTheFileAndKey) {
  auto expect = [](const std::string& err, const std::string& needle) {
    EXPECT_NE(err.find("wl.json"), std::string::npos) << err;
    EXPECT_NE(err.find(needle), std::string::npos) << err;
  };
  expect(ErrorOf("[100.2]"), "JSON object");
  expect(ErrorOf("{}"), "missing key 'water_level_m'");
  expect(ErrorOf(R"({"water_level_m": "high"})"), "'water_level_m' must be a number (got \"high\")");
  expect(ErrorOf(R"({"water_level_m": 1, "standard_uncertainty_m": null})"), "'standard_uncertainty_m' must be a number");
  expect(ErrorOf(R"({"water_level_m": 1, "std_m": -0.1})"), "'std_m': standard uncertainty -0.1 m is negative");
  expect(ErrorOf(R"({"water_level_m": 1, "source": 3})"), "'source' must be a string");
  EXPECT_THROW(ReadWaterLevelFile("/nonexistent/water_level.json"), InputError);
  WaterLevelFile nan;
  EXPECT_THROW(WaterLevelFileToJson(nan), InputError);
}

}  // namespace
}  // namespace rivermetry
