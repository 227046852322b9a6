#include "discharge/discharge.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "core/error.h"
#include "core/stats.h"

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

namespace {

// Small-sample factor t(0.975, n - 1) / 1.96 for the standard uncertainty of a station's median: a station with
// few tracks has a poorly known spread, so its uncertainty is widened (Student t).
double SmallSampleFactor(int n) {
  static const double kT[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                              2.201,  2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
                              2.080,  2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045};
  const int df = n - 1;
  if (df < 1) return kT[0] / 1.96;
  return df <= 29 ? kT[df - 1] / 1.96 : 1.0;
}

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

// Computes Q at water level `level_m` with the perturbation; fills work.v with the verticals used.
// Returns NaN when the section is dry at that level.
double Evaluate(const SectionModel& m, double level_m, const Perturbation& p, Work* w) {
  const DischargeOptions& o = *m.options;
  const double level = level_m + p.level_offset_m;
  double left = 0, right = 0;
  if (!m.profile->WettedExtent(level, &left, &right)) return std::numeric_limits<double>::quiet_NaN();
  auto& vs = w->v;
  vs.clear();
  auto push = [&](int i, bool edge, double s, double bed) {
    VerticalState x;
    x.index = i;
    x.edge = edge;
    x.station_m = s;
    x.bed_m = bed;
    double depth = level - bed;
    if (p.bed_offset_m && depth > 1e-9) depth -= p.bed_offset_m[i];  // a sloping edge stays dry
    x.depth_m = std::max(0.0, depth);
    vs.push_back(x);
  };
  push(0, true, left, m.profile->BedElevation(left));
  for (int i = 1; i + 1 < m.n; ++i)
    if (m.station_m[i] > left && m.station_m[i] < right) push(i, false, m.station_m[i], m.bed_m[i]);
  push(m.n - 1, true, right, m.profile->BedElevation(right));
  const int k = static_cast<int>(vs.size());

  // Measured values.
  for (auto& x : vs) {
    if (!m.measured[x.index]) continue;
    x.surface_m_s = m.velocity_m_s[x.index] + (p.velocity_offset_m_s ? p.velocity_offset_m_s[x.index] : 0.0);
    x.flag = StationFlag::kMeasured;
  }
  // Fill: nearest measured anchors on each side.
  const double pexp = o.depth_law_exponent;
  auto is_anchor = [&](const VerticalState& x) {
    if (!m.measured[x.index]) return false;
    return o.fill != FillMethod::kDepthLaw || x.depth_m > 0;
  };
  auto anchor_value = [&](const VerticalState& x) {
    return o.fill == FillMethod::kDepthLaw ? x.surface_m_s / std::pow(x.depth_m, pexp) : x.surface_m_s;
  };
  int last = -1;
  std::vector<int>& left_anchor = w->left_anchor;
  std::vector<int>& right_anchor = w->right_anchor;
  left_anchor.assign(k, -1);
  right_anchor.assign(k, -1);
  for (int j = 0; j < k; ++j) {
    left_anchor[j] = last;
    if (is_anchor(vs[j])) last = j;
  }
  last = -1;
  for (int j = k - 1; j >= 0; --j) {
    right_anchor[j] = last;
    if (is_anchor(vs[j])) last = j;
  }
  for (int j = 0; j < k; ++j) {
    VerticalState& x = vs[j];
    if (m.measured[x.index]) continue;
    const int a = left_anchor[j], b = right_anchor[j];
    double value = 0;
    if (o.fill == FillMethod::kDepthLaw) {
      double coef = 0;
      if (a >= 0 && b >= 0) {
        const double t = (x.station_m - vs[a].station_m) / (vs[b].station_m - vs[a].station_m);
        coef = (1 - t) * anchor_value(vs[a]) + t * anchor_value(vs[b]);
      } else if (a >= 0) {
        coef = anchor_value(vs[a]);
      } else if (b >= 0) {
        coef = anchor_value(vs[b]);
      }
      value = coef * std::pow(x.depth_m, pexp);
      x.flag = StationFlag::kDepthLaw;
    } else if (a >= 0 && b >= 0) {
      const double t = (x.station_m - vs[a].station_m) / (vs[b].station_m - vs[a].station_m);
      value = (1 - t) * vs[a].surface_m_s + t * vs[b].surface_m_s;
      x.flag = StationFlag::kInterpolated;
    } else if (o.fill == FillMethod::kInterpolate && (a >= 0 || b >= 0)) {
      // Linear to zero at the water edge beyond the outermost measured station.
      const VerticalState& an = vs[a >= 0 ? a : b];
      const double edge = a >= 0 ? right : left;
      const double span = std::abs(edge - an.station_m);
      value = span > 0 ? an.surface_m_s * std::abs(edge - x.station_m) / span : 0.0;
      x.flag = StationFlag::kInterpolated;
    } else {
      value = 0;
      x.flag = StationFlag::kZeroAtBank;
    }
    if (p.fill_factor) value *= p.fill_factor[x.index];
    x.surface_m_s = value;
  }
  w->b.resize(k);
  w->d.resize(k);
  w->u.resize(k);
  for (int j = 0; j < k; ++j) {
    VerticalState& x = vs[j];
    if (x.depth_m <= 0 && !x.edge) x.flag = StationFlag::kDry;
    x.coefficient = VelocityCoefficient(o.coefficient, x.depth_m) + p.coefficient_offset;
    x.surface_m_s *= p.velocity_scale;
    x.mean_m_s = x.coefficient * x.surface_m_s;
    w->b[j] = x.station_m;
    w->d[j] = x.depth_m;
    w->u[j] = x.mean_m_s;
  }
  return o.method == IntegrationMethod::kMidSection ? MidSectionDischarge(w->b.data(), w->d.data(), w->u.data(), k)
                                                    : MeanSectionDischarge(w->b.data(), w->d.data(), w->u.data(), k);
}

struct Sources {
  bool level = true, velocity = true, coefficient = true, bed = true;
};

// Runs the Monte Carlo with the given sources active; returns the draws (dry draws are skipped).
std::vector<double> MonteCarlo(const SectionModel& m, const WaterLevel& wl, const Sources& src, int draws,
                               uint64_t seed, int* dry_draws) {
  const DischargeOptions& o = *m.options;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<double> dv(m.n), ff(m.n), db(m.n), out;
  out.reserve(draws);
  Work w;
  *dry_draws = 0;
  for (int t = 0; t < draws; ++t) {
    // Always draw every variate in the same order so that runs with different active sources stay aligned.
    Perturbation p;
    const double zl = n01(rng), zc = n01(rng), zs = n01(rng), zfill = n01(rng);
    for (int i = 0; i < m.n; ++i) {
      const double zv = n01(rng), zf = n01(rng), zb = n01(rng);
      dv[i] = src.velocity ? zv * m.velocity_std_m_s[i] : 0.0;
      // Fill model error: a common part (all filled stations share the law and its anchors) and an
      // independent part, each with half the variance.
      ff[i] = src.velocity ? std::max(0.0, 1.0 + o.fill_relative_std * std::sqrt(0.5) * (zf + zfill)) : 1.0;
      db[i] = src.bed ? zb * o.bed_std_m : 0.0;
    }
    p.level_offset_m = src.level ? zl * wl.std_m : 0.0;
    p.coefficient_offset = src.coefficient ? zc * o.coefficient.standard_uncertainty : 0.0;
    p.velocity_scale = src.velocity ? std::max(0.0, 1.0 + zs * o.velocity_scale_std) : 1.0;
    p.velocity_offset_m_s = dv.data();
    p.fill_factor = ff.data();
    p.bed_offset_m = db.data();
    const double q = Evaluate(m, wl.level_m, p, &w);
    if (std::isfinite(q)) out.push_back(q);
    else ++*dry_draws;
  }
  return out;
}

double StdDev(const std::vector<double>& v) {
  if (v.size() < 2) return 0;
  double mean = 0;
  for (double x : v) mean += x;
  mean /= v.size();
  double s = 0;
  for (double x : v) s += (x - mean) * (x - mean);
  return std::sqrt(s / (v.size() - 1));
}

}  // namespace

