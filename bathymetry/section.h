// Cross-section profiles and their hydraulic geometry at a water level.
//
// A Profile is the bed along a vertical section: points (station, X, Y, Z) with increasing station,
// measured from the section's start point along the horizontal line start -> end. It comes from cutting a
// surface mesh (bathymetry/mesh_section.h) or from surveyed points (RTK / total station, ProfileFromSurvey).
// Stretches where the surface is missing (the line crosses a hole or leaves the mesh) are kept as `gaps`
// and never bridged: geometry over a gap is unknown and reported as such.
//
// Hydraulic geometry at a water level h (everything exact for the piecewise-linear profile):
//   wetted area      A = integral of max(0, h - z(s)) ds
//   top width        B = length of the stations where z(s) < h
//   wetted perimeter P = length of the bed polyline below h (sqrt(ds^2 + dz^2) of the clipped segments)
//   hydraulic radius R = A / P,  mean depth A / B,  max depth h - min z (wetted)
// Several wetted stretches (sub-channels, separated by islands or bars) are returned as `parts`.
// No CGAL/GDAL here: this header is the API the discharge stage consumes.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/config.h"
#include "core/options.h"
#include "core/profile.h"

namespace rivermetry {

// A section line in the world's horizontal plane (X = easting, Y = northing). (Named ProfileLine because
// simulation/scene.h's SectionLine {id, a, b} is the virtual river's truth line: convert a -> start_in_world,
// b -> end_in_world, id -> name.)
struct ProfileLine {
  std::string name;
  Eigen::Vector2d start_in_world = Eigen::Vector2d::Zero();
  Eigen::Vector2d end_in_world = Eigen::Vector2d::Zero();
  double length_m() const { return (end_in_world - start_in_world).norm(); }
  Eigen::Vector2d direction() const { return (end_in_world - start_in_world).normalized(); }  // unit, start -> end
};

// Profile points are core's ProfilePoint (core/profile.h): station_m and point_in_world (world X = easting,
// Y = northing, Z = bed elevation, m).

// A station interval without surface (not bridged).
struct ProfileGap {
  double from_station_m = 0.0;
  double to_station_m = 0.0;
};

struct Profile {
  ProfileLine line;                  // the section line (stations are measured along it)
  std::vector<ProfilePoint> points;  // increasing station
  std::vector<ProfileGap> gaps;      // intervals with no surface, increasing, non-overlapping
  std::string source;                // "mesh", "survey", ... (for reports and plots)

