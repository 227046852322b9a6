// Discharge by the velocity-area method (ISO 748) from surface-velocity tracks and a cross-section profile,
// with the velocity coefficient per vertical and a Monte Carlo uncertainty budget.
//
// Steps (ComputeDischarge):
//  1. Wetted extent of the profile at the water level; verticals ("stations") from the left to the right water
//     edge, by count or spacing. Edge verticals sit on the water edges (depth 0 on a sloping bank).
//  2. Per station, the tracks within `max_distance_to_section_m` of the section line and within the station's
//     window along it; their velocity component normal to the section; median, count, MAD-based spread and
//     the standard uncertainty of the median (1.2533 sigma / sqrt(n), widened by t(0.975, n-1)/1.96 for n < 30,
//     floored). A station with fewer than
//     `min_tracks_per_station` tracks is unmeasured.
//  3. Unmeasured stations filled (flagged): depth law u_s = k d^p (p = 2/3) with k interpolated between the
//     nearest measured stations (constant beyond them), linear interpolation (to 0 at the water edges beyond
//     the outermost measured stations), or zero between the banks and the outermost measured stations
//     (interpolated between measured ones).
//  4. Depth-averaged velocity = alpha * surface velocity (velocity_coefficient.h), discharge by mid- or
//     mean-section; both totals are reported, `method` selects the primary one.
//  5. Monte Carlo over the water level, station velocities (independent per station, plus a common scale
//     factor), fill model error, alpha and bed elevation: the
//     whole computation (edges move with the level, fills follow depths) is repeated per draw. Reported: the
//     standard uncertainty, the 2.5/97.5 % quantiles, and each source's share (one source at a time).
//  6. Sensitivity of Q to the water level at +-1, 2, 3 cm; ISO/USGS-style warnings.
// Each step is a function of discharge/discharge_steps.h (internal, tested on its own).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/config.h"
#include "discharge/section_profile.h"
#include "discharge/tracks.h"
#include "discharge/velocity_area.h"
#include "discharge/velocity_coefficient.h"
#include "core/options.h"