DischargeReport ComputeDischarge(const SectionProfile& profile, const std::vector<SurfaceTrack>& tracks,
                                 const WaterLevel& water_level, const DischargeOptions& o) {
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
  const auto intervals = profile.WettedIntervals(water_level.level_m);
  if (intervals.empty())
    ThrowInput("{} has no wetted part at water level {:.3f} m (lowest bed point {:.3f} m)", name,
               water_level.level_m, profile.LowestBed());
  const double left = intervals.front().first, right = intervals.back().second;
  r.left_edge_station_m = left;
  r.right_edge_station_m = right;
  r.wetted_intervals = static_cast<int>(intervals.size());
  for (const auto& iv : intervals) r.top_width_m += iv.second - iv.first;
  if (profile.points().front().point_in_world.z() < water_level.level_m)
    r.warnings.push_back(fmt::format("water level {:.3f} m is above the profile's first point (station {:.2f} m): "
                                     "the section is cut off there and treated as a vertical wall",
                                     water_level.level_m, profile.min_station_m()));
  if (profile.points().back().point_in_world.z() < water_level.level_m)
    r.warnings.push_back(fmt::format("water level {:.3f} m is above the profile's last point (station {:.2f} m): "
                                     "the section is cut off there and treated as a vertical wall",
                                     water_level.level_m, profile.max_station_m()));
  int n = o.station_count;
  if (o.station_spacing_m > 0) n = std::max(2, static_cast<int>(std::ceil((right - left) / o.station_spacing_m - 1e-9))) + 1;
  const double spacing = (right - left) / (n - 1);
  const double window = o.station_window_m > 0 ? o.station_window_m : 0.5 * spacing;

  SectionModel m;
  m.profile = &profile;
  m.options = &o;
  m.n = n;
  m.station_m.resize(n);
  m.bed_m.resize(n);
  for (int i = 0; i < n; ++i) {
    m.station_m[i] = i == n - 1 ? right : left + i * spacing;
    m.bed_m[i] = profile.BedElevation(m.station_m[i]);
  }

  // 2. Tracks near the section.
  if (tracks.empty()) ThrowInput("no surface-velocity tracks given for {}", name);
  std::vector<int> near;
  double nearest = std::numeric_limits<double>::infinity();
  for (size_t t = 0; t < tracks.size(); ++t) {
    const Eigen::Vector2d& p = tracks[t].position_in_world;
    nearest = std::min(nearest, profile.DistanceToSegment(p));
    const double s = profile.StationOf(p);
    if (std::abs(profile.OffsetOf(p)) <= o.max_distance_to_section_m && s >= left - window && s <= right + window)
      near.push_back(static_cast<int>(t));
  }
  r.tracks_near_section = static_cast<int>(near.size());
  if (near.empty()) {
    if (nearest > o.far_away_m)
      ThrowInput("the nearest of {} tracks is {:.0f} m from {} (more than far_away_m = {} m): are the tracks and the "
                 "section in the same coordinate reference system?",
                 tracks.size(), nearest, name, o.far_away_m);
    ThrowInput("no track within {} m of the wetted part of {} (stations {:.2f}..{:.2f} m; the nearest of {} tracks "
               "is {:.2f} m from the section line)",
               o.max_distance_to_section_m, name, left, right, tracks.size(), nearest);
  }
  Eigen::Vector2d normal = profile.normal_in_world();
  {
    std::vector<double> vn;
    for (int t : near) vn.push_back(tracks[t].velocity_m_s.dot(normal));
    if (o.auto_orient && Median(vn) < 0) {
      normal = -normal;
      r.normal_flipped = true;
    }
  }
  r.normal_in_world = normal;

  // Per-station statistics.
  r.stations.resize(n);
  m.measured.assign(n, 0);
  m.velocity_m_s.assign(n, 0);
  m.velocity_std_m_s.assign(n, 0);
  std::vector<std::vector<double>> per_station(n);
  std::vector<char> used(tracks.size(), 0);
  for (int t : near) {
    const double s = profile.StationOf(tracks[t].position_in_world);
    const double vn = tracks[t].velocity_m_s.dot(normal);
    const int lo = std::max(0, static_cast<int>(std::floor((s - window - left) / spacing)));
    const int hi = std::min(n - 1, static_cast<int>(std::ceil((s + window - left) / spacing)));
    for (int i = lo; i <= hi; ++i)
      if (std::abs(s - m.station_m[i]) <= window) {
        per_station[i].push_back(vn);
        used[t] = 1;
      }
  }
  for (char u : used) r.tracks_used += u;
  int measured_count = 0, reverse = 0;
  for (int i = 0; i < n; ++i) {
    StationResult& st = r.stations[i];
    const auto& v = per_station[i];
    st.track_count = static_cast<int>(v.size());
    if (v.empty()) continue;
    const double med = Median(v);
    std::vector<double> dev;
    double mean = 0;
    for (double x : v) {
      dev.push_back(std::abs(x - med));
      mean += x;
    }
    mean /= v.size();
    double var = 0;
    for (double x : v) var += (x - mean) * (x - mean);
    st.measured_surface_velocity_m_s = med;
    st.spread_mad_m_s = 1.4826 * Median(dev);
    st.spread_std_m_s = v.size() > 1 ? std::sqrt(var / (v.size() - 1)) : 0.0;
    // Standard uncertainty of a median: sqrt(pi/2) sigma / sqrt(n); sigma from the MAD (robust), but not
    // below the standard deviation's estimate when the MAD collapses (many identical values).
    const double sigma = st.spread_mad_m_s > 0 ? st.spread_mad_m_s : st.spread_std_m_s;
    st.velocity_uncertainty_m_s =
        std::max(o.velocity_std_floor_mps,
                 SmallSampleFactor(st.track_count) * 1.2533 * sigma / std::sqrt(double(v.size())));
    if (st.track_count >= o.min_tracks_per_station) {
      m.measured[i] = 1;
      m.velocity_m_s[i] = med;
      m.velocity_std_m_s[i] = st.velocity_uncertainty_m_s;
      ++measured_count;
      if (med < 0) ++reverse;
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

  // 3-4. Nominal evaluation with the station table.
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
  double surface_flux = 0, measured_q = 0, filled_q = 0;
  for (int i = 0; i < n; ++i) {
    const VerticalState& x = w.v[i];
    StationResult& st = r.stations[i];
    st.station_m = x.station_m;
    st.point_in_world = profile.PointAtStation(x.station_m);
    st.bed_elevation_m = x.bed_m;
    st.depth_m = x.depth_m;
    st.width_m = prim.width_m[i];
    st.area_m2 = prim.area_m2_per_vertical[i];
    st.surface_velocity_m_s = x.surface_m_s;
    st.coefficient = x.coefficient;
    st.mean_velocity_m_s = x.mean_m_s;
    st.discharge_m3s = prim.discharge_m3s_per_vertical[i];
    st.discharge_share = st.discharge_m3s / r.discharge_m3s;
    st.is_edge = x.edge;
    st.flag = x.flag;
    if (!m.measured[i]) st.velocity_uncertainty_m_s = o.fill_relative_std * std::abs(x.surface_m_s);
    surface_flux += x.surface_m_s * st.area_m2;
    if (m.measured[i]) measured_q += st.discharge_m3s;
    else filled_q += st.discharge_m3s;
    if (st.flag == StationFlag::kMeasured) ++r.measured_stations;
    else if (st.flag != StationFlag::kDry && st.depth_m > 0) ++r.filled_stations;
  }
  r.mean_velocity_m_s = r.area_m2 > 0 ? r.discharge_m3s / r.area_m2 : 0;
  r.mean_surface_velocity_m_s = r.area_m2 > 0 ? surface_flux / r.area_m2 : 0;
  r.measured_share = measured_q / r.discharge_m3s;

  // 5. Monte Carlo.
  if (o.monte_carlo_draws > 0) {
    int dry = 0;
    std::vector<double> qs = MonteCarlo(m, water_level, Sources{}, o.monte_carlo_draws, o.seed, &dry);
    if (dry > 0)
      r.warnings.push_back(fmt::format("{} of {} Monte Carlo draws left the section dry (water level uncertainty "
                                       "larger than the depth)", dry, o.monte_carlo_draws));
    if (qs.size() < 2) ThrowProcessing("{}: Monte Carlo produced no valid draw", name);
    UncertaintyResult& u = r.uncertainty;
    u.draws = static_cast<int>(qs.size());
    for (double x : qs) u.mean_m3s += x;
    u.mean_m3s /= qs.size();
    u.std_m3s = StdDev(qs);
    u.expanded_k2_m3s = 2 * u.std_m3s;
    std::sort(qs.begin(), qs.end());
    u.p025_m3s = QuantileOfSorted(qs, 0.025);
    u.p975_m3s = QuantileOfSorted(qs, 0.975);
    if (o.uncertainty_budget) {
      auto one = [&](Sources s) {
        int d = 0;
        return StdDev(MonteCarlo(m, water_level, s, o.monte_carlo_draws, o.seed, &d));
      };
      u.std_water_level_m3s = one({true, false, false, false});
      u.std_velocity_m3s = one({false, true, false, false});
      u.std_coefficient_m3s = one({false, false, true, false});
      u.std_bed_m3s = one({false, false, false, true});
    }
  }

  // 6. Sensitivity to the water level.
  for (double d : {-0.03, -0.02, -0.01, 0.01, 0.02, 0.03}) {
    Perturbation p;
    p.level_offset_m = d;
    const double qd = Evaluate(m, water_level.level_m, p, &w);
    SensitivityResult s;
    s.delta_level_m = d;
    s.discharge_m3s = std::isfinite(qd) ? qd : 0.0;
    s.relative_change = (s.discharge_m3s - r.discharge_m3s) / r.discharge_m3s;
    r.sensitivity.push_back(s);
  }

  // Warnings.
  for (const auto& st : r.stations)
    if (st.discharge_share > o.max_subsection_share)
      r.warnings.push_back(fmt::format("the vertical at station {:.2f} m carries {:.1f} % of Q (more than {:.0f} %; "
                                       "ISO 748 / USGS practice: add verticals)",
                                       st.station_m, 100 * st.discharge_share, 100 * o.max_subsection_share));
  int wet = 0;
  for (const auto& st : r.stations) wet += st.depth_m > 0;
  if (wet < o.min_verticals)
    r.warnings.push_back(fmt::format("only {} wet verticals (ISO 748 recommends at least {})", wet, o.min_verticals));
  if (filled_q / r.discharge_m3s > o.max_filled_share)
    r.warnings.push_back(fmt::format("{:.1f} % of Q is at filled (unmeasured) stations (fill: {})",
                                     100 * filled_q / r.discharge_m3s, FillMethodName(o.fill)));
  const double method_diff = std::abs(r.discharge_mid_section_m3s - r.discharge_mean_section_m3s) / r.discharge_m3s;
  if (method_diff > 0.02)
    r.warnings.push_back(fmt::format("mid- and mean-section discharges differ by {:.1f} % (discretisation error not "
                                     "in u(Q)): add verticals", 100 * method_diff));
  if (r.measured_stations < 5)
    r.warnings.push_back(fmt::format("only {} measured stations (>= {} tracks each): the discharge rests on the fill "
                                     "law", r.measured_stations, o.min_tracks_per_station));
  if (reverse > 0)
    r.warnings.push_back(fmt::format("{} measured stations have reverse (upstream) flow", reverse));
  if (r.wetted_intervals > 1)
    r.warnings.push_back(fmt::format("the section has {} wetted sub-channels (islands or bars): verticals on dry "
                                     "ground carry no discharge", r.wetted_intervals));
  return r;
}

}  // namespace rivermetry::discharge
