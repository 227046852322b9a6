#include "discharge/discharge_steps.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "core/error.h"
#include "core/stats.h"

namespace rivermetry::discharge::internal {

StationLayout PlaceStations(const SectionProfile& profile, double level_m, const DischargeOptions& o,
                            const std::string& name) {
  StationLayout l;
  const auto intervals = profile.WettedIntervals(level_m);
  if (intervals.empty())
    ThrowInput("{} has no wetted part at water level {:.3f} m (lowest bed point {:.3f} m)", name, level_m,
               profile.LowestBed());
  const double left = intervals.front().first, right = intervals.back().second;
  l.left_m = left;
  l.right_m = right;
  l.wetted_intervals = static_cast<int>(intervals.size());
  for (const auto& iv : intervals) l.top_width_m += iv.second - iv.first;
  if (profile.points().front().point_in_world.z() < level_m)
    l.warnings.push_back(fmt::format("water level {:.3f} m is above the profile's first point (station {:.2f} m): "
                                     "the section is cut off there and treated as a vertical wall",
                                     level_m, profile.min_station_m()));
  if (profile.points().back().point_in_world.z() < level_m)
    l.warnings.push_back(fmt::format("water level {:.3f} m is above the profile's last point (station {:.2f} m): "
                                     "the section is cut off there and treated as a vertical wall",
                                     level_m, profile.max_station_m()));
  int n = o.station_count;
  if (o.station_spacing_m > 0) n = std::max(2, static_cast<int>(std::ceil((right - left) / o.station_spacing_m - 1e-9))) + 1;
  l.spacing_m = (right - left) / (n - 1);
  l.window_m = o.station_window_m > 0 ? o.station_window_m : 0.5 * l.spacing_m;
  l.station_m.resize(n);
  l.bed_m.resize(n);
  for (int i = 0; i < n; ++i) {
    l.station_m[i] = i == n - 1 ? right : left + i * l.spacing_m;
    l.bed_m[i] = profile.BedElevation(l.station_m[i]);
  }
  return l;
}

std::vector<int> TracksNearSection(const SectionProfile& profile, const std::vector<SurfaceTrack>& tracks,
                                   const StationLayout& l, const DischargeOptions& o, const std::string& name) {
  if (tracks.empty()) ThrowInput("no surface-velocity tracks given for {}", name);
  std::vector<int> near;
  double nearest = std::numeric_limits<double>::infinity();
  for (size_t t = 0; t < tracks.size(); ++t) {
    const Eigen::Vector2d& p = tracks[t].position_in_world;
    nearest = std::min(nearest, profile.DistanceToSegment(p));
    const double s = profile.StationOf(p);
    if (std::abs(profile.OffsetOf(p)) <= o.max_distance_to_section_m && s >= l.left_m - l.window_m &&
        s <= l.right_m + l.window_m)
      near.push_back(static_cast<int>(t));
  }
  if (near.empty()) {
    if (nearest > o.far_away_m)
      ThrowInput("the nearest of {} tracks is {:.0f} m from {} (more than far_away_m = {} m): are the tracks and the "
                 "section in the same coordinate reference system?",
                 tracks.size(), nearest, name, o.far_away_m);
    ThrowInput("no track within {} m of the wetted part of {} (stations {:.2f}..{:.2f} m; the nearest of {} tracks "
               "is {:.2f} m from the section line)",
               o.max_distance_to_section_m, name, l.left_m, l.right_m, tracks.size(), nearest);
  }
  return near;
}

Eigen::Vector2d FlowNormal(const SectionProfile& profile, const std::vector<SurfaceTrack>& tracks,
                           const std::vector<int>& near, bool auto_orient, bool* flipped) {
  Eigen::Vector2d normal = profile.normal_in_world();
  std::vector<double> vn;
  for (int t : near) vn.push_back(tracks[t].velocity_m_s.dot(normal));
  *flipped = false;
  if (auto_orient && Median(vn) < 0) {
    normal = -normal;
    *flipped = true;
  }
  return normal;
}

std::vector<std::vector<double>> NormalVelocitiesPerStation(const SectionProfile& profile,
                                                            const std::vector<SurfaceTrack>& tracks,
                                                            const std::vector<int>& near,
                                                            const Eigen::Vector2d& normal, const StationLayout& l,
                                                            std::vector<char>* used) {
  const int n = static_cast<int>(l.station_m.size());
  std::vector<std::vector<double>> per_station(n);
  used->assign(tracks.size(), 0);
  for (int t : near) {
    const double s = profile.StationOf(tracks[t].position_in_world);
    const double vn = tracks[t].velocity_m_s.dot(normal);
    const int lo = std::max(0, static_cast<int>(std::floor((s - l.window_m - l.left_m) / l.spacing_m)));
    const int hi = std::min(n - 1, static_cast<int>(std::ceil((s + l.window_m - l.left_m) / l.spacing_m)));
    for (int i = lo; i <= hi; ++i)
      if (std::abs(s - l.station_m[i]) <= l.window_m) {
        per_station[i].push_back(vn);
        (*used)[t] = 1;
      }
  }
  return per_station;
}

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

StationResult StationStatistics(const std::vector<double>& v, double velocity_std_floor_mps) {
  StationResult st;
  st.track_count = static_cast<int>(v.size());
  if (v.empty()) return st;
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
      std::max(velocity_std_floor_mps, SmallSampleFactor(st.track_count) * 1.2533 * sigma / std::sqrt(double(v.size())));
  return st;
}

void BuildVerticals(const SectionModel& m, double level, double left, double right, const Perturbation& p,
                    std::vector<VerticalState>* verticals) {
  auto& vs = *verticals;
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
}

void AssignMeasuredVelocities(const SectionModel& m, const Perturbation& p, std::vector<VerticalState>* verticals) {
  for (auto& x : *verticals) {
    if (!m.measured[x.index]) continue;
    x.surface_m_s = m.velocity_m_s[x.index] + (p.velocity_offset_m_s ? p.velocity_offset_m_s[x.index] : 0.0);
    x.flag = StationFlag::kMeasured;
  }
}

void FillUnmeasuredVelocities(const SectionModel& m, double left, double right, const Perturbation& p, Work* w) {
  const DischargeOptions& o = *m.options;
  auto& vs = w->v;
  const int k = static_cast<int>(vs.size());
  // Nearest measured anchors on each side.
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
}

void ApplyVelocityCoefficient(const CoefficientOptions& coefficient, const Perturbation& p,
                              std::vector<VerticalState>* verticals) {
  for (VerticalState& x : *verticals) {
    if (x.depth_m <= 0 && !x.edge) x.flag = StationFlag::kDry;
    x.coefficient = VelocityCoefficient(coefficient, x.depth_m) + p.coefficient_offset;
    x.surface_m_s *= p.velocity_scale;
    x.mean_m_s = x.coefficient * x.surface_m_s;
  }
}

double IntegrateVerticals(IntegrationMethod method, Work* w) {
  const int k = static_cast<int>(w->v.size());
  w->b.resize(k);
  w->d.resize(k);
  w->u.resize(k);
  for (int j = 0; j < k; ++j) {
    w->b[j] = w->v[j].station_m;
    w->d[j] = w->v[j].depth_m;
    w->u[j] = w->v[j].mean_m_s;
  }
  return method == IntegrationMethod::kMidSection ? MidSectionDischarge(w->b.data(), w->d.data(), w->u.data(), k)
                                                  : MeanSectionDischarge(w->b.data(), w->d.data(), w->u.data(), k);
}

double Evaluate(const SectionModel& m, double level_m, const Perturbation& p, Work* w) {
  const DischargeOptions& o = *m.options;
  const double level = level_m + p.level_offset_m;
  double left = 0, right = 0;
  if (!m.profile->WettedExtent(level, &left, &right)) return std::numeric_limits<double>::quiet_NaN();
  BuildVerticals(m, level, left, right, p, &w->v);
  AssignMeasuredVelocities(m, p, &w->v);
  FillUnmeasuredVelocities(m, left, right, p, w);
  ApplyVelocityCoefficient(o.coefficient, p, &w->v);
  return IntegrateVerticals(o.method, w);
}

double AssembleStationTable(const SectionModel& m, const Work& w, const IntegrationResult& prim,
                            DischargeReport* report) {
  DischargeReport& r = *report;
  const DischargeOptions& o = *m.options;
  double surface_flux = 0, measured_q = 0, filled_q = 0;
  for (int i = 0; i < m.n; ++i) {
    const VerticalState& x = w.v[i];
    StationResult& st = r.stations[i];
    st.station_m = x.station_m;
    st.point_in_world = m.profile->PointAtStation(x.station_m);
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
  return filled_q;
}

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

UncertaintyResult SummarizeDraws(std::vector<double> qs) {
  UncertaintyResult u;
  u.draws = static_cast<int>(qs.size());
  for (double x : qs) u.mean_m3s += x;
  u.mean_m3s /= qs.size();
  u.std_m3s = StdDev(qs);
  u.expanded_k2_m3s = 2 * u.std_m3s;
  std::sort(qs.begin(), qs.end());
  u.p025_m3s = QuantileOfSorted(qs, 0.025);
  u.p975_m3s = QuantileOfSorted(qs, 0.975);
  return u;
}

void UncertaintyBudget(const SectionModel& m, const WaterLevel& wl, UncertaintyResult* u) {
  const DischargeOptions& o = *m.options;
  auto one = [&](Sources s) {
    int d = 0;
    return StdDev(MonteCarlo(m, wl, s, o.monte_carlo_draws, o.seed, &d));
  };
  u->std_water_level_m3s = one({true, false, false, false});
  u->std_velocity_m3s = one({false, true, false, false});
  u->std_coefficient_m3s = one({false, false, true, false});
  u->std_bed_m3s = one({false, false, false, true});
}

std::vector<SensitivityResult> WaterLevelSensitivity(const SectionModel& m, double level_m, double q) {
  std::vector<SensitivityResult> out;
  Work w;
  for (double d : {-0.03, -0.02, -0.01, 0.01, 0.02, 0.03}) {
    Perturbation p;
    p.level_offset_m = d;
    const double qd = Evaluate(m, level_m, p, &w);
    SensitivityResult s;
    s.delta_level_m = d;
    s.discharge_m3s = std::isfinite(qd) ? qd : 0.0;
    s.relative_change = (s.discharge_m3s - q) / q;
    out.push_back(s);
  }
  return out;
}

void AddWarnings(const DischargeOptions& o, double filled_q, int reverse, DischargeReport* report) {
  DischargeReport& r = *report;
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
}

}  // namespace rivermetry::discharge::internal
