#include "discharge/tracks.h"

#include <cmath>

#include "core/csv.h"
#include <fmt/ranges.h>

#include "core/error.h"

namespace rivermetry::discharge {
namespace {

int FindAny(const CsvTable& t, const std::vector<std::string>& names, const std::string& what) {
  for (const auto& n : names) {
    const int c = t.Find(n);
    if (c >= 0) return c;
  }
  std::string have;
  for (const auto& h : t.header()) have += (have.empty() ? "" : ",") + h;
  ThrowInput("{}: missing the {} column (one of {}; have: {})", t.name(), what, fmt::join(names, "|"), have);
}

}  // namespace

std::vector<SurfaceTrack> ReadTracksCsv(const std::string& path, int* skipped_rows) {
  const CsvTable t = CsvTable::Read(path);
  const int cstatus = t.Find("status");
  int skipped = 0;
  const int cx = FindAny(t, {"x", "e", "east", "easting", "x_m"}, "easting");
  const int cy = FindAny(t, {"y", "n", "north", "northing", "y_m"}, "northing");
  const int cvx = FindAny(t, {"vx", "ve", "v_e", "vx_mps", "vx_m_s", "u_east_ms", "u_east_m_s"}, "east velocity");
  const int cvy = FindAny(t, {"vy", "vn", "v_n", "vy_mps", "vy_m_s", "u_north_ms", "u_north_m_s"}, "north velocity");
  std::vector<SurfaceTrack> out;
  out.reserve(t.rows());
  for (size_t r = 0; r < t.rows(); ++r) {
    if (cstatus >= 0 && t.Cell(r, cstatus) != "kept") {
      ++skipped;
      continue;
    }
    SurfaceTrack s;
    s.position_in_world = {t.Number(r, cx), t.Number(r, cy)};
    s.velocity_m_s = {t.Number(r, cvx), t.Number(r, cvy)};
    if (!s.position_in_world.allFinite() || !s.velocity_m_s.allFinite())
      ThrowInput("{}:{}: non-finite track value", path, t.LineOf(r));
    out.push_back(s);
  }
  if (skipped_rows) *skipped_rows = skipped;
  if (out.empty() && skipped > 0)
    ThrowInput("{}: no kept track (all {} rows have a status other than 'kept')", path, skipped);
  if (out.empty()) ThrowInput("{}: no tracks (the file has a header but no rows)", path);
  return out;
}

void WriteTracksCsv(const std::string& path, const std::vector<SurfaceTrack>& tracks) {
  std::vector<std::vector<std::string>> rows;
  rows.reserve(tracks.size());
  for (const auto& s : tracks)
    rows.push_back({fmt::format("{:.4f}", s.position_in_world.x()), fmt::format("{:.4f}", s.position_in_world.y()),
                    fmt::format("{:.6f}", s.velocity_m_s.x()), fmt::format("{:.6f}", s.velocity_m_s.y())});
  WriteCsv(path, {"x", "y", "vx_m_s", "vy_m_s"}, rows);
}

}  // namespace rivermetry::discharge
