#include "bathymetry/section.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <fmt/format.h>

#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/geodesy.h"
#include "core/svg_plot.h"

namespace rivermetry {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kStationEps = 1e-9;

}  // namespace

// ---- Profile ---------------------------------------------------------------------------------------------

bool Profile::SegmentInGap(size_t i) const {
  const double s0 = points[i].station_m, s1 = points[i + 1].station_m;
  for (const ProfileGap& g : gaps)
    if (g.from_station_m < s1 - kStationEps && g.to_station_m > s0 + kStationEps) return true;
  return false;
}

double Profile::ElevationAt(double s) const {
  if (points.empty() || !(s >= points.front().station_m) || !(s <= points.back().station_m)) return kNaN;
  for (const ProfileGap& g : gaps)
    if (s > g.from_station_m + kStationEps && s < g.to_station_m - kStationEps) return kNaN;
  auto it = std::upper_bound(points.begin(), points.end(), s,
                             [](double v, const ProfilePoint& p) { return v < p.station_m; });
  if (it == points.end()) return points.back().point_in_world.z();
  if (it == points.begin()) return points.front().point_in_world.z();
  const ProfilePoint& b = *it;
  const ProfilePoint& a = *(it - 1);
  const double ds = b.station_m - a.station_m;
  if (ds <= 0) return std::min(a.point_in_world.z(), b.point_in_world.z());
  return a.point_in_world.z() + (b.point_in_world.z() - a.point_in_world.z()) * (s - a.station_m) / ds;
}

double Profile::MinElevation() const {
  double m = std::numeric_limits<double>::infinity();
  for (const auto& p : points) m = std::min(m, p.point_in_world.z());
  return m;
}
double Profile::MaxElevation() const {
  double m = -std::numeric_limits<double>::infinity();
  for (const auto& p : points) m = std::max(m, p.point_in_world.z());
  return m;
}

void Profile::Check(const std::string& what) const {
  CheckProfilePoints(points, what);
  for (size_t k = 0; k < gaps.size(); ++k) {
    if (!(gaps[k].to_station_m > gaps[k].from_station_m))
      ThrowInput("{}: gap {} is empty or reversed ({} .. {} m)", what, k, gaps[k].from_station_m, gaps[k].to_station_m);
  }
}

// ---- Hydraulic geometry ---------------------------------------------------------------------------------

