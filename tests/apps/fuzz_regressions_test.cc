// Inputs found by the stage-level fuzz targets (fuzz/fuzz_json.cc, fuzz/fuzz_project.cc), kept under
// tests/data/fuzz_regressions/<target>/ and replayed exactly as the target does (fuzz_json: the first byte
// selects the reader). Each must give a result or an InputError; tests/core/fuzz_regressions_test.cc does
// the same for the core readers.
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "apps/project.h"
#include "bathymetry/section.h"
#include "bathymetry/water_level.h"
#include "core/camera_network.h"
#include "core/config.h"
#include "core/error.h"
#include "core/file_util.h"
#include "discharge/discharge_stage.h"
#include "refraction/camera_set.h"
#include "tests/test_util.h"
#include "velocimetry/ptv_io.h"
#include "velocimetry/pyorc_config.h"

namespace rivermetry {
namespace {

std::vector<std::string> Inputs(const std::string& target) {
  std::vector<std::string> files;
  const std::string dir = std::string(RIVERMETRY_SOURCE_DIR) + "/tests/data/fuzz_regressions/" + target;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.is_regular_file()) files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

// "ok" or the InputError's message; any other exception fails the test.
template <typename F>
std::string Outcome(const std::string& file, F&& f) {
  try {
    f();
    return "ok";
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << file << ": the reader threw a non-InputError exception: " << e.what();
    return "bad exception";
  }
}

TEST(FuzzRegressionsStages, JsonInputsGiveAResultOrAnInputError) {
  const std::string tmp = testing::TempDir("fuzz_regressions_json");
  const auto files = Inputs("fuzz_json");
  ASSERT_FALSE(files.empty());
  for (const auto& file : files) {
    const std::string bytes = ReadFileToString(file);
    if (bytes.empty()) continue;
    const std::string text = bytes.substr(1), path = tmp + "/in.json";
    WriteFileAtomic(path, text);
    switch (static_cast<uint8_t>(bytes[0]) % 8) {
      case 0: Outcome(file, [&] { ReadSectionLinesGeoJson(path); }); break;
      case 1: Outcome(file, [&] { CameraSetFromNetwork(ReadCameraNetwork(path), path); }); break;
      case 2: Outcome(file, [&] { PosedImagesFromNetwork(ReadCameraNetwork(path), path); }); break;
      case 3: Outcome(file, [&] { discharge::ReadWaterLevelJson(path); }); break;
      case 4: Outcome(file, [&] { ReadPoseJson(path); }); break;
      case 5: Outcome(file, [&] { ReadPyorcCameraConfig(path); }); break;
      case 6: Outcome(file, [&] { ParseWktPolygon(text, "wkt"); }); break;
      default: Outcome(file, [&] { ParseSectionLine(text, "fuzz", "line"); }); break;
    }
  }
  // The finding itself: a number literal beyond double range (nlohmann throws out_of_range 406).
  WriteFileAtomic(tmp + "/overflow.json", "{\"a\": 4e2029}");
  const std::string e = Outcome("overflow.json", [&] { LoadJsonFile(tmp + "/overflow.json"); });
  EXPECT_NE(e.find("overflow.json"), std::string::npos) << e;
}

TEST(FuzzRegressionsStages, ProjectInputsGiveAResultOrAnInputError) {
  const std::string tmp = testing::TempDir("fuzz_regressions_project");
  for (const auto& file : Inputs("fuzz_project")) {
    WriteFileAtomic(tmp + "/project.yaml", ReadFileToString(file));
    Outcome(file, [&] { ReadProject(tmp + "/project.yaml"); });
  }
  // The finding itself: a YAML complex key (here a sequence) where a plain name is expected: file and line.
  WriteFileAtomic(tmp + "/complex.yaml", "project:\n  name: x\n? [a, b]\n: 1\n");
  const std::string e = Outcome("complex.yaml", [&] { ReadProject(tmp + "/complex.yaml"); });
  EXPECT_NE(e.find("complex.yaml:3"), std::string::npos) << e;
  EXPECT_NE(e.find("not a plain name"), std::string::npos) << e;
}

}  // namespace
}  // namespace rivermetry
