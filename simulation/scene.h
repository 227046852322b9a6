// The virtual river: an analytic river reach with exact truth for the bed, the banks, the water level,
// the surface velocity field and the discharge. Cheap to evaluate, no rendering (see render.h for photos
// and videos). Every other module's tests measure against it.
//
// FRAMES. World = projected CRS (UTM zone 33N by default): x = easting, y = northing, z = height (m).
// River frame (s, n): s along the channel axis (flow direction, 0..reach_length_m inside the reach, the
// scene continues smoothly beyond), n across it (positive to the left of the flow direction):
//   E = E0 + s cos(az) - n sin(az),   N = N0 + s sin(az) + n cos(az)
// with az = flow_azimuth_deg measured counter-clockwise from east (a mathematical angle, not a bearing).
//
// BED. The water edges n_lo(s) < 0 < n_hi(s) vary smoothly and asymmetrically with s (sums of sinusoids
// sampled every 2 cm and interpolated by Catmull-Rom splines: that C1 interpolant is the exact definition;
// beyond 100 m outside the reach the shape stays constant). Inside,
//   depth(s, n) = Dmax(s) f(xi),  xi = (n - n_lo)/(n_hi - n_lo),  f = xi^a (1-xi)^b / max(...)
// with a(s), b(s) in [1, 1.7] so the thalweg xi* = a/(a+b) moves across the channel along the reach.
// Outside, the bank rises continuously from the water level:
//   z = water_level + H tanh(slope d / H) + bump(E, N) (1 - exp(-d / 0.7 m)),  d = distance beyond the edge,
// so the bed/bank surface is continuous (and the bank slope at the edge equals bank_slope).
//
// VELOCITY. Streamwise surface velocity u_s = c(s) depth^(2/3) (Manning-like), with c(s) chosen so that
// the depth-averaged unit discharge q_s = alpha u_s depth integrates to Q across every s. The flow is made
// exactly mass-conserving in 2-D by the stream function psi(s, n) = Q G(s, xi) (G = normalised cumulative
// integral of f^(5/3)): q_s = d psi/dn, q_n = -d psi/ds, so the flux through ANY line from bank to bank is Q.
// The surface velocity is q / (alpha depth); alpha = velocity_coefficient is the depth-averaged / surface
// velocity ratio the truth states. Zero outside the water.
//
// STAGES. The bed and banks above are defined once, at water_level_m. SceneOptions::stage_offset_m puts the
// water that far above (below) it over the SAME bed and banks (a gauging station's reach at other stages):
//   level = water_level_m + stage_offset_m,  depth = level - bed between the water edges, 0 outside;
// the edges are where the bed/bank surface meets the level, found by root finding at each s (below
// water_level_m: the two roots of Dmax f(xi) = -offset; above it: the first crossing of the bank from the
// channel, unique because the bank provably rises monotonically up to the bank-full stage, see
// SceneOptions::BankFullOffsetM). The velocity follows the same principle with the depth at that stage:
//   psi(s, n) = Q(level) J(s, n) / J(s, n_hi(s)),  J(s, n) = integral from n_lo(s) to n of depth^(5/3) dn'
// (Gauss-Legendre, split at the kinks where the water crosses the level-0 edges), so u_s = Q depth^(2/3) /
// (alpha J(s, n_hi)) exactly and u_n = -(d psi/ds) / (alpha depth) (central difference), and the flux through
// every bank-to-bank line is Q(level) to quadrature accuracy. Q(level) is the true rating curve
// (RatingDischarge): Manning with one roughness at the reference section (s = reach_length_m / 2), applied
// per vertical as the velocity law does (q = alpha u_s depth ~ depth^(5/3)):
//   Q(h) = K integral over the section of (h - bed)^(5/3) dl,  K such that Q(water_level_m) = discharge_m3s,
// which is K' A R^(2/3) for a wide channel. (The lumped K A R^(2/3) with R = A / wetted perimeter is not
// monotone here: just below water_level_m the channel's flat fringe, depth ~ distance^a with a > 1, adds
// perimeter without area, and Q(water_level_m - 1 mm) came out 0.22 % above Q(water_level_m).) Zero at and
// below the section's lowest bed point h0. With stage_offset_m = 0 every function takes the analytic path
// above, bit for bit.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/csv.h"
#include "core/geometry.h"