HydraulicGeometry ComputeHydraulicGeometry(const Profile& profile, double h) {
  profile.Check("hydraulic geometry");
  if (!std::isfinite(h)) ThrowInput("hydraulic geometry: water level {} is not finite", h);
  HydraulicGeometry g;
  g.water_level_m = h;
  const auto& pts = profile.points;
  bool in_part = false;
  WettedPart cur;
  auto close_part = [&](double end_s, bool open) {
    cur.to_station_m = end_s;
    cur.open_end = open;
    g.parts.push_back(cur);
    in_part = false;
  };
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    if (profile.SegmentInGap(i)) {
      if (in_part) close_part(pts[i].station_m, true);
      continue;
    }
    const double s0 = pts[i].station_m, s1 = pts[i + 1].station_m;
    const double d0 = h - pts[i].point_in_world.z(), d1 = h - pts[i + 1].point_in_world.z();
    if (d0 <= 0 && d1 <= 0) {
      if (in_part) close_part(s0, false);  // defensive: a part always closes at its crossing
      continue;
    }
    double a = s0, b = s1, da = d0, db = d1;
    double za = pts[i].point_in_world.z(), zb = pts[i + 1].point_in_world.z();
    if (d0 <= 0) {  // enters the water within the segment
      const double t = d0 / (d0 - d1);
      a = s0 + t * (s1 - s0);
      za = h;
      da = 0;
    } else if (d1 <= 0) {  // leaves the water
      const double t = d0 / (d0 - d1);
      b = s0 + t * (s1 - s0);
      zb = h;
      db = 0;
    }
    if (!in_part) {
      cur = WettedPart();
      cur.from_station_m = a;
      cur.open_start = d0 > 0;  // wet at the first point of a stretch: profile start or a gap edge
      in_part = true;
    }
    cur.area_m2 += 0.5 * (da + db) * (b - a);
    cur.top_width_m += b - a;
    cur.wetted_perimeter_m += std::hypot(b - a, zb - za);
    cur.max_depth_m = std::max({cur.max_depth_m, da, db});
    if (d1 <= 0) {
      close_part(b, false);
    } else if (i + 2 == pts.size()) {
      close_part(s1, true);
    }
  }
  if (in_part) close_part(pts.back().station_m, true);

  for (const WettedPart& p : g.parts) {
    g.area_m2 += p.area_m2;
    g.top_width_m += p.top_width_m;
    g.wetted_perimeter_m += p.wetted_perimeter_m;
    g.max_depth_m = std::max(g.max_depth_m, p.max_depth_m);
  }
  if (g.wetted_perimeter_m > 0) g.hydraulic_radius_m = g.area_m2 / g.wetted_perimeter_m;
  if (g.top_width_m > 0) g.mean_depth_m = g.area_m2 / g.top_width_m;
  g.islands = g.parts.empty() ? 0 : static_cast<int>(g.parts.size()) - 1;

  const std::string name = profile.line.name.empty() ? std::string("section") : profile.line.name;
  if (g.parts.empty()) {
    g.warnings.push_back(fmt::format("{}: water level {:.3f} m is below the whole bed (lowest point {:.3f} m): "
                                     "wetted area 0",
                                     name, h, profile.MinElevation()));
  }
  for (size_t k = 0; k < g.parts.size(); ++k) {
    const WettedPart& p = g.parts[k];
    if (p.open_start) {
      g.complete = false;
      const bool at_start = std::abs(p.from_station_m - pts.front().station_m) < kStationEps;
      g.warnings.push_back(
          at_start ? fmt::format("{}: water at the profile start (station {:.3f} m, bed {:.3f} m below level "
                                 "{:.3f} m): the section does not reach the water's edge",
                                 name, p.from_station_m, pts.front().point_in_world.z(), h)
                   : fmt::format("{}: wetted stretch starts at a gap (station {:.3f} m): its edge is unknown", name,
                                 p.from_station_m));
    }
    if (p.open_end) {
      g.complete = false;
      const bool at_end = std::abs(p.to_station_m - pts.back().station_m) < kStationEps;
      g.warnings.push_back(
          at_end ? fmt::format("{}: water at the profile end (station {:.3f} m, bed {:.3f} m below level {:.3f} m): "
                               "the section does not reach the water's edge",
                               name, p.to_station_m, pts.back().point_in_world.z(), h)
                 : fmt::format("{}: wetted stretch ends at a gap (station {:.3f} m): its edge is unknown", name,
                               p.to_station_m));
    }
    if (k + 1 < g.parts.size() && p.open_end && g.parts[k + 1].open_start) {
      const double w = g.parts[k + 1].from_station_m - p.to_station_m;
      g.unknown_wetted_width_m += w;
      g.warnings.push_back(fmt::format("{}: gap of {:.3f} m (stations {:.3f}..{:.3f}) with water on both sides: "
                                       "not bridged, excluded from area and width",
                                       name, w, p.to_station_m, g.parts[k + 1].from_station_m));
    }
  }
  return g;
}

double WettedArea(const Profile& profile, double h) {
  double area = 0;
  const auto& pts = profile.points;
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    const double d0 = h - pts[i].point_in_world.z(), d1 = h - pts[i + 1].point_in_world.z();
    if (d0 <= 0 && d1 <= 0) continue;
    if (profile.SegmentInGap(i)) continue;
    const double ds = pts[i + 1].station_m - pts[i].station_m;
    if (d0 > 0 && d1 > 0) {
      area += 0.5 * (d0 + d1) * ds;
    } else {
      const double t = d0 / (d0 - d1);
      area += d0 > 0 ? 0.5 * d0 * t * ds : 0.5 * d1 * (1 - t) * ds;
    }
  }
  return area;
}

