// A water-level (stage) time series, as a gauge logger exports it: the levels a station batch (apps/batch.h) gives
// each video by the video's time.
//
//   time,level_m,u_level_m
//   2026-06-01T00:00:00Z,100.012,0.003
//
// `time` is ISO 8601 (core/time_util.h; no zone = UTC); the level column may also be called h_m, stage_m or level;
// the optional standard uncertainty u_level_m (or u_m, std_m). Rows are sorted by time on reading; two rows with the
// same time are an error when their levels differ, one row otherwise.
#pragma once

#include <string>
#include <vector>

namespace rivermetry {

struct LevelSample {
  double time_unix_s = 0;
  double level_m = 0;
  double u_m = -1;  // -1 when the file gives no uncertainty
  int line = 0;     // line in the file
};

struct LevelSeries {
  std::string file;
  std::vector<LevelSample> samples;  // sorted by time
  bool has_uncertainty = false;      // the file has an uncertainty column
};

// InputError naming the file, line, column and value: a missing column, a time or a number that does not parse, a
// negative uncertainty, conflicting duplicates, fewer than one row.
LevelSeries ReadLevelSeries(const std::string& path);

struct InterpolatedLevel {
  bool ok = false;
  double level_m = 0;
  double u_m = 0;      // the samples' uncertainty interpolated (0 when the file has none)
  std::string reason;  // why not ok: before the first / after the last sample, or a gap longer than max_gap_s
  double gap_s = 0;    // time between the two samples used
};

// Linear interpolation between the samples around time t (a sample at t exactly is taken as it is). Not ok when t
// lies outside the series by more than `tolerance_s`, or between two samples farther apart than max_gap_s (the gauge
// was down: the level is unknown there).
InterpolatedLevel InterpolateLevel(const LevelSeries& series, double t, double max_gap_s, double tolerance_s = 0);

}  // namespace rivermetry
