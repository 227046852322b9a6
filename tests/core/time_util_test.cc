#include "core/time_util.h"

#include <ctime>
#include <random>

#include <gtest/gtest.h>

#include "core/error.h"

namespace rivermetry {
namespace {

// The C library's timegm as the independent reference.
double LibcUtc(int y, int mo, int d, int h, int mi, int s) {
  std::tm tm{};
  tm.tm_year = y - 1900;
  tm.tm_mon = mo - 1;
  tm.tm_mday = d;
  tm.tm_hour = h;
  tm.tm_min = mi;
  tm.tm_sec = s;
  return static_cast<double>(timegm(&tm));
}

TEST(TimeUtil, ParsesIsoTimesAgainstTimegm) {
  std::mt19937 rng(7);
  for (int i = 0; i < 500; ++i) {
    const int y = 1971 + rng() % 100, mo = 1 + rng() % 12, d = 1 + rng() % 28, h = rng() % 24, mi = rng() % 60,
              s = rng() % 60;
    const std::string text = fmt::format("{:04d}-{:02d}-{:02d}T{:02d}:{:02d}:{:02d}Z", y, mo, d, h, mi, s);
    const auto t = ParseIsoTime(text);
    ASSERT_TRUE(t) << text;
    EXPECT_EQ(*t, LibcUtc(y, mo, d, h, mi, s)) << text;
    EXPECT_EQ(FormatIsoTime(*t), text);
  }
}

TEST(TimeUtil, ZonesFractionsAndSpellings) {
  const double noon = LibcUtc(2026, 6, 1, 12, 0, 0);
  EXPECT_EQ(*ParseIsoTime("2026-06-01T12:00:00Z"), noon);
  EXPECT_EQ(*ParseIsoTime("2026-06-01 12:00:00"), noon);  // no zone: UTC
  EXPECT_EQ(*ParseIsoTime("2026-06-01T14:00:00+02:00"), noon);
  EXPECT_EQ(*ParseIsoTime("2026-06-01T14:00+0200"), noon);
  EXPECT_EQ(*ParseIsoTime("2026-06-01T07:30:00-04:30"), noon);
  EXPECT_EQ(*ParseIsoTime("  2026-06-01T12:00Z \r"), noon);
  EXPECT_DOUBLE_EQ(*ParseIsoTime("2026-06-01T12:00:00.25Z"), noon + 0.25);
  EXPECT_EQ(FormatIsoTime(noon + 0.25), "2026-06-01T12:00:00.250Z");
  EXPECT_EQ(*ParseIsoTime("2024-02-29T00:00:00Z"), LibcUtc(2024, 2, 29, 0, 0, 0));
  for (const char* bad : {"", "2026-06-01", "2026-13-01T00:00:00Z", "2025-02-29T00:00:00Z", "2026-06-01T24:00:00Z",
                          "2026-06-01T12:00:00Q", "2026-6-1T12:00:00Z", "12:00:00", "2026-06-01T12:00:00.Z",
                          "2026-06-01T12:00:00Zjunk"})
    EXPECT_FALSE(ParseIsoTime(bad)) << bad;
  try {
    ParseIsoTimeOrThrow("yesterday", "gauge.csv:3: column 'time'");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("gauge.csv:3: column 'time': 'yesterday' is not an ISO 8601 time"),
              std::string::npos);
  }
}

TEST(TimeUtil, FileNamePatterns) {
  EXPECT_EQ(*TimeFromPattern("station_20260601T061500Z", "station_%Y%m%dT%H%M%SZ"), LibcUtc(2026, 6, 1, 6, 15, 0));
  EXPECT_EQ(*TimeFromPattern("CAM3-2026-06-01_06-15", "*-%Y-%m-%d_%H-%M"), LibcUtc(2026, 6, 1, 6, 15, 0));
  EXPECT_EQ(*TimeFromPattern("2026_152_0615", "%Y_%j_%H%M"), LibcUtc(2026, 6, 1, 6, 15, 0));  // day 152 = 1 June
  EXPECT_EQ(*TimeFromPattern("100%_20260601", "100%%_%Y%m%d"), LibcUtc(2026, 6, 1, 0, 0, 0));
  EXPECT_FALSE(TimeFromPattern("station_20260601T061500", "station_%Y%m%dT%H%M%SZ"));  // Z missing
  EXPECT_FALSE(TimeFromPattern("station_20261301T061500Z", "station_%Y%m%dT%H%M%SZ"));  // month 13
  EXPECT_FALSE(TimeFromPattern("clip_0001", "station_%Y%m%dT%H%M%SZ"));
  EXPECT_THROW(TimeFromPattern("x", "%Y-%b"), InputError);
}

}  // namespace
}  // namespace rivermetry