std::vector<SensitivityRow> AreaSensitivity(const Profile& profile, double h, const std::vector<double>& deltas_m) {
  profile.Check("area sensitivity");
  std::vector<double> d = {0.0};
  for (double x : deltas_m) {
    if (!std::isfinite(x)) ThrowInput("area sensitivity: delta {} is not finite", x);
    if (x == 0) continue;
    d.push_back(std::abs(x));
    d.push_back(-std::abs(x));
  }
  std::sort(d.begin(), d.end());
  d.erase(std::unique(d.begin(), d.end()), d.end());
  const double a0 = WettedArea(profile, h);
  std::vector<SensitivityRow> rows;
  for (double x : d) {
    SensitivityRow r;
    r.delta_m = x;
    r.water_level_m = h + x;
    const HydraulicGeometry g = ComputeHydraulicGeometry(profile, h + x);
    r.area_m2 = g.area_m2;
    r.top_width_m = g.top_width_m;
    r.area_change_percent = a0 > 0 ? 100.0 * (r.area_m2 - a0) / a0 : 0.0;
    rows.push_back(r);
  }
  return rows;
}

// ---- Survey profiles -------------------------------------------------------------------------------------

void SurveyProfileOptions::Check() const {
  RM_CHECK_OPTION(std::isfinite(max_offset_m), "max_offset_m", max_offset_m);
}

ProfileLine LineThroughEnds(const std::vector<Eigen::Vector3d>& pts, const std::string& name) {
  if (pts.size() < 2) ThrowInput("section line: needs at least 2 points (have {})", pts.size());
  ProfileLine l;
  l.name = name;
  l.start_in_world = pts.front().head<2>();
  l.end_in_world = pts.back().head<2>();
  if (!(l.length_m() > 0))
    ThrowInput("section line '{}': first and last points coincide in plan ({}, {})", name, l.start_in_world.x(),
               l.start_in_world.y());
  return l;
}

Profile ProfileFromSurvey(const std::vector<Eigen::Vector3d>& pts, const ProfileLine& line_in,
                          const SurveyProfileOptions& options) {
  options.Check();
  if (pts.size() < 2) ThrowInput("survey profile: needs at least 2 points (have {})", pts.size());
  for (size_t i = 0; i < pts.size(); ++i)
    if (!pts[i].allFinite())
      ThrowInput("survey profile: point {} is not finite ({}, {}, {})", i, pts[i].x(), pts[i].y(), pts[i].z());
  Profile p;
  p.source = "survey";
  p.line = line_in.length_m() > 0 ? line_in : LineThroughEnds(pts, line_in.name);
  const Eigen::Vector2d u = p.line.direction();
  const Eigen::Vector2d n(-u.y(), u.x());
  std::vector<size_t> order(pts.size());
  std::iota(order.begin(), order.end(), 0);
  std::vector<double> st(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector2d d = pts[i].head<2>() - p.line.start_in_world;
    st[i] = d.dot(u);
    const double off = std::abs(d.dot(n));
    if (options.max_offset_m > 0 && off > options.max_offset_m)
      ThrowInput("survey profile '{}': point {} ({:.3f}, {:.3f}) lies {:.3f} m off the section line "
                 "(max_offset_m = {})",
                 p.line.name, i, pts[i].x(), pts[i].y(), off, options.max_offset_m);
  }
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return st[a] < st[b]; });
  for (size_t i : order) p.points.push_back({st[i], pts[i]});
  return p;
}

std::vector<Eigen::Vector3d> ReadSurveyPointsCsv(const std::string& path) {
  const CsvTable t = CsvTable::Read(path);
  auto pick = [&](std::initializer_list<const char*> names) {
    for (const char* n : names)
      if (t.Find(n) >= 0) return t.Find(n);
    return t.Column(*names.begin());  // throws naming the missing column
  };
  const int cx = pick({"x", "easting", "e"}), cy = pick({"y", "northing", "n"}),
            cz = pick({"z", "elevation", "height", "h"});
  std::vector<Eigen::Vector3d> out;
  for (size_t r = 0; r < t.rows(); ++r) out.emplace_back(t.Number(r, cx), t.Number(r, cy), t.Number(r, cz));
  if (out.size() < 2) ThrowInput("{}: a surveyed profile needs at least 2 points (has {})", path, out.size());
  return out;
}