  // True when the segment between points[i] and points[i+1] crosses a gap (it must not be used).
  bool SegmentInGap(size_t i) const;
  // Linear interpolation of the bed elevation; NaN outside the profile or inside a gap.
  double ElevationAt(double station_m) const;
  double MinElevation() const;
  double MaxElevation() const;
  // Throws InputError naming `what` when points are fewer than 2, non-finite or not increasing in station.
  void Check(const std::string& what) const;
};

// One wetted stretch (sub-channel) at the water level.
struct WettedPart {
  double from_station_m = 0.0;  // water's edge (interpolated), or the profile end / gap edge if `open`
  double to_station_m = 0.0;
  double area_m2 = 0.0;
  double top_width_m = 0.0;
  double wetted_perimeter_m = 0.0;
  double max_depth_m = 0.0;
  bool open_start = false;  // reaches the profile start or a gap: the true edge is unknown
  bool open_end = false;    // reaches the profile end or a gap
};

struct HydraulicGeometry {
  double water_level_m = 0.0;
  double area_m2 = 0.0;
  double top_width_m = 0.0;
  double wetted_perimeter_m = 0.0;
  double hydraulic_radius_m = 0.0;  // A / P (0 when dry)
  double mean_depth_m = 0.0;        // A / B (0 when dry)
  double max_depth_m = 0.0;
  std::vector<WettedPart> parts;    // left to right (increasing station)
  int islands = 0;                  // dry stretches between wetted parts
  double unknown_wetted_width_m = 0.0;  // width of gaps with water on both sides (excluded from A, B)
  bool complete = true;             // false when the water reaches a profile end or a gap
  std::vector<std::string> warnings;
};

// Hydraulic geometry of the profile at `water_level_m`. A level below the whole bed gives zeros and a
// warning. Throws InputError for an invalid profile or a non-finite level.
HydraulicGeometry ComputeHydraulicGeometry(const Profile& profile, double water_level_m);

// Wetted area only (fast path for sensitivity and integrations); gaps excluded.
double WettedArea(const Profile& profile, double water_level_m);

struct SensitivityRow {
  double delta_m = 0.0;        // water level offset
  double water_level_m = 0.0;
  double area_m2 = 0.0;
  double top_width_m = 0.0;
  double area_change_percent = 0.0;  // relative to the area at the nominal level (0 if that is 0)
};
// Wetted area at the level +/- each delta (default +/- 1, 2, 3 cm), including delta 0, by increasing delta.
std::vector<SensitivityRow> AreaSensitivity(const Profile& profile, double water_level_m,
                                            const std::vector<double>& deltas_m = {0.01, 0.02, 0.03});

// ---- Profiles from surveyed points (X, Y, Z) ------------------------------------------------------------

struct SurveyProfileOptions {
  // Points farther than this from the section line are rejected with an InputError (m); <= 0 disables.
  double max_offset_m = 5.0;
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (bathymetry/options.cc).
void DescribeOptions(OptionGroup g, SurveyProfileOptions& o);
// Projects surveyed points onto `line` (stations along it; points outside [0, length] are kept with
// their stations, which may then be negative or beyond the end). If `line` has zero length, the line from
// the first to the last point is used. Points are ordered by station (equal stations, a vertical wall,
// are kept in survey order). X, Y of each profile point are the surveyed ones.
Profile ProfileFromSurvey(const std::vector<Eigen::Vector3d>& points_xyz, const ProfileLine& line,
                          const SurveyProfileOptions& options = {});
// CSV with columns x, y, z (case-insensitive; also X,Y,Z / easting,northing,elevation). Throws InputError.
std::vector<Eigen::Vector3d> ReadSurveyPointsCsv(const std::string& path);
// GeoJSON Point features (e.g. pyorc's cross-section files) in survey order. Geographic coordinates (crs
// CRS84 / EPSG:4326, or no crs member with |lon| <= 180 and |lat| <= 90) are projected to the UTM zone of
// `target_epsg` (326zz / 327zz; InputError if it is 0 or not UTM); projected coordinates (crs EPSG:code)
// are taken as they are and must match target_epsg when it is given.
std::vector<Eigen::Vector3d> ReadSurveyPointsGeoJson(const std::string& path, int target_epsg);
// By extension: .geojson/.json -> ReadSurveyPointsGeoJson, otherwise ReadSurveyPointsCsv.
std::vector<Eigen::Vector3d> ReadSurveyPoints(const std::string& path, int target_epsg);
// Line from the first to the last point.
ProfileLine LineThroughEnds(const std::vector<Eigen::Vector3d>& points_xyz, const std::string& name = "");

// ---- Section lines -------------------------------------------------------------------------------------

// GeoJSON with LineString features (FeatureCollection, a Feature or a bare geometry; MultiLineString
// parts become separate lines). The first and last vertex define each line; a vertex more than
// `max_bend_m` off that chord is an InputError (sections are straight). Names come from
// properties.name, then properties.id, then "section_<k>". Coordinates must be in the project CRS.
std::vector<ProfileLine> ReadSectionLinesGeoJson(const std::string& path, double max_bend_m = 0.5);
// "x0,y0,x1,y1" -> a line (InputError naming `what` on bad text).
ProfileLine ParseSectionLine(const std::string& text, const std::string& name, const std::string& what);

// ---- Outputs -------------------------------------------------------------------------------------------

// The profile CSV (core/profile.h, WriteProfileTable): station_m,x,y,z,segment (4 decimals); the segment
// number increases after each gap.
void WriteProfileCsv(const std::string& path, const Profile& profile);
// Reads a profile CSV (core ReadProfileTable; stations required; a file holding several sections is an
// InputError). Gaps are restored from the `segment` column when present (a new segment starts after a gap).
Profile ReadProfileCsv(const std::string& path);
Json ProfileToJson(const Profile& profile);  // line, point count, gaps, elevation range
Json HydraulicGeometryToJson(const HydraulicGeometry& g);
Json SensitivityToJson(const std::vector<SensitivityRow>& rows);

// SVG plot: each profile as a line (first one also filled below the water), the water surface and its
// level; `labels` name the profiles in the legend (same length as `profiles`).
void WriteSectionPlot(const std::string& path, const std::vector<const Profile*>& profiles,
                      const std::vector<std::string>& labels, double water_level_m, const std::string& title);

}  // namespace rivermetry
