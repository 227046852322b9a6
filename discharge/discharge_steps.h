// The steps of ComputeDischarge (discharge.h), one function each so that each can be tested on its own.
// Internal to rivermetry_discharge: callers use ComputeDischarge; tests/discharge uses these.
//
//   PlaceStations -> TracksNearSection -> FlowNormal -> NormalVelocitiesPerStation -> StationStatistics
//   -> Evaluate (per water level and perturbation: BuildVerticals, AssignMeasuredVelocities,
//      FillUnmeasuredVelocities, ApplyVelocityCoefficient, IntegrateVerticals)
//   -> AssembleStationTable -> MonteCarlo + SummarizeDraws + UncertaintyBudget -> WaterLevelSensitivity
//   -> AddWarnings
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "discharge/discharge.h"

namespace rivermetry::discharge::internal {

// 1. Wetted extent at the water level and the nominal verticals.
struct StationLayout {
  double left_m = 0, right_m = 0;   // water edges (outermost wetted stations)
  int wetted_intervals = 0;
  double top_width_m = 0;           // sum of the wetted intervals
  double spacing_m = 0;             // between nominal verticals
  double window_m = 0;              // half-width of a station's track window
  std::vector<double> station_m;    // nominal verticals, first and last on the water edges
  std::vector<double> bed_m;        // bed elevation at them
  std::vector<std::string> warnings;  // the water level cuts off the profile at an end
};
// InputError (naming `name`) when the profile is dry at `level_m`.
StationLayout PlaceStations(const SectionProfile& profile, double level_m, const DischargeOptions& options,
                            const std::string& name);

// 2. Indices of the tracks within max_distance_to_section_m of the line and within a window of the wetted
// stations. InputError when there is no track or none is near (a CRS hint beyond far_away_m).
std::vector<int> TracksNearSection(const SectionProfile& profile, const std::vector<SurfaceTrack>& tracks,
                                   const StationLayout& layout, const DischargeOptions& options,
                                   const std::string& name);

// The section normal as the positive flow direction: flipped (`*flipped` = true) when `auto_orient` and the
// median normal component of the near tracks is negative.
Eigen::Vector2d FlowNormal(const SectionProfile& profile, const std::vector<SurfaceTrack>& tracks,
                           const std::vector<int>& near, bool auto_orient, bool* flipped);

// Normal velocity components of the near tracks in each station's window (a track may fall into two
// windows); `used` (size tracks.size()) marks the tracks that fell into at least one.
std::vector<std::vector<double>> NormalVelocitiesPerStation(const SectionProfile& profile,
                                                            const std::vector<SurfaceTrack>& tracks,
                                                            const std::vector<int>& near,
                                                            const Eigen::Vector2d& normal,
                                                            const StationLayout& layout, std::vector<char>* used);

// Small-sample factor t(0.975, n - 1) / 1.96 (1 for n >= 31).
double SmallSampleFactor(int n);

// Statistics of one station's normal velocities: track_count, measured_surface_velocity_m_s (median),
// spread_mad_m_s, spread_std_m_s, velocity_uncertainty_m_s (other fields left at their defaults).
StationResult StationStatistics(const std::vector<double>& normal_velocities_m_s, double velocity_std_floor_mps);

// The fixed part of the computation: nominal stations and what was measured at them.
struct SectionModel {
  const SectionProfile* profile = nullptr;
  const DischargeOptions* options = nullptr;
  int n = 0;
  std::vector<double> station_m;  // nominal stations, 0 and n-1 on the nominal water edges
  std::vector<double> bed_m;      // bed at the nominal stations
  std::vector<char> measured;
  std::vector<double> velocity_m_s, velocity_std_m_s;  // measured surface velocity (normal) and its uncertainty
};

// Random perturbations of one draw (nullptr / 0: none).
struct Perturbation {
  double level_offset_m = 0;
  double coefficient_offset = 0;
  double velocity_scale = 1;                    // common factor on all surface velocities
  const double* velocity_offset_m_s = nullptr;  // per nominal station
  const double* fill_factor = nullptr;          // per nominal station, multiplies a filled velocity
  const double* bed_offset_m = nullptr;         // per nominal station
};

struct VerticalState {
  int index = 0;  // nominal station
  bool edge = false;
  double station_m = 0, bed_m = 0, depth_m = 0, surface_m_s = 0, coefficient = 0, mean_m_s = 0;
  StationFlag flag = StationFlag::kMeasured;
};

// Work buffers reused between draws.
struct Work {
  std::vector<VerticalState> v;
  std::vector<double> b, d, u;
  std::vector<int> left_anchor, right_anchor;
};

// The verticals at water level `level_m` with water edges `left_m`, `right_m`: both edges (at the edges'
// bed) and the nominal stations strictly between them; depth = level - bed (minus the bed offset where wet),
// never negative.
void BuildVerticals(const SectionModel& m, double level_m, double left_m, double right_m, const Perturbation& p,
                    std::vector<VerticalState>* verticals);

// Measured stations get their velocity (plus the perturbation's offset) and the measured flag.
void AssignMeasuredVelocities(const SectionModel& m, const Perturbation& p, std::vector<VerticalState>* verticals);

// Unmeasured verticals of w->v filled from the nearest measured anchors on each side, by options->fill
// (depth law, linear interpolation to zero at the water edges `left_m` / `right_m`, or zero at the banks),
// times the perturbation's fill factor.
void FillUnmeasuredVelocities(const SectionModel& m, double left_m, double right_m, const Perturbation& p, Work* w);

// Dry interior verticals flagged; coefficient (plus offset) per vertical, velocity scale, mean velocity.
void ApplyVelocityCoefficient(const CoefficientOptions& coefficient, const Perturbation& p,
                              std::vector<VerticalState>* verticals);

// Discharge of w->v by the method (mid- or mean-section).
double IntegrateVerticals(IntegrationMethod method, Work* w);

// Q at water level `level_m` with the perturbation (the steps above); w->v holds the verticals used.
// NaN when the section is dry at that level.
double Evaluate(const SectionModel& m, double level_m, const Perturbation& p, Work* w);

// Station table of the report from the nominal evaluation `w` and the primary integration `prim`; also
// the area, mean velocities, measured share and station counts. Returns the discharge at filled stations.
double AssembleStationTable(const SectionModel& m, const Work& w, const IntegrationResult& prim,
                            DischargeReport* report);

struct Sources {
  bool level = true, velocity = true, coefficient = true, bed = true;
};

// Runs the Monte Carlo with the given sources active; returns the draws (dry draws are skipped and counted).
std::vector<double> MonteCarlo(const SectionModel& m, const WaterLevel& wl, const Sources& src, int draws,
                               uint64_t seed, int* dry_draws);

// Sample standard deviation (0 for fewer than 2 values).
double StdDev(const std::vector<double>& v);

// Draws (at least 2) summarised: count, mean, standard deviation, k = 2 expanded, 2.5 / 97.5 % quantiles.
UncertaintyResult SummarizeDraws(std::vector<double> draws);

// One source at a time: the std_*_m3s fields of `u`.
void UncertaintyBudget(const SectionModel& m, const WaterLevel& wl, UncertaintyResult* u);

// Q at the water level +-1, 2, 3 cm against the nominal `discharge_m3s`.
std::vector<SensitivityResult> WaterLevelSensitivity(const SectionModel& m, double level_m, double discharge_m3s);

// ISO 748 / USGS-style warnings on the finished report.
void AddWarnings(const DischargeOptions& options, double filled_q_m3s, int reverse_stations,
                 DischargeReport* report);

}  // namespace rivermetry::discharge::internal