std::vector<Eigen::Vector3d> ReadSurveyPointsGeoJson(const std::string& path, int target_epsg) {
  const Json j = LoadJsonFile(path);
  if (!j.is_object() || j.value("type", "") != "FeatureCollection" || !j.contains("features") ||
      !j["features"].is_array())
    ThrowInput("{}: expected a GeoJSON FeatureCollection of Point features", path);
  // CRS: "urn:ogc:def:crs:OGC:1.3:CRS84", "EPSG:4326", "urn:ogc:def:crs:EPSG::32735", ...
  int file_epsg = -1;  // -1: not stated
  std::string crs_name;
  if (j.contains("crs") && j["crs"].is_object() && j["crs"].contains("properties") &&
      j["crs"]["properties"].is_object() && j["crs"]["properties"].contains("name") &&
      j["crs"]["properties"]["name"].is_string()) {
    crs_name = j["crs"]["properties"]["name"].get<std::string>();
    if (crs_name.find("CRS84") != std::string::npos) {
      file_epsg = 4326;
    } else {
      const size_t k = crs_name.find_last_of(':');
      file_epsg = k == std::string::npos ? 0 : static_cast<int>(ParseInt(crs_name.substr(k + 1), path + " crs"));
    }
  }
  std::vector<Eigen::Vector3d> raw;
  for (size_t k = 0; k < j["features"].size(); ++k) {
    const Json& f = j["features"][k];
    const Json g = f.is_object() ? f.value("geometry", Json()) : Json();
    if (!g.is_object() || g.value("type", "") != "Point")
      ThrowInput("{}: feature {} is not a Point (a surveyed profile is a list of points)", path, k);
    const Json c = g.value("coordinates", Json());
    if (!c.is_array() || c.size() < 3 || !c[0].is_number() || !c[1].is_number() || !c[2].is_number())
      ThrowInput("{}: feature {} needs coordinates [x, y, z] (the elevation is required)", path, k);
    raw.emplace_back(c[0].get<double>(), c[1].get<double>(), c[2].get<double>());
    if (!raw.back().allFinite()) ThrowInput("{}: feature {} has non-finite coordinates", path, k);
  }
  if (raw.size() < 2) ThrowInput("{}: a surveyed profile needs at least 2 points (has {})", path, raw.size());
  bool geographic = file_epsg == 4326;
  if (file_epsg == -1) {
    geographic = true;
    for (const auto& p : raw) geographic &= std::abs(p.x()) <= 180 && std::abs(p.y()) <= 90;
  }
  if (!geographic) {
    if (target_epsg > 0 && file_epsg > 0 && file_epsg != target_epsg)
      ThrowInput("{}: points are in EPSG:{} but the project CRS is EPSG:{}", path, file_epsg, target_epsg);
    return raw;
  }
  int zone = 0;
  bool northern = true;
  if (!ParseUtmEpsg(std::to_string(target_epsg), &zone, &northern))
    ThrowInput("{}: points are geographic (lon, lat{}); give the project's UTM CRS (e.g. --crs EPSG:32735) to "
               "project them (got EPSG:{})",
               path, crs_name.empty() ? "" : ", " + crs_name, target_epsg);
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : raw) {
    Geographic g;
    g.longitude_deg = p.x();
    g.latitude_deg = p.y();
    g.height_m = p.z();
    const UtmCoordinate u = GeographicToUtm(g, zone);
    if (u.northern != northern)
      ThrowInput("{}: point ({}, {}) lies in the other hemisphere than EPSG:{}", path, p.x(), p.y(), target_epsg);
    out.emplace_back(u.easting_m, u.northing_m, p.z());
  }
  return out;
}

