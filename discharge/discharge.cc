#include "discharge/discharge.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "core/error.h"
#include "core/stats.h"
#include "discharge/discharge_steps.h"

namespace rivermetry::discharge {

const char* FillMethodName(FillMethod m) {
  switch (m) {
    case FillMethod::kDepthLaw: return "depth-law";
    case FillMethod::kInterpolate: return "interpolate";
    case FillMethod::kZeroAtBanks: return "zero";
  }
  return "?";
}

FillMethod ParseFillMethod(const std::string& name) {
  if (name == "depth-law" || name == "depth_law" || name == "depth") return FillMethod::kDepthLaw;
  if (name == "interpolate" || name == "linear") return FillMethod::kInterpolate;
  if (name == "zero" || name == "zero-at-banks") return FillMethod::kZeroAtBanks;
  ThrowInput("invalid fill method '{}' (use depth-law, interpolate or zero)", name);
}

const char* StationFlagName(StationFlag f) {
  switch (f) {
    case StationFlag::kMeasured: return "measured";
    case StationFlag::kDepthLaw: return "filled_depth_law";
    case StationFlag::kInterpolated: return "filled_interpolated";
    case StationFlag::kZeroAtBank: return "zero_at_bank";
    case StationFlag::kDry: return "dry";
  }
  return "?";
}

void DischargeOptions::Check() const {
  RM_CHECK_OPTION(station_count >= 3 && station_count <= 100000, "station_count", station_count);
  RM_CHECK_OPTION(station_spacing_m >= 0 && std::isfinite(station_spacing_m), "station_spacing_m", station_spacing_m);
  RM_CHECK_OPTION(max_distance_to_section_m > 0 && std::isfinite(max_distance_to_section_m),
                  "max_distance_to_section_m", max_distance_to_section_m);
  RM_CHECK_OPTION(station_window_m >= 0 && std::isfinite(station_window_m), "station_window_m", station_window_m);
  RM_CHECK_OPTION(min_tracks_per_station >= 1, "min_tracks_per_station", min_tracks_per_station);
  RM_CHECK_OPTION(depth_law_exponent > 0 && depth_law_exponent <= 2, "depth_law_exponent", depth_law_exponent);
  coefficient.Check();
  RM_CHECK_OPTION(monte_carlo_draws == 0 || (monte_carlo_draws >= 100 && monte_carlo_draws <= 10000000),
                  "monte_carlo_draws", monte_carlo_draws);
  RM_CHECK_OPTION(bed_std_m >= 0 && bed_std_m < 10, "bed_std_m", bed_std_m);
  RM_CHECK_OPTION(velocity_std_floor_mps >= 0 && velocity_std_floor_mps < 10, "velocity_std_floor_mps",
                  velocity_std_floor_mps);
  RM_CHECK_OPTION(velocity_scale_std >= 0 && velocity_scale_std < 1, "velocity_scale_std", velocity_scale_std);
  RM_CHECK_OPTION(fill_relative_std >= 0 && fill_relative_std < 5, "fill_relative_std", fill_relative_std);
  RM_CHECK_OPTION(far_away_m > max_distance_to_section_m, "far_away_m", far_away_m);
  RM_CHECK_OPTION(max_subsection_share > 0 && max_subsection_share <= 1, "max_subsection_share", max_subsection_share);
  RM_CHECK_OPTION(min_verticals >= 0, "min_verticals", min_verticals);
  RM_CHECK_OPTION(max_filled_share >= 0 && max_filled_share <= 1, "max_filled_share", max_filled_share);
}

DischargeReport ComputeDischarge(const SectionProfile& profile, const std::vector<SurfaceTrack>& tracks,
                                 const WaterLevel& water_level, const DischargeOptions& o) {
  using namespace internal;
  o.Check();
  if (!std::isfinite(water_level.level_m)) ThrowInput("water level {} is not finite", water_level.level_m);
  if (!(water_level.std_m >= 0) || !std::isfinite(water_level.std_m))
    ThrowInput("water level standard uncertainty {} m must be finite and >= 0", water_level.std_m);
  const std::string name = profile.id().empty() ? std::string("the section") : "section '" + profile.id() + "'";
  if (profile.points().size() < 2) ThrowInput("{} has no profile points", name);
  DischargeReport r;
  r.section_id = profile.id();
  r.water_level = water_level;
  r.method = o.method;
  r.coefficient_model = CoefficientModelName(o.coefficient.model);
  r.tracks_total = static_cast<int>(tracks.size());

  // 1. Wetted extent and stations.
  StationLayout layout = PlaceStations(profile, water_level.level_m, o, name);
  r.left_edge_station_m = layout.left_m;
  r.right_edge_station_m = layout.right_m;
  r.wetted_intervals = layout.wetted_intervals;
  r.top_width_m = layout.top_width_m;
  r.warnings = layout.warnings;
  const int n = static_cast<int>(layout.station_m.size());
  SectionModel m;
  m.profile = &profile;
  m.options = &o;
  m.n = n;
  m.station_m = layout.station_m;
  m.bed_m = layout.bed_m;

  // 2. Tracks near the section, flow direction, per-station statistics.
  const std::vector<int> near = TracksNearSection(profile, tracks, layout, o, name);
  r.tracks_near_section = static_cast<int>(near.size());
  r.normal_in_world = FlowNormal(profile, tracks, near, o.auto_orient, &r.normal_flipped);
  std::vector<char> used;
  const auto per_station = NormalVelocitiesPerStation(profile, tracks, near, r.normal_in_world, layout, &used);
  for (char u : used) r.tracks_used += u;
  r.stations.resize(n);
  m.measured.assign(n, 0);
  m.velocity_m_s.assign(n, 0);
  m.velocity_std_m_s.assign(n, 0);
  int measured_count = 0, reverse = 0;
  for (int i = 0; i < n; ++i) {
    StationResult& st = r.stations[i];
    st = StationStatistics(per_station[i], o.velocity_std_floor_mps);
    if (st.track_count >= o.min_tracks_per_station) {
      m.measured[i] = 1;
      m.velocity_m_s[i] = st.measured_surface_velocity_m_s;
      m.velocity_std_m_s[i] = st.velocity_uncertainty_m_s;
      ++measured_count;
      if (st.measured_surface_velocity_m_s < 0) ++reverse;
    }
  }
  if (measured_count == 0)
    ThrowInput("no station of {} has at least {} tracks (min_tracks_per_station; {} tracks within {} m of the "
               "section)",
               name, o.min_tracks_per_station, near.size(), o.max_distance_to_section_m);
  if (o.fill == FillMethod::kDepthLaw) {
    bool any = false;
    for (int i = 0; i < n; ++i) any |= m.measured[i] && water_level.level_m - m.bed_m[i] > 0;
    if (!any) ThrowInput("{}: the depth-law fill needs a measured station with depth > 0 (only edge stations were "
                         "measured)", name);
  }

  // 3-4. Nominal evaluation (fill, coefficient, integration) with the station table.
  Work w;
  const double q = Evaluate(m, water_level.level_m, Perturbation{}, &w);
  RM_CHECK(std::isfinite(q));
  RM_CHECK(static_cast<int>(w.v.size()) == n);
  std::vector<Vertical> verts;
  for (const auto& x : w.v) verts.push_back({x.station_m, x.depth_m, x.mean_m_s});
  const IntegrationResult mid = IntegrateMidSection(verts), mean = IntegrateMeanSection(verts);
  const IntegrationResult& prim = o.method == IntegrationMethod::kMidSection ? mid : mean;
  r.discharge_mid_section_m3s = mid.discharge_m3s;
  r.discharge_mean_section_m3s = mean.discharge_m3s;
  r.discharge_m3s = prim.discharge_m3s;
  r.area_m2 = prim.area_m2;
  if (!(r.discharge_m3s > 0))
    ThrowProcessing("{}: the computed discharge is {:.6g} m^3/s (not positive): check the flow direction and tracks",
                    name, r.discharge_m3s);
  const double filled_q = AssembleStationTable(m, w, prim, &r);

  // 5. Monte Carlo.
  if (o.monte_carlo_draws > 0) {
    int dry = 0;
    std::vector<double> qs = MonteCarlo(m, water_level, Sources{}, o.monte_carlo_draws, o.seed, &dry);
    if (dry > 0)
      r.warnings.push_back(fmt::format("{} of {} Monte Carlo draws left the section dry (water level uncertainty "
                                       "larger than the depth)", dry, o.monte_carlo_draws));
    if (qs.size() < 2) ThrowProcessing("{}: Monte Carlo produced no valid draw", name);
    r.uncertainty = SummarizeDraws(std::move(qs));
    if (o.uncertainty_budget) UncertaintyBudget(m, water_level, &r.uncertainty);
  }

  // 6. Sensitivity to the water level, warnings.
  r.sensitivity = WaterLevelSensitivity(m, water_level.level_m, r.discharge_m3s);
  AddWarnings(o, filled_q, reverse, &r);
  return r;
}

}  // namespace rivermetry::discharge