namespace rivermetry {

struct SceneOptions {
  double origin_easting_m = 412000.0;    // world position of the river frame origin (s = 0, n = 0)
  double origin_northing_m = 5654000.0;
  int utm_zone = 33;                     // UTM zone of the world coordinates (northern hemisphere)
  double flow_azimuth_deg = 30.0;        // flow direction, counter-clockwise from east
  double reach_length_m = 40.0;          // length of the surveyed reach along s
  double water_level_m = 100.35;         // flat water surface height
  double mean_width_m = 10.0;            // nominal water-surface width
  double max_depth_m = 1.0;              // deepest point of the reach
  double refractive_index = 1.333;       // water (air = 1)
  double bank_slope = 0.5;               // rise per metre of the bank at the water edge
  double floodplain_height_m = 1.2;      // height of the floodplain above the water level (asymptotic)
  double bank_bump_m = 0.06;             // amplitude of the smooth micro-relief on the banks
  double discharge_m3s = 2.0;            // true discharge (at water_level_m; other stages: the rating curve)
  double velocity_coefficient = 0.85;    // alpha = depth-averaged velocity / surface velocity
  uint64_t seed = 1;                     // phases of the along-reach shape variation
  // The water stands this far above (negative: below) water_level_m; bed and banks stay those defined at
  // water_level_m. Between -(0.7 max_depth_m - 0.05) (the water stays >= 5 cm deep at the shallowest
  // thalweg, which is >= 0.7 max_depth_m below water_level_m) and BankFullOffsetM() (exclusive).
  double stage_offset_m = 0.0;
  void Check() const;                    // throws InputError naming the field and value
  // Bank-full: the highest offset the banks provably contain. The bank's height above water_level_m at
  // distance d beyond the level-0 edge is H tanh(slope d / H) + bump (1 - exp(-d / 0.7 m)); the bump term's
  // slope along n is at least -1.47 bank_bump_m (gradient bound of its sinusoids), so the bank rises
  // monotonically while slope sech^2 > 1.47 bump, i.e. up to a height of at least
  // H sqrt(1 - 1.47 bump / slope) - bump, and never comes back below it. Defaults: 1.029 m.
  double BankFullOffsetM() const;
  double MinStageOffsetM() const { return -(0.7 * max_depth_m - 0.05); }
};

// A cross-section line between two points on the banks (world E, N).
struct SectionLine {
  std::string id;
  Eigen::Vector2d a = Eigen::Vector2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
};

// Hydraulic geometry and discharge of a section (exact up to numerical integration, ~1e-9 relative).
struct SectionTruth {
  std::string id;
  double water_level_m = 0;        // stage the geometry was evaluated for
  double wetted_area_m2 = 0;       // integral of max(0, level - bed) along the line
  double top_width_m = 0;          // length of the wet part of the line
  double wetted_perimeter_m = 0;   // length of the wet bed profile (sqrt(1 + (dz/dl)^2) integrated)
  double hydraulic_radius_m = 0;   // area / perimeter
  double mean_depth_m = 0;         // area / top width
  double max_depth_m = 0;
  // Flux of the TRUE flow (true water level and velocity field) through the line, downstream positive:
  // integral of alpha (u_surface . normal) depth dl. Equals discharge_m3s for every bank-to-bank line.
  double discharge_m3s = 0;
  double mean_velocity_m_s = 0;     // discharge / wetted area
};

// One sample of a section profile.
struct SectionSample {
  double station_m = 0;            // distance from line.a
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();  // on the bed/bank surface
  double depth_m = 0;              // true depth (true water level)
  Eigen::Vector2d surface_velocity_m_s = Eigen::Vector2d::Zero();  // east, north
  double normal_velocity_m_s = 0;   // surface velocity component along the downstream line normal
};

// Result of tracing a ray against the analytic terrain.
struct TerrainHit {
  bool hit = false;                // false: the ray goes to the sky (or never reaches the terrain)
  bool underwater = false;         // the ray entered the water before reaching the bed
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();    // bed/bank point hit
  Eigen::Vector3d water_entry_in_world = Eigen::Vector3d::Zero();  // where it crossed the surface
  Eigen::Vector3d direction_in_water = Eigen::Vector3d::Zero();    // (refracted) direction below the surface
  double path_in_air_m = 0;        // from the ray origin to the surface (or the land hit)
  double path_in_water_m = 0;      // from the surface to the bed
};

// Snell refraction of a unit direction at a surface with unit normal pointing to the incoming side,
// from index n1 to index n2. Returns false on total internal reflection.
bool RefractDirection(const Eigen::Vector3d& direction, const Eigen::Vector3d& normal, double n1, double n2,
                      Eigen::Vector3d* refracted);

class VirtualRiver {
 public:
  explicit VirtualRiver(const SceneOptions& options);
  const SceneOptions& options() const { return options_; }

  // World (E, N) <-> river frame (s, n).
  Eigen::Vector2d ToRiver(double easting, double northing) const;
  Eigen::Vector2d FromRiver(double s, double n) const;
  Eigen::Vector2d FlowDirection() const { return dir_s_; }   // unit (E, N) of +s
  Eigen::Vector2d AcrossDirection() const { return dir_n_; } // unit (E, N) of +n

  // Water edges in the river frame at station s: n_lo (negative) and n_hi (positive), at the scene's stage.
  void WaterEdges(double s, double* n_lo, double* n_hi) const;
  // World (E, N) of the water edge at s (side -1: n_lo, +1: n_hi); its height is the water level.
  Eigen::Vector3d WaterEdgePoint(double s, int side) const;