std::vector<Eigen::Vector3d> ReadSurveyPoints(const std::string& path, int target_epsg) {
  auto ends = [&](const char* suf) {
    const std::string s(suf);
    return path.size() >= s.size() && path.compare(path.size() - s.size(), s.size(), s) == 0;
  };
  if (ends(".geojson") || ends(".json") || ends(".GEOJSON") || ends(".JSON")) return ReadSurveyPointsGeoJson(path, target_epsg);
  return ReadSurveyPointsCsv(path);
}

// ---- Section lines ----------------------------------------------------------------------------------------

namespace {

ProfileLine LineFromCoordinates(const Json& coords, const std::string& name, const std::string& path,
                                double max_bend_m) {
  if (!coords.is_array() || coords.size() < 2)
    ThrowInput("{}: LineString '{}' needs at least 2 coordinates", path, name);
  std::vector<Eigen::Vector2d> v;
  for (size_t k = 0; k < coords.size(); ++k) {
    const Json& c = coords[k];
    if (!c.is_array() || c.size() < 2 || !c[0].is_number() || !c[1].is_number())
      ThrowInput("{}: LineString '{}' coordinate {} is not [x, y]", path, name, k);
    v.emplace_back(c[0].get<double>(), c[1].get<double>());
    if (!v.back().allFinite()) ThrowInput("{}: LineString '{}' coordinate {} is not finite", path, name, k);
  }
  ProfileLine l;
  l.name = name;
  l.start_in_world = v.front();
  l.end_in_world = v.back();
  if (!(l.length_m() > 0)) ThrowInput("{}: LineString '{}' has coinciding end points", path, name);
  const Eigen::Vector2d u = l.direction(), n(-u.y(), u.x());
  for (size_t k = 1; k + 1 < v.size(); ++k) {
    const double off = std::abs((v[k] - l.start_in_world).dot(n));
    if (off > max_bend_m)
      ThrowInput("{}: LineString '{}' vertex {} is {:.3f} m off the straight line between its ends (max {} m); "
                 "sections must be straight: split it into several lines",
                 path, name, k, off, max_bend_m);
  }
  return l;
}

void CollectLines(const Json& j, const std::string& name, const std::string& path, double max_bend_m,
                  std::vector<ProfileLine>* out) {
  if (!j.is_object() || !j.contains("type") || !j["type"].is_string())
    ThrowInput("{}: GeoJSON object without a 'type'", path);
  const std::string type = j["type"].get<std::string>();
  if (type == "FeatureCollection") {
    if (!j.contains("features") || !j["features"].is_array()) ThrowInput("{}: FeatureCollection without features", path);
    for (const Json& f : j["features"]) CollectLines(f, "", path, max_bend_m, out);
  } else if (type == "Feature") {
    std::string n = name;
    if (j.contains("properties") && j["properties"].is_object()) {
      const Json& pr = j["properties"];
      if (pr.contains("name") && pr["name"].is_string()) n = pr["name"].get<std::string>();
      else if (pr.contains("name") && pr["name"].is_number()) n = pr["name"].dump();
      else if (pr.contains("id") && !pr["id"].is_null()) n = pr["id"].is_string() ? pr["id"].get<std::string>() : pr["id"].dump();
    }
    if (!j.contains("geometry") || j["geometry"].is_null()) ThrowInput("{}: feature '{}' has no geometry", path, n);
    CollectLines(j["geometry"], n, path, max_bend_m, out);
  } else if (type == "LineString") {
    const std::string n = name.empty() ? fmt::format("section_{}", out->size() + 1) : name;
    out->push_back(LineFromCoordinates(j.value("coordinates", Json()), n, path, max_bend_m));
  } else if (type == "MultiLineString") {
    const Json& parts = j.value("coordinates", Json());
    if (!parts.is_array()) ThrowInput("{}: MultiLineString without coordinates", path);
    for (size_t k = 0; k < parts.size(); ++k) {
      const std::string n = name.empty() ? fmt::format("section_{}", out->size() + 1) : fmt::format("{}_{}", name, k + 1);
      out->push_back(LineFromCoordinates(parts[k], n, path, max_bend_m));
    }
  } else {
    ThrowInput("{}: geometry type '{}' is not a section line (expected LineString or MultiLineString)", path, type);
  }
}

}  // namespace

