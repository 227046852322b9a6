#include "discharge/section_profile.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include "core/error.h"

namespace rivermetry::discharge {

SectionProfile SectionProfile::FromPoints(std::string id, std::vector<ProfilePoint> points,
                                          const std::string& what) {
  CheckProfilePoints(points, what);
  const ProfilePoint& a = points.front();
  const ProfilePoint& b = points.back();
  const double length = b.station_m - a.station_m;
  if (!(length > 0)) ThrowInput("{}: profile has zero length (all stations equal {})", what, a.station_m);
  Eigen::Vector2d d = b.point_in_world.head<2>() - a.point_in_world.head<2>();
  if (d.norm() < 1e-6 * length)
    ThrowInput("{}: first and last profile points coincide in plan (E {}, N {}): the section line is undefined",
               what, a.point_in_world.x(), a.point_in_world.y());
  SectionProfile s;
  s.id_ = std::move(id);
  s.direction_in_world_ = d.normalized();
  s.origin_in_world_ = a.point_in_world.head<2>() - a.station_m * s.direction_in_world_;
  s.points_ = std::move(points);
  return s;
}

SectionProfile SectionProfile::FromWorldPoints(std::string id, const std::vector<Eigen::Vector3d>& points_in_world,
                                               const std::string& what) {
  if (points_in_world.size() < 2)
    ThrowInput("{}: a section profile needs at least 2 points (got {})", what, points_in_world.size());
  const Eigen::Vector2d a = points_in_world.front().head<2>();
  const Eigen::Vector2d d = points_in_world.back().head<2>() - a;
  if (!d.allFinite() || d.norm() <= 0)
    ThrowInput("{}: first and last profile points coincide in plan: the section line is undefined", what);
  const Eigen::Vector2d u = d.normalized();
  std::vector<ProfilePoint> pts;
  pts.reserve(points_in_world.size());
  for (const auto& p : points_in_world) pts.push_back({(p.head<2>() - a).dot(u), p});
  // Projections of nearly collinear points can step back by rounding; clamp tiny reversals only.
  for (size_t i = 1; i < pts.size(); ++i)
    if (pts[i].station_m < pts[i - 1].station_m && pts[i - 1].station_m - pts[i].station_m < 1e-9)
      pts[i].station_m = pts[i - 1].station_m;
  return FromPoints(std::move(id), std::move(pts), what);
}

double SectionProfile::StationOf(const Eigen::Vector2d& p) const { return (p - origin_in_world_).dot(direction_in_world_); }

double SectionProfile::OffsetOf(const Eigen::Vector2d& p) const { return (p - origin_in_world_).dot(normal_in_world()); }

Eigen::Vector2d SectionProfile::PointAtStation(double station_m) const {
  return origin_in_world_ + station_m * direction_in_world_;
}

double SectionProfile::DistanceToSegment(const Eigen::Vector2d& p) const {
  const double s = std::clamp(StationOf(p), min_station_m(), max_station_m());
  return (p - PointAtStation(s)).norm();
}

double SectionProfile::BedElevation(double s) const {
  if (s <= points_.front().station_m) {
    double z = points_.front().point_in_world.z();
    for (const auto& p : points_) {
      if (p.station_m != points_.front().station_m) break;
      z = std::min(z, p.point_in_world.z());
    }
    return s < points_.front().station_m ? points_.front().point_in_world.z() : z;
  }
  if (s >= points_.back().station_m) {
    double z = points_.back().point_in_world.z();
    for (auto it = points_.rbegin(); it != points_.rend() && it->station_m == points_.back().station_m; ++it)
      z = std::min(z, it->point_in_world.z());
    return s > points_.back().station_m ? points_.back().point_in_world.z() : z;
  }
  // First point with station >= s.
  auto it = std::lower_bound(points_.begin(), points_.end(), s,
                             [](const ProfilePoint& p, double v) { return p.station_m < v; });
  if (it->station_m == s) {
    double z = it->point_in_world.z();
    for (auto j = it; j != points_.end() && j->station_m == s; ++j) z = std::min(z, j->point_in_world.z());
    return z;
  }
  const ProfilePoint& b = *it;
  const ProfilePoint& a = *(it - 1);
  const double t = (s - a.station_m) / (b.station_m - a.station_m);
  return a.point_in_world.z() + t * (b.point_in_world.z() - a.point_in_world.z());
}

double SectionProfile::LowestBed() const {
  double z = std::numeric_limits<double>::infinity();
  for (const auto& p : points_) z = std::min(z, p.point_in_world.z());
  return z;
}

std::vector<std::pair<double, double>> SectionProfile::WettedIntervals(double w) const {
  std::vector<std::pair<double, double>> out;
  auto add = [&](double a, double b) {
    if (!(b > a)) return;
    if (!out.empty() && a <= out.back().second + 1e-12) out.back().second = std::max(out.back().second, b);
    else out.emplace_back(a, b);
  };
  for (size_t i = 0; i + 1 < points_.size(); ++i) {
    const double sa = points_[i].station_m, sb = points_[i + 1].station_m;
    if (sb <= sa) continue;  // a vertical wall has no width
    const double za = points_[i].point_in_world.z(), zb = points_[i + 1].point_in_world.z();
    const bool wa = za < w, wb = zb < w;
    if (wa && wb) add(sa, sb);
    else if (wa) add(sa, sa + (w - za) / (zb - za) * (sb - sa));
    else if (wb) add(sa + (w - za) / (zb - za) * (sb - sa), sb);
  }
  return out;
}

bool SectionProfile::WettedExtent(double w, double* left, double* right) const {
  const size_t n = points_.size();
  bool found = false;
  for (size_t i = 0; i + 1 < n; ++i) {
    const double sa = points_[i].station_m, sb = points_[i + 1].station_m;
    if (sb <= sa) continue;
    const double za = points_[i].point_in_world.z(), zb = points_[i + 1].point_in_world.z();
    if (za < w) { *left = sa; found = true; break; }
    if (zb < w) { *left = sa + (w - za) / (zb - za) * (sb - sa); found = true; break; }
  }
  if (!found) return false;
  for (size_t i = n - 1; i > 0; --i) {
    const double sa = points_[i - 1].station_m, sb = points_[i].station_m;
    if (sb <= sa) continue;
    const double za = points_[i - 1].point_in_world.z(), zb = points_[i].point_in_world.z();
    if (zb < w) { *right = sb; break; }
    if (za < w) { *right = sa + (w - za) / (zb - za) * (sb - sa); break; }
  }
  return true;
}

SectionProfile ReadProfileCsv(const std::string& path, const std::string& section_id) {
  const ProfileTable table = ReadProfileTable(path);
  const ProfileTableSection& sec = table.Select(section_id);
  const std::string name = sec.id.empty() ? path : path + " section '" + sec.id + "'";
  // A file with a single unnamed section is named after the file (stem).
  const std::string id = sec.id.empty() ? std::filesystem::path(path).stem().string() : sec.id;
  if (table.has_stations) return SectionProfile::FromPoints(id, sec.points, name);
  std::vector<Eigen::Vector3d> world;
  world.reserve(sec.points.size());
  for (const auto& p : sec.points) world.push_back(p.point_in_world);
  return SectionProfile::FromWorldPoints(id, world, name);
}

std::vector<std::string> ProfileCsvSectionIds(const std::string& path) {
  const ProfileTable table = ReadProfileTable(path);
  if (table.section_column.empty()) return {""};
  std::vector<std::string> ids;
  for (const auto& s : table.sections) ids.push_back(s.id);
  return ids;
}

}  // namespace rivermetry::discharge