namespace rivermetry::discharge {

enum class FillMethod { kDepthLaw, kInterpolate, kZeroAtBanks };
const char* FillMethodName(FillMethod m);
FillMethod ParseFillMethod(const std::string& name);  // "depth-law", "interpolate", "zero"

struct DischargeOptions {
  int station_count = 25;              // verticals including both water edges (>= 3); USGS: 25-30
  double station_spacing_m = 0;        // if > 0, verticals at this (or slightly smaller, even) spacing instead
  double max_distance_to_section_m = 1.0;  // tracks farther from the section line are not used (> 0)
  double station_window_m = 0;         // half-width along the section of a station's window; 0 = half the spacing
  int min_tracks_per_station = 3;      // fewer tracks -> the station is unmeasured and filled (>= 1)
  FillMethod fill = FillMethod::kDepthLaw;  // how unmeasured stations get a surface velocity
  double depth_law_exponent = 2.0 / 3.0;    // p in u_s = k d^p for the depth-law fill, in (0, 2]
  CoefficientOptions coefficient;      // velocity coefficient model (alpha)
  IntegrationMethod method = IntegrationMethod::kMidSection;  // primary integration method
  bool auto_orient = true;             // flip the section normal if the median normal velocity is negative
  // Uncertainty
  int monte_carlo_draws = 2000;        // Monte Carlo draws (>= 100), 0 disables the uncertainty analysis
  uint64_t seed = 1;                   // random seed of the Monte Carlo draws (same seed, same result)
  bool uncertainty_budget = true;      // also run one source at a time to split u(Q) by source
  double bed_std_m = 0.02;             // standard uncertainty of the bed elevation at each vertical (independent)
  double velocity_std_floor_mps = 0.01;  // lower bound of a measured station's velocity standard uncertainty
  double velocity_scale_std = 0.01;    // relative standard uncertainty common to all velocities (georeferencing,
                                       // frame timing, camera scale): one factor per draw
  double fill_relative_std = 0.10;     // relative standard uncertainty of a filled station's velocity (model
                                       // error; half of its variance common to all filled stations)
  // Checks and warnings
  double far_away_m = 1000;            // no track within this distance of the section: a CRS mismatch error
  double max_subsection_share = 0.10;  // warn when one vertical carries more than this share of Q (USGS/ISO)
  int min_verticals = 20;              // warn when fewer wet verticals (ISO 748 recommends >= 20)
  double max_filled_share = 0.25;      // warn when filled stations carry more than this share of Q
  void Check() const;
  Json ToJson() const;
};
// Its fields for the CLI, the project file and options.json (discharge/options.cc).
void DescribeOptions(OptionGroup g, DischargeOptions& o);

// Water level and its standard uncertainty (from the water-level stage).
struct WaterLevel {
  double level_m = 0;
  double std_m = 0;
};

enum class StationFlag { kMeasured, kDepthLaw, kInterpolated, kZeroAtBank, kDry };
const char* StationFlagName(StationFlag f);

struct StationResult {
  double station_m = 0;
  Eigen::Vector2d point_in_world = Eigen::Vector2d::Zero();
  double bed_elevation_m = 0;
  double depth_m = 0;
  double width_m = 0;          // panel width of the primary method
  double area_m2 = 0;
  int track_count = 0;         // tracks in the station's window (all, even when below the minimum)
  double measured_surface_velocity_m_s = 0;  // median normal component (0 if no track)
  double spread_mad_m_s = 0;   // 1.4826 * MAD of the normal components
  double spread_std_m_s = 0;   // standard deviation of the normal components
  double velocity_uncertainty_m_s = 0;  // standard uncertainty used in the Monte Carlo
  double surface_velocity_m_s = 0;      // used value (measured or filled)
  double coefficient = 0;
  double mean_velocity_m_s = 0;         // coefficient * surface velocity
  double discharge_m3s = 0;             // this vertical's share (primary method)
  double discharge_share = 0;           // discharge / Q
  bool is_edge = false;
  StationFlag flag = StationFlag::kMeasured;
};

struct UncertaintyResult {
  int draws = 0;
  double mean_m3s = 0;
  double std_m3s = 0;          // standard uncertainty u(Q)
  double p025_m3s = 0, p975_m3s = 0;  // 95 % interval
  double expanded_k2_m3s = 0;  // U = 2 u
  // One source at a time (0 when the budget is off): standard uncertainty of Q from each source alone.
  double std_water_level_m3s = 0, std_velocity_m3s = 0, std_coefficient_m3s = 0, std_bed_m3s = 0;
};

struct SensitivityResult {
  double delta_level_m = 0;
  double discharge_m3s = 0;
  double relative_change = 0;  // (Q(h + delta) - Q(h)) / Q(h)
};

struct DischargeReport {
  std::string section_id;
  WaterLevel water_level;
  Eigen::Vector2d normal_in_world = Eigen::Vector2d::Zero();  // positive flow direction used
  bool normal_flipped = false;
  double left_edge_station_m = 0, right_edge_station_m = 0;
  double top_width_m = 0;      // wetted width (sum of wetted intervals)
  int wetted_intervals = 0;    // > 1: islands or several sub-channels
  int tracks_total = 0, tracks_near_section = 0, tracks_used = 0;
  std::vector<StationResult> stations;
  IntegrationMethod method = IntegrationMethod::kMidSection;
  double discharge_m3s = 0;    // primary method
  double discharge_mid_section_m3s = 0, discharge_mean_section_m3s = 0;
  double area_m2 = 0;          // wetted area of the verticals (primary method)
  double mean_velocity_m_s = 0;          // Q / A
  double mean_surface_velocity_m_s = 0;  // area-weighted mean surface velocity
  double measured_share = 0;   // share of Q at measured stations
  int measured_stations = 0, filled_stations = 0;
  std::string coefficient_model;
  UncertaintyResult uncertainty;
  std::vector<SensitivityResult> sensitivity;
  std::vector<std::string> warnings;
  Json ToJson() const;
};

DischargeReport ComputeDischarge(const SectionProfile& profile, const std::vector<SurfaceTrack>& tracks,
                                 const WaterLevel& water_level, const DischargeOptions& options);

// Station table as CSV rows (header + one row per vertical).
std::vector<std::string> StationTableHeader();
std::vector<std::vector<std::string>> StationTableRows(const DischargeReport& report);
// SVG: the velocity distribution (measured medians with spread, filled stations marked, depth-averaged
// velocity) above the section (bed, water surface, verticals).
std::string DischargePlotSvg(const DischargeReport& report, const SectionProfile& profile);
// Writes <dir>/discharge.json, <dir>/stations.csv and <dir>/discharge.svg atomically (creates <dir>).
void WriteDischargeOutputs(const DischargeReport& report, const SectionProfile& profile, const std::string& dir);

}  // namespace rivermetry::discharge