std::vector<ProfileLine> ReadSectionLinesGeoJson(const std::string& path, double max_bend_m) {
  const Json j = LoadJsonFile(path);
  std::vector<ProfileLine> out;
  CollectLines(j, "", path, max_bend_m, &out);
  if (out.empty()) ThrowInput("{}: no LineString section lines found", path);
  return out;
}

ProfileLine ParseSectionLine(const std::string& text, const std::string& name, const std::string& what) {
  std::vector<double> v;
  size_t pos = 0;
  while (pos <= text.size()) {
    const size_t comma = text.find(',', pos);
    const std::string tok = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    v.push_back(ParseDouble(tok, what));
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  if (v.size() != 4) ThrowInput("{}: expected x0,y0,x1,y1 (4 numbers), got '{}'", what, text);
  ProfileLine l;
  l.name = name;
  l.start_in_world = {v[0], v[1]};
  l.end_in_world = {v[2], v[3]};
  if (!(l.length_m() > 0)) ThrowInput("{}: the section line '{}' has coinciding end points", what, text);
  return l;
}

// ---- Outputs ------------------------------------------------------------------------------------------------

void WriteProfileCsv(const std::string& path, const Profile& p) {
  std::vector<int64_t> segments;
  int64_t segment = 0;
  for (size_t i = 0; i < p.points.size(); ++i) {
    if (i > 0 && p.SegmentInGap(i - 1)) ++segment;
    segments.push_back(segment);
  }
  WriteProfileTable(path, p.points, segments);
}

Profile ReadProfileCsv(const std::string& path) {
  const ProfileTable table = ReadProfileTable(path);
  if (!table.has_stations) ThrowInput("{}: missing column 'station_m'", path);
  const ProfileTableSection& sec = table.Select("");
  Profile p;
  p.source = path;
  p.points = sec.points;
  for (size_t i = 1; i < sec.segments.size(); ++i)
    if (sec.segments[i] != sec.segments[i - 1]) p.gaps.push_back({p.points[i - 1].station_m, p.points[i].station_m});
  p.Check(path);
  p.line.name = path;
  p.line.start_in_world = p.points.front().point_in_world.head<2>();
  p.line.end_in_world = p.points.back().point_in_world.head<2>();
  return p;
}

Json ProfileToJson(const Profile& p) {
  Json j;
  j["name"] = p.line.name;
  j["source"] = p.source;
  j["start_xy"] = {p.line.start_in_world.x(), p.line.start_in_world.y()};
  j["end_xy"] = {p.line.end_in_world.x(), p.line.end_in_world.y()};
  j["length_m"] = p.line.length_m();
  j["points"] = p.points.size();
  if (!p.points.empty()) {
    j["first_station_m"] = p.points.front().station_m;
    j["last_station_m"] = p.points.back().station_m;
    j["min_z_m"] = p.MinElevation();
    j["max_z_m"] = p.MaxElevation();
  }
  Json gaps = Json::array();
  for (const ProfileGap& g : p.gaps) gaps.push_back({{"from_station_m", g.from_station_m}, {"to_station_m", g.to_station_m}});
  j["gaps"] = gaps;
  return j;
}

Json HydraulicGeometryToJson(const HydraulicGeometry& g) {
  Json j;
  j["water_level_m"] = g.water_level_m;
  j["wetted_area_m2"] = g.area_m2;
  j["top_width_m"] = g.top_width_m;
  j["wetted_perimeter_m"] = g.wetted_perimeter_m;
  j["hydraulic_radius_m"] = g.hydraulic_radius_m;
  j["mean_depth_m"] = g.mean_depth_m;
  j["max_depth_m"] = g.max_depth_m;
  j["islands"] = g.islands;
  j["unknown_wetted_width_m"] = g.unknown_wetted_width_m;
  j["complete"] = g.complete;
  Json parts = Json::array();
  for (const WettedPart& p : g.parts)
    parts.push_back({{"from_station_m", p.from_station_m},
                     {"to_station_m", p.to_station_m},
                     {"area_m2", p.area_m2},
                     {"top_width_m", p.top_width_m},
                     {"wetted_perimeter_m", p.wetted_perimeter_m},
                     {"max_depth_m", p.max_depth_m},
                     {"open_start", p.open_start},
                     {"open_end", p.open_end}});
  j["sub_channels"] = parts;
  j["warnings"] = g.warnings;
  return j;
}

Json SensitivityToJson(const std::vector<SensitivityRow>& rows) {
  Json a = Json::array();
  for (const SensitivityRow& r : rows)
    a.push_back({{"delta_m", r.delta_m},
                 {"water_level_m", r.water_level_m},
                 {"wetted_area_m2", r.area_m2},
                 {"top_width_m", r.top_width_m},
                 {"area_change_percent", r.area_change_percent}});
  return a;
}

void WriteSectionPlot(const std::string& path, const std::vector<const Profile*>& profiles,
                      const std::vector<std::string>& labels, double h, const std::string& title) {
  if (profiles.empty() || profiles.size() != labels.size())
    ThrowInput("section plot {}: needs one label per profile ({} profiles, {} labels)", path, profiles.size(),
               labels.size());
  SvgPlot plot(title, "station (m)", "elevation (m)");
  const char* colors[] = {"#6b4f2a", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"};
  double s_min = std::numeric_limits<double>::infinity(), s_max = -s_min;
  for (const Profile* p : profiles) {
    p->Check(path);
    s_min = std::min(s_min, p->points.front().station_m);
    s_max = std::max(s_max, p->points.back().station_m);
  }
  // Water: one polygon per wetted part of the first profile.
  const Profile& first = *profiles.front();
  const HydraulicGeometry g = ComputeHydraulicGeometry(first, h);
  bool water_legend = true;
  for (const WettedPart& part : g.parts) {
    std::vector<double> xs = {part.from_station_m}, ys = {h};
    const double za = first.ElevationAt(part.from_station_m);
    xs.push_back(part.from_station_m);
    ys.push_back(std::isfinite(za) ? za : h);
    for (const ProfilePoint& q : first.points)
      if (q.station_m > part.from_station_m && q.station_m < part.to_station_m) {
        xs.push_back(q.station_m);
        ys.push_back(q.point_in_world.z());
      }
    const double zb = first.ElevationAt(part.to_station_m);
    xs.push_back(part.to_station_m);
    ys.push_back(std::isfinite(zb) ? zb : h);
    xs.push_back(part.to_station_m);
    ys.push_back(h);
    plot.AddPolygon(xs, ys, "#6baed6", 0.5, water_legend ? fmt::format("water, A = {:.3f} m²", g.area_m2) : "");
    water_legend = false;
  }
  plot.AddLine({s_min, s_max}, {h, h}, "#1f77b4", 1.2, fmt::format("water level {:.3f} m", h), true);
  for (size_t k = 0; k < profiles.size(); ++k) {
    const Profile& p = *profiles[k];
    const std::string color = colors[k % 5];
    std::vector<double> xs, ys;
    bool legend = true;
    auto flush = [&]() {
      if (xs.size() >= 2) plot.AddLine(xs, ys, color, 1.8, legend ? labels[k] : "");
      else if (xs.size() == 1) plot.AddPoints(xs, ys, color, 2.5, legend ? labels[k] : "");
      if (!xs.empty()) legend = false;
      xs.clear();
      ys.clear();
    };
    for (size_t i = 0; i < p.points.size(); ++i) {
      if (i > 0 && p.SegmentInGap(i - 1)) flush();
      xs.push_back(p.points[i].station_m);
      ys.push_back(p.points[i].point_in_world.z());
    }
    flush();
    if (p.source == "survey") {
      std::vector<double> px, py;
      for (const auto& q : p.points) {
        px.push_back(q.station_m);
        py.push_back(q.point_in_world.z());
      }
      plot.AddPoints(px, py, color, 2.5, "");
    }
  }
  plot.Save(path);
}

}  // namespace rivermetry
