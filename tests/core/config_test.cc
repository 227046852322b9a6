#include "core/config.h"

#include <gtest/gtest.h>

#include "core/file_util.h"
#include "core/svg_plot.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

TEST(Yaml, WrongTypeNamesFileLineKeyAndValue) {
  const std::string dir = testing::TempDir("yaml_type");
  WriteFileAtomic(dir + "/p.yaml", "ptv:\n  template_size_px: 10\n  frame_rate_hz: fast\n");
  const YamlReader r(LoadYamlFile(dir + "/p.yaml"), dir + "/p.yaml");
  EXPECT_EQ(r.Child("ptv").Required<int>("template_size_px"), 10);
  try {
    r.Child("ptv").Required<double>("frame_rate_hz");
    FAIL();
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("p.yaml:3"), std::string::npos) << m;
    EXPECT_NE(m.find("ptv.frame_rate_hz"), std::string::npos) << m;
    EXPECT_NE(m.find("'fast'"), std::string::npos) << m;
  }
  EXPECT_DOUBLE_EQ(r.Child("sfm").Optional<double>("x", 2.5), 2.5);
}

TEST(Yaml, MissingAndUnknownKeysAndSyntaxErrors) {
  const std::string dir = testing::TempDir("yaml_keys");
  WriteFileAtomic(dir + "/p.yaml", "water_levle_m: 100.2\n");
  const YamlReader r(LoadYamlFile(dir + "/p.yaml"), dir + "/p.yaml");
  EXPECT_THROW(r.Required<double>("water_level_m"), InputError);
  try {
    r.RejectUnknownKeys({"water_level_m"});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown key 'water_levle_m'"), std::string::npos) << e.what();
  }
  WriteFileAtomic(dir + "/bad.yaml", "a: [1, 2\nb: 3\n");
  EXPECT_THROW(LoadYamlFile(dir + "/bad.yaml"), InputError);
}

TEST(Numbers, StrictParsing) {
  EXPECT_DOUBLE_EQ(ParseDouble(" 1.5e3 ", "v"), 1500.0);
  EXPECT_THROW(ParseDouble("1.5x", "v"), InputError);
  EXPECT_THROW(ParseDouble("", "v"), InputError);
  EXPECT_THROW(ParseDouble("inf", "v"), InputError);
  EXPECT_EQ(ParseInt("-42", "v"), -42);
  EXPECT_THROW(ParseInt("4.2", "v"), InputError);
}

TEST(Json, SyntaxErrorNamesTheFile) {
  const std::string dir = testing::TempDir("json_bad");
  WriteFileAtomic(dir + "/s.json", "{\"a\": 1,,}");
  try {
    LoadJsonFile(dir + "/s.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("s.json"), std::string::npos);
  }
}

TEST(AtomicFile, UncommittedOutputLeavesNothingBehind) {
  const std::string dir = testing::TempDir("atomic");
  {
    AtomicFile f(dir + "/out.txt");
    WriteFileAtomic(f.temp_path(), "partial");
    // no Commit(): destroyed as if a stage had thrown
  }
  EXPECT_FALSE(FileExists(dir + "/out.txt"));
  EXPECT_TRUE(std::filesystem::is_empty(dir));
  WriteFileAtomic(dir + "/out.txt", "done");
  EXPECT_EQ(ReadFileToString(dir + "/out.txt"), "done");
}

TEST(SvgPlot, RendersEscapedTextAndEveryItem) {
  SvgPlot p("Section <A> & B", "station (m)", "z (m)");
  p.AddLine({0, 1, 2}, {100, 99, 100}, "#000", 1.5, "bed");
  p.AddPolygon({0, 1, 2}, {100, 99, 100}, "#39f");
  p.AddArrows({0}, {0}, {1}, {1}, "red");
  const std::string s = p.Render();
  EXPECT_NE(s.find("Section &lt;A&gt; &amp; B"), std::string::npos);
  EXPECT_NE(s.find("<polyline"), std::string::npos);
  EXPECT_NE(s.find("<polygon"), std::string::npos);
  EXPECT_NE(s.find("bed"), std::string::npos);
}

}  // namespace
}  // namespace rivermetry
