// A surveyed or mesh-cut cross-section profile as the discharge stage sees it: bed points along a straight
// section line with their station (distance along the line, m), and the wetted geometry at a water level.
//
// Frames: points are in the project's projected world frame (E, N, Z in metres). The section line runs from
// station 0 (`origin_in_world`) along `direction_in_world`; `normal_in_world` is the direction rotated by +90°
// (to the left of the line). A track's station is its projection on the line, its offset the signed distance
// from it. Consecutive points may share a station (a vertical wall); the bed at a wall station is the lowest
// point there, so a rectangular channel has its full depth at its walls.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/profile.h"

namespace rivermetry::discharge {

// Points are core's ProfilePoint (core/profile.h): station_m and point_in_world (E, N, Z).

class SectionProfile {
 public:
  SectionProfile() = default;
  // Points with non-decreasing stations (>= 2 distinct). The line is fitted through the first and last point:
  // origin = first point's (E, N) moved back by its station. Throws InputError naming `what` on bad input
  // (fewer than 2 points, non-finite values, decreasing stations, zero length).
  static SectionProfile FromPoints(std::string id, std::vector<ProfilePoint> points, const std::string& what);
  // Points in world coordinates only: stations are their projections on the line from the first to the last
  // point (the points must then be ordered along the line).
  static SectionProfile FromWorldPoints(std::string id, const std::vector<Eigen::Vector3d>& points_in_world,
                                        const std::string& what);

  const std::string& id() const { return id_; }
  const std::vector<ProfilePoint>& points() const { return points_; }
  double min_station_m() const { return points_.front().station_m; }
  double max_station_m() const { return points_.back().station_m; }
  const Eigen::Vector2d& origin_in_world() const { return origin_in_world_; }
  const Eigen::Vector2d& direction_in_world() const { return direction_in_world_; }
  Eigen::Vector2d normal_in_world() const { return {-direction_in_world_.y(), direction_in_world_.x()}; }

  double StationOf(const Eigen::Vector2d& point_in_world) const;
  double OffsetOf(const Eigen::Vector2d& point_in_world) const;  // signed distance from the line (+ = left)
  Eigen::Vector2d PointAtStation(double station_m) const;
  // Distance from the section segment [min_station, max_station] (0 on it).
  double DistanceToSegment(const Eigen::Vector2d& point_in_world) const;

  // Bed elevation at a station by linear interpolation (lowest point at a wall station); stations outside the
  // profile take the nearest end point's elevation.
  double BedElevation(double station_m) const;
  double LowestBed() const;
  // Station intervals where the bed lies below the water level, sorted and merged. Empty when dry.
  std::vector<std::pair<double, double>> WettedIntervals(double water_level_m) const;
  // The outer water edges only (front of the first and back of the last wetted interval), scanning from both
  // ends: the fast path of the Monte Carlo loop. False when dry.
  bool WettedExtent(double water_level_m, double* left_station_m, double* right_station_m) const;

 private:
  std::string id_;
  std::vector<ProfilePoint> points_;
  Eigen::Vector2d origin_in_world_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d direction_in_world_ = Eigen::Vector2d::UnitX();
};

// The profile CSV (core/profile.h, ReadProfileTable: columns x, y, z, optional station/station_m and
// section/id; the sections stage writes station_m,x,y,z,segment). Without stations they are the projections on
// the line through the first and last point. If the file holds several sections, `section_id` selects one
// (empty: the file must hold one section; an unnamed single section takes the file's stem as its id).
SectionProfile ReadProfileCsv(const std::string& path, const std::string& section_id = "");
// Section ids in a profile CSV's `section`/`id` column in order of first appearance; {""} without that column.
std::vector<std::string> ProfileCsvSectionIds(const std::string& path);

}  // namespace rivermetry::discharge
