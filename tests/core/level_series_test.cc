#include "core/level_series.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "core/time_util.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

std::string Csv(const std::string& name, const std::string& text) {
  const std::string path = testing::TempDir("level_series") + "/" + name;
  WriteFileAtomic(path, text);
  return path;
}

double T(const char* iso) { return *ParseIsoTime(iso); }

TEST(LevelSeries, InterpolatesLinearlyWithItsUncertainty) {
  const LevelSeries s = ReadLevelSeries(Csv("g.csv",
                                            "time,level_m,u_level_m\n"
                                            "2026-06-01T00:30:00Z,100.40,0.004\n"  // out of order on purpose
                                            "2026-06-01T00:00:00Z,100.10,0.002\n"
                                            "2026-06-01T00:00:00Z,100.10,0.002\n"  // an exact duplicate: one row
                                            "2026-06-01T03:00:00Z,100.00,0.002\n"));
  ASSERT_EQ(s.samples.size(), 3u);
  EXPECT_TRUE(s.has_uncertainty);
  InterpolatedLevel l = InterpolateLevel(s, T("2026-06-01T00:10:00Z"), 3600);
  ASSERT_TRUE(l.ok) << l.reason;
  EXPECT_NEAR(l.level_m, 100.20, 1e-12);
  EXPECT_NEAR(l.u_m, 0.002 + (0.004 - 0.002) / 3, 1e-12);
  l = InterpolateLevel(s, T("2026-06-01T00:30:00Z"), 3600);
  EXPECT_TRUE(l.ok);
  EXPECT_EQ(l.level_m, 100.40);
  // 00:30 -> 03:00 is a 2.5 h gap.
  l = InterpolateLevel(s, T("2026-06-01T01:00:00Z"), 3600);
  EXPECT_FALSE(l.ok);
  EXPECT_NE(l.reason.find("gap of 9000 s"), std::string::npos) << l.reason;
  EXPECT_TRUE(InterpolateLevel(s, T("2026-06-01T01:00:00Z"), 9000).ok);
  l = InterpolateLevel(s, T("2026-05-31T23:59:00Z"), 3600);
  EXPECT_FALSE(l.ok);
  EXPECT_NE(l.reason.find("before the gauge series"), std::string::npos) << l.reason;
  l = InterpolateLevel(s, T("2026-05-31T23:59:00Z"), 3600, 120);
  EXPECT_TRUE(l.ok);
  EXPECT_EQ(l.level_m, 100.10);
  EXPECT_FALSE(InterpolateLevel(s, T("2026-06-01T03:00:01Z"), 3600).ok);
}

TEST(LevelSeries, OtherColumnNamesAndNoUncertainty) {
  const LevelSeries s = ReadLevelSeries(Csv("h.csv", "timestamp,h_m\n2026-06-01T00:00:00+02:00,1.5\n"));
  EXPECT_FALSE(s.has_uncertainty);
  EXPECT_EQ(s.samples[0].time_unix_s, T("2026-05-31T22:00:00Z"));
  const InterpolatedLevel l = InterpolateLevel(s, T("2026-05-31T22:00:00Z"), 60);
  EXPECT_TRUE(l.ok);
  EXPECT_EQ(l.u_m, 0);
}

TEST(LevelSeries, BadFilesNameLineAndColumn) {
  auto err = [](const std::string& name, const std::string& text) {
    try {
      ReadLevelSeries(Csv(name, text));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(err("a.csv", "level_m\n1\n").find("a.csv: no time column"), std::string::npos);
  EXPECT_NE(err("b.csv", "time,x\n2026-06-01T00:00:00Z,1\n").find("b.csv: no level column"), std::string::npos);
  EXPECT_NE(err("c.csv", "time,level_m\n2026-06-01T00:00:00Z,1\nnoon,2\n").find("c.csv:3: column 'time': 'noon'"),
            std::string::npos);
  EXPECT_NE(err("d.csv", "time,level_m\n2026-06-01T00:00:00Z,abc\n").find("d.csv:2"), std::string::npos);
  EXPECT_NE(err("e.csv", "time,level_m,u_level_m\n2026-06-01T00:00:00Z,1,-0.1\n").find("must be a finite uncertainty"),
            std::string::npos);
  EXPECT_NE(err("f.csv", "time,level_m\n2026-06-01T00:00:00Z,1\n2026-06-01T00:00:00Z,2\n")
                .find("lines 2 and 3 give the same time"),
            std::string::npos);
  EXPECT_NE(err("g.csv", "time,level_m\n").find("has no rows"), std::string::npos);
}

}  // namespace
}  // namespace rivermetry
