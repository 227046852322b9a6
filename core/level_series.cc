#include "core/level_series.h"

#include <algorithm>
#include <cmath>

#include "core/csv.h"
#include "core/error.h"
#include "core/time_util.h"

namespace rivermetry {
namespace {

int FirstColumn(const CsvTable& t, std::initializer_list<const char*> names) {
  for (const char* n : names)
    if (t.Find(n) >= 0) return t.Find(n);
  return -1;
}

}  // namespace

LevelSeries ReadLevelSeries(const std::string& path) {
  const CsvTable t = CsvTable::Read(path);
  LevelSeries s;
  s.file = path;
  const int tc = FirstColumn(t, {"time", "timestamp", "datetime"});
  const int lc = FirstColumn(t, {"level_m", "h_m", "stage_m", "level"});
  const int uc = FirstColumn(t, {"u_level_m", "u_m", "std_m"});
  if (tc < 0) ThrowInput("{}: no time column (time, timestamp or datetime; ISO 8601)", path);
  if (lc < 0) ThrowInput("{}: no level column (level_m, h_m, stage_m or level)", path);
  s.has_uncertainty = uc >= 0;
  for (size_t r = 0; r < t.rows(); ++r) {
    LevelSample x;
    x.line = t.LineOf(r);
    x.time_unix_s = ParseIsoTimeOrThrow(t.Cell(r, tc), fmt::format("{}:{}: column '{}'", path, x.line, t.header()[tc]));
    x.level_m = t.Number(r, lc);
    if (!std::isfinite(x.level_m))
      ThrowInput("{}:{}: column '{}' value '{}' is not a finite level", path, x.line, t.header()[lc], t.Cell(r, lc));
    if (uc >= 0) {
      x.u_m = t.Number(r, uc);
      if (!(x.u_m >= 0) || !std::isfinite(x.u_m))
        ThrowInput("{}:{}: column '{}' value '{}' must be a finite uncertainty >= 0", path, x.line, t.header()[uc],
                   t.Cell(r, uc));
    }
    s.samples.push_back(x);
  }
  if (s.samples.empty()) ThrowInput("{}: the level series has no rows", path);
  std::stable_sort(s.samples.begin(), s.samples.end(),
                   [](const LevelSample& a, const LevelSample& b) { return a.time_unix_s < b.time_unix_s; });
  std::vector<LevelSample> unique;
  for (const auto& x : s.samples) {
    if (!unique.empty() && unique.back().time_unix_s == x.time_unix_s) {
      if (unique.back().level_m != x.level_m)
        ThrowInput("{}: lines {} and {} give the same time {} different levels ({} and {} m)", path, unique.back().line,
                   x.line, FormatIsoTime(x.time_unix_s), unique.back().level_m, x.level_m);
      continue;
    }
    unique.push_back(x);
  }
  s.samples = std::move(unique);
  return s;
}

InterpolatedLevel InterpolateLevel(const LevelSeries& s, double t, double max_gap_s, double tolerance_s) {
  InterpolatedLevel r;
  const auto& v = s.samples;
  if (v.empty()) {
    r.reason = fmt::format("{}: no samples", s.file);
    return r;
  }
  auto take = [&](const LevelSample& x) {
    r.ok = true;
    r.level_m = x.level_m;
    r.u_m = std::max(0.0, x.u_m);
    return r;
  };
  if (t < v.front().time_unix_s) {
    if (v.front().time_unix_s - t <= tolerance_s) return take(v.front());
    r.reason = fmt::format("{} is before the gauge series {} starts ({})", FormatIsoTime(t), s.file,
                           FormatIsoTime(v.front().time_unix_s));
    return r;
  }
  if (t > v.back().time_unix_s) {
    if (t - v.back().time_unix_s <= tolerance_s) return take(v.back());
    r.reason = fmt::format("{} is after the gauge series {} ends ({})", FormatIsoTime(t), s.file,
                           FormatIsoTime(v.back().time_unix_s));
    return r;
  }
  const auto hi = std::lower_bound(v.begin(), v.end(), t,
                                   [](const LevelSample& x, double tt) { return x.time_unix_s < tt; });
  if (hi->time_unix_s == t) return take(*hi);
  const auto lo = hi - 1;
  r.gap_s = hi->time_unix_s - lo->time_unix_s;
  if (r.gap_s > max_gap_s) {
    r.reason = fmt::format("the gauge series {} has a gap of {:.0f} s around {} (lines {}-{}; at most {:.0f} s allowed)",
                           s.file, r.gap_s, FormatIsoTime(t), lo->line, hi->line, max_gap_s);
    return r;
  }
  const double w = (t - lo->time_unix_s) / r.gap_s;
  r.ok = true;
  r.level_m = (1 - w) * lo->level_m + w * hi->level_m;
  r.u_m = (1 - w) * std::max(0.0, lo->u_m) + w * std::max(0.0, hi->u_m);
  return r;
}

}  // namespace rivermetry