  // The stage: water_level_m + stage_offset_m.
  double WaterLevel() const { return level_; }
  Plane WaterPlane() const { return Plane::Horizontal(level_); }
  double RefractiveIndex() const { return options_.refractive_index; }
  // True discharge at the scene's stage: RatingDischarge(WaterLevel()) (exactly discharge_m3s at offset 0).
  double Discharge() const { return discharge_; }
  // The true rating curve Q(h) (see STAGES above); 0 at and below h0. Throws InputError above bank-full.
  double RatingDischarge(double level_m) const;
  // Its parameters: K (m^(1/3)/s, Q = K integral (h - bed)^(5/3) dl), the reference section (perpendicular to the axis at
  // s = reach_length_m / 2, bank to bank beyond bank-full), h0 = its lowest bed point, the bank-full level.
  double RatingCoefficient() const { return rating_k_; }
  SectionLine RatingSection() const;
  double CeaseToFlowLevel() const;
  double BankFullLevel() const { return options_.water_level_m + options_.BankFullOffsetM(); }
  double VelocityCoefficient() const { return options_.velocity_coefficient; }

  double BedElevation(double easting, double northing) const;   // bed (under water) or bank surface z
  double Depth(double easting, double northing) const;          // water depth, 0 on dry ground
  bool IsWet(double easting, double northing) const;           // Depth() > 0, without the depth where possible
  // Surface velocity (east, north, m/s); zero on dry ground.
  Eigen::Vector2d SurfaceVelocity(double easting, double northing) const;
  // Same in the river frame (u_s, u_n).
  Eigen::Vector2d SurfaceVelocityRiver(double s, double n) const;
  // Stream function psi(s, n) in m^3/s: 0 at the n_lo edge, Q at the n_hi edge.
  double StreamFunction(double s, double n) const;

  // Bounds of the terrain height over the whole scene (for ray marching and plotting).
  double MinElevation() const;
  double MaxElevation() const;

  // Ray tracing against the terrain. With `refract` the ray is bent by Snell's law at the water surface
  // (air -> water); without it it continues straight (what a refraction-unaware method assumes).
  // Accuracy: the hit is on the surface to better than 1e-6 m.
  TerrainHit IntersectRay(const Ray& ray_in_world, bool refract = true) const;

  // Ground control points: 10 targets on both banks (GCP01..GCP10), GCP03 and GCP08 marked as check points.
  // Placed from the level-0 edges: the same targets at every stage (high stages flood the near ones).
  std::vector<Gcp> Gcps() const;
  // Cross sections: four perpendicular to the axis (XS1..XS4) and one oblique (XS5), bank to bank.
  std::vector<SectionLine> TruthSections() const;
  SectionTruth TrueSection(const SectionLine& line, double water_level_m) const;
  // The geometry part of TrueSection only (discharge and mean velocity left 0): cheap, any level.
  SectionTruth SectionGeometry(const SectionLine& line, double water_level_m) const;
  SectionTruth TrueSection(const SectionLine& line) const { return TrueSection(line, WaterLevel()); }
  // Samples the line every `step_m` (plus both end points).
  std::vector<SectionSample> SampleSection(const SectionLine& line, double step_m) const;

 private:
  struct Shape {  // the cross-section shape at station s
    double n_lo, n_hi, dmax, a, b, fmax_inv;
  };
  static constexpr double kTableStepM = 0.02;   // knot spacing of the shape table
  static constexpr double kTablePadM = 100.0;   // the table extends this far beyond the reach (then constant)
  Shape ShapeAnalytic(double s) const;          // the sinusoidal shape parameters at the knots
  void BuildShapeTable();
  Shape ShapeAt(double s) const;                // Catmull-Rom interpolation of the table
  double DepthRiver(const Shape& sh, double n) const;
  double BedRiver(double s, double n, double easting, double northing) const;
  double BedFromShape(const Shape& sh, double n, double easting, double northing) const;
  double CumulativeFlux(const Shape& sh, double xi) const;  // G(s, xi) in [0, 1]
  // Stage path (stage_offset_m != 0).
  struct StageSection {  // the wet part of the cross-section at s
    Shape sh;
    double s, n_lo, n_hi;
  };
  bool AtReferenceStage() const { return options_.stage_offset_m == 0.0; }
  StageSection StageAt(double s) const;
  double StageDepth(const StageSection& st, double n) const;
  // J(s, n) (integral of depth^(5/3) from n_lo to n) and J(s, n_hi).
  void StageFluxIntegrals(const StageSection& st, double n, double* j, double* j_total) const;
  double StageStreamFunction(double s, double n) const;
  // Integral of depth^(5/3) along the line at the level (m^(8/3)): the rating curve's conveyance.
  double Conveyance(const SectionLine& line, double water_level_m) const;

  SceneOptions options_;
  double level_ = 0;
  double discharge_ = 0;
  double rating_k_ = 0;
  Eigen::Vector2d dir_s_, dir_n_;
  double phase_[12];
  double table_s0_ = 0;
  std::vector<Shape> table_;
};

}  // namespace rivermetry
