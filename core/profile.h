// Cross-section profile points and the profile CSV, the sections stage's output (`sections/<id>_profile.csv`)
// and the discharge stage's input. This is the format's only reader and writer; bathymetry/section.h (Profile,
// with gaps) and discharge/section_profile.h (SectionProfile, with the section line) are built from it.
//
//   station_m,x,y,z,segment        what WriteProfileTable writes (4 decimals; segment only when given)
//
// Read (case-insensitive names, any column order, extra columns ignored):
//   x, y, z        world E, N and bed elevation (m, project CRS), required
//   station        or station_m: distance along the section line (m), optional
//   section        or id: several sections in one file, optional
//   segment        integer: a new value starts after a gap in the surface, optional
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace rivermetry {

struct ProfilePoint {
  double station_m = 0.0;                                    // horizontal distance along the section line
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();  // E, N, bed elevation Z (m)
};

// Throws InputError naming `what` when there are fewer than 2 points, a non-finite station or coordinate, or a
// station smaller than the one before (equal stations, a vertical wall, are allowed).
void CheckProfilePoints(const std::vector<ProfilePoint>& points, const std::string& what);

// The rows of one section of a profile CSV, in file order (not checked for increasing stations).
struct ProfileTableSection {
  std::string id;                     // the section/id column's value ("" without that column)
  std::vector<ProfilePoint> points;   // station_m is NaN when the file has no station column
  std::vector<int64_t> segments;      // one per point; empty without a segment column
  std::vector<size_t> lines;          // file line of each point (for error messages)
};

struct ProfileTable {
  std::string path;
  bool has_stations = false;
  std::string section_column;                 // header name of the section/id column ("" if none)
  std::vector<ProfileTableSection> sections;  // in order of first appearance; never empty
  // The section with `id`; "" selects the only section (InputError naming the file when it holds several,
  // or when `id` is not in it).
  const ProfileTableSection& Select(const std::string& id) const;
};

// Throws InputError naming the file, line and column (missing column, non-finite number, non-integer
// segment, no rows). Read through CsvTable (its file size bound and comment/separator rules).
ProfileTable ReadProfileTable(const std::string& path);
// `segments` empty (no segment column) or one per point.
void WriteProfileTable(const std::string& path, const std::vector<ProfilePoint>& points,
                       const std::vector<int64_t>& segments = {});

}  // namespace rivermetry
