#include "core/profile.h"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "core/csv.h"
#include "core/error.h"

namespace rivermetry {

void CheckProfilePoints(const std::vector<ProfilePoint>& points, const std::string& what) {
  if (points.size() < 2) ThrowInput("{}: a profile needs at least 2 points (has {})", what, points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const ProfilePoint& p = points[i];
    if (!std::isfinite(p.station_m) || !p.point_in_world.allFinite())
      ThrowInput("{}: profile point {} is not finite (station {}, x {}, y {}, z {})", what, i, p.station_m,
                 p.point_in_world.x(), p.point_in_world.y(), p.point_in_world.z());
    if (i > 0 && p.station_m < points[i - 1].station_m)
      ThrowInput("{}: profile stations must not decrease (point {} at {} m after {} m)", what, i, p.station_m,
                 points[i - 1].station_m);
  }
}

const ProfileTableSection& ProfileTable::Select(const std::string& id) const {
  if (id.empty()) {
    if (sections.size() > 1)
      ThrowInput("{}: holds {} sections (column '{}'); choose one with the section id", path, sections.size(),
                 section_column);
    return sections.front();
  }
  if (section_column.empty())
    ThrowInput("{}: section id '{}' requested but the file has no 'section' or 'id' column", path, id);
  for (const auto& s : sections)
    if (s.id == id) return s;
  ThrowInput("{}: no section with id '{}'", path, id);
}

ProfileTable ReadProfileTable(const std::string& path) {
  const CsvTable t = CsvTable::Read(path);
  const int cx = t.Column("x"), cy = t.Column("y"), cz = t.Column("z");
  int cs = t.Find("station");
  if (cs < 0) cs = t.Find("station_m");
  int cid = t.Find("section");
  if (cid < 0) cid = t.Find("id");
  const int cseg = t.Find("segment");
  ProfileTable table;
  table.path = path;
  table.has_stations = cs >= 0;
  if (cid >= 0) table.section_column = t.header()[cid];
  if (t.rows() == 0) ThrowInput("{}: no profile points", path);
  for (size_t r = 0; r < t.rows(); ++r) {
    const std::string id = cid >= 0 ? t.Cell(r, cid) : std::string();
    ProfileTableSection* sec = nullptr;
    for (auto& s : table.sections)
      if (s.id == id) sec = &s;
    if (!sec) {
      table.sections.push_back({});
      sec = &table.sections.back();
      sec->id = id;
    }
    ProfilePoint p;
    p.station_m = cs >= 0 ? t.Number(r, cs) : std::numeric_limits<double>::quiet_NaN();
    p.point_in_world = Eigen::Vector3d(t.Number(r, cx), t.Number(r, cy), t.Number(r, cz));
    sec->points.push_back(p);
    if (cseg >= 0) sec->segments.push_back(t.Integer(r, cseg));
    sec->lines.push_back(static_cast<size_t>(t.LineOf(r)));
  }
  return table;
}

void WriteProfileTable(const std::string& path, const std::vector<ProfilePoint>& points,
                       const std::vector<int64_t>& segments) {
  if (!segments.empty() && segments.size() != points.size())
    ThrowInput("{}: {} segment numbers for {} profile points", path, segments.size(), points.size());
  std::vector<std::vector<std::string>> rows;
  rows.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const ProfilePoint& q = points[i];
    rows.push_back({fmt::format("{:.4f}", q.station_m), fmt::format("{:.4f}", q.point_in_world.x()),
                    fmt::format("{:.4f}", q.point_in_world.y()), fmt::format("{:.4f}", q.point_in_world.z())});
    if (!segments.empty()) rows.back().push_back(std::to_string(segments[i]));
  }
  std::vector<std::string> header = {"station_m", "x", "y", "z"};
  if (!segments.empty()) header.push_back("segment");
  WriteCsv(path, header, rows);
}

}  // namespace rivermetry
