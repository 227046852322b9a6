#include "core/config.h"

#include <cmath>
#include <string>
#include <vector>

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

// Viridis against matplotlib's table: its ends and its middle (0.5: #21918c in matplotlib; the 9-stop table gives
// #21908d, one unit off in two channels).
TEST(SvgPlot, ViridisEndsAndMiddle) {
  EXPECT_EQ(ViridisColor(0.0), "#440154");
  EXPECT_EQ(ViridisColor(1.0), "#fde725");
  EXPECT_EQ(ViridisColor(-3.0), "#440154");  // clamped
  EXPECT_EQ(ViridisColor(std::nan("")), "#440154");
  const std::string mid = ViridisColor(0.5);
  const auto channel = [&](int i) { return std::stoi(mid.substr(1 + 2 * i, 2), nullptr, 16); };
  EXPECT_NEAR(channel(0), 0x21, 1);
  EXPECT_NEAR(channel(1), 0x91, 1);
  EXPECT_NEAR(channel(2), 0x8c, 1);
}

// Arrows coloured by a value: the slowest arrow gets the scale's start colour, the fastest its end (the scale runs
// from the 2nd to the 98th percentile, so an outlier is clamped, not stretching the scale); a colour bar with the
// value's label and the scale's ends.
TEST(SvgPlot, ArrowsColouredByValueWithAColourBar) {
  SvgPlot p("plan", "x", "y");
  std::vector<double> x, y, dx, dy, v;
  for (int i = 0; i <= 100; ++i) {
    x.push_back(i);
    y.push_back(0);
    dx.push_back(0.5);
    dy.push_back(0);
    v.push_back(i == 100 ? 50.0 : 0.01 * i);  // one outlier
  }
  p.AddArrows(x, y, dx, dy, v, "speed (m/s)");
  const std::string s = p.Render(900, 500);
  EXPECT_NE(s.find("stroke=\"#440154\""), std::string::npos);  // the slowest arrows
  EXPECT_NE(s.find("stroke=\"#fde725\""), std::string::npos);  // the fastest, the outlier clamped to it
  EXPECT_NE(s.find(">speed (m/s)</text>"), std::string::npos);
  EXPECT_NE(s.find(">0.02</text>"), std::string::npos);  // the scale from the 2nd percentile (0.02) ...
  EXPECT_NE(s.find(">0.98</text>"), std::string::npos);  // ... to the 98th (0.98), not to the outlier
  EXPECT_EQ(s.find(">50</text>"), std::string::npos);
}

// A long legend entry stays inside the plot: the legend is as wide as its longest entry.
TEST(SvgPlot, LegendFitsItsLongestEntry) {
  SvgPlot p("t", "x", "y");
  const std::string entry(60, 'w');
  p.AddLine({0, 1}, {0, 1}, "#000", 1.5, entry);
  const std::string s = p.Render(900, 500);
  const size_t at = s.find(">" + entry + "<");
  ASSERT_NE(at, std::string::npos);
  const size_t xpos = s.rfind("<text x=\"", at);
  const double x = std::stod(s.substr(xpos + 9));
  EXPECT_GT(x, 85);                        // inside the plot area (left margin 85 px) ...
  EXPECT_LT(x + 7.0 * 60, 900 - 20 + 1);   // ... and its text ends before the right edge
}

}  // namespace
}  // namespace rivermetry
