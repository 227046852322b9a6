#include "discharge/rating_stage.h"

#include <algorithm>
#include <cmath>

#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/options.h"
#include "core/svg_plot.h"

namespace rivermetry::discharge {
namespace {

int FirstColumn(const CsvTable& t, const std::vector<std::string>& names, bool required, const std::string& what) {
  for (const auto& n : names)
    if (t.Find(n) >= 0) return t.Find(n);
  if (!required) return -1;
  std::string have, alts;
  for (const auto& h : t.header()) have += (have.empty() ? "" : ", ") + h;
  for (const auto& n : names) alts += (alts.empty() ? "" : " or ") + n;
  ThrowInput("{}: missing column {} ({}; header has: {})", t.name(), alts, what, have);
}

Json EigenToJson(const Eigen::MatrixXd& m) {
  Json j = Json::array();
  for (int r = 0; r < m.rows(); ++r) {
    Json row = Json::array();
    for (int c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    j.push_back(row);
  }
  return j;
}

// A finite number for JSON (infinity as null).
Json Num(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

}  // namespace

std::vector<Gauging> ReadGaugingsCsv(const std::string& path) {
  const CsvTable t = CsvTable::Read(path);
  const int ch = FirstColumn(t, {"h_m", "level_m", "h"}, true, "the stage, m");
  const int cq = FirstColumn(t, {"Q_m3s", "Q"}, true, "the discharge, m^3/s");
  const int cu = FirstColumn(t, {"u_Q_m3s"}, false, "");
  const int cp = FirstColumn(t, {"u_Q_percent"}, false, "");
  if (cu < 0 && cp < 0) FirstColumn(t, {"u_Q_m3s", "u_Q_percent"}, true, "the standard uncertainty of Q");
  const int cuh = FirstColumn(t, {"u_h_m"}, false, "");
  const int ct = FirstColumn(t, {"time"}, false, "");
  const int cuse = FirstColumn(t, {"use"}, false, "");
  std::vector<Gauging> out;
  for (size_t r = 0; r < t.rows(); ++r) {
    Gauging g;
    const int line = t.LineOf(r);
    g.source = fmt::format("{}:{}", path, line);
    auto bad = [&](int col, const std::string& why) {
      ThrowInput("{}:{}: column '{}': '{}' {}", path, line, t.header()[col], t.Cell(r, col), why);
    };
    g.h_m = t.Number(r, ch);
    if (!std::isfinite(g.h_m)) bad(ch, "is not finite");
    g.q_m3s = t.Number(r, cq);
    if (!(g.q_m3s > 0) || !std::isfinite(g.q_m3s)) bad(cq, "is not a positive discharge");
    if (cu >= 0) {
      g.u_q_m3s = t.Number(r, cu);
      if (!(g.u_q_m3s > 0) || !std::isfinite(g.u_q_m3s)) bad(cu, "is not a positive standard uncertainty");
    } else {
      const double pct = t.Number(r, cp);
      if (!(pct > 0) || !std::isfinite(pct)) bad(cp, "is not a positive standard uncertainty");
      g.u_q_m3s = pct / 100.0 * g.q_m3s;
    }
    if (cuh >= 0 && !t.Cell(r, cuh).empty()) {
      g.u_h_m = t.Number(r, cuh);
      if (!(g.u_h_m >= 0) || !std::isfinite(g.u_h_m)) bad(cuh, "is not a standard uncertainty >= 0");
    }
    if (ct >= 0) g.time = t.Cell(r, ct);
    if (cuse >= 0) g.use = t.Boolean(r, cuse);
    out.push_back(g);
  }
  int usable = 0;
  for (const auto& g : out) usable += g.use;
  if (usable < 3) ThrowInput("{}: {} usable gaugings; at least 3 are needed", path, usable);
  return out;
}

Json RatingReport::ToJson() const {
  Json j;
  j["model"] = "segmented power law Q = a_k (h - h0_k)^b_k, continuous at the breakpoints (BaRatin)";
  j["controls"] = controls;
  j["controls_choice"] = controls_choice;
  Json cand = Json::array();
  for (const auto& c : candidates)
    cand.push_back({{"controls", c.controls},
                    {"parameters", c.parameters},
                    {"neg2_log_likelihood", c.neg2_log_likelihood},
                    {"bic", c.bic}});
  j["candidates"] = cand;
  Json ctl = Json::array();
  for (const auto& c : control)
    ctl.push_back({{"type", ControlTypeName(c.type)},
                   {"a", c.a},
                   {"b", c.b},
                   {"h0_m", c.h0_m},
                   {"from_h_m", c.from_h_m},
                   {"to_h_m", Num(c.to_h_m)}});
  j["control"] = ctl;
  Json ps = Json::array();
  for (const auto& p : parameters)
    ps.push_back({{"name", p.name},
                  {"map", p.map},
                  {"median", p.median},
                  {"std", p.std},
                  {"interval_95", {p.p025, p.p975}},
                  {"rhat", Num(p.rhat)},
                  {"ess", Num(p.ess)}});
  j["parameters"] = ps;
  j["covariance"] = {{"names", parameter_names}, {"matrix", EigenToJson(covariance)}};
  j["correlation"] = {{"names", parameter_names}, {"matrix", EigenToJson(correlation)}};
  j["remnant_error"] = {{"model", remnant_error}, {"gamma_map", gamma_map}};
  j["h0_prior"] = {{"from_profile", h0_prior_from_profile}, {"mean_m", Num(h0_prior_mean_m)}};
  j["channel_exponent_prior"] = {{"from_profile", exponent_prior_from_profile}, {"mean", channel_exponent_prior_mean}};
  j["gauged_range_m"] = {h_min_m, h_max_m};
  j["gaugings"] = {{"total", gaugings_total}, {"used", gaugings_used}, {"chi2", chi2}};
  Json gs = Json::array();
  for (const auto& g : gaugings)
    gs.push_back({{"time", g.gauging.time},
                  {"h_m", g.gauging.h_m},
                  {"Q_m3s", g.gauging.q_m3s},
                  {"u_Q_m3s", g.gauging.u_q_m3s},
                  {"u_h_m", g.gauging.u_h_m},
                  {"source", g.gauging.source},
                  {"status", g.status},
                  {"reason", g.reason},
                  {"used", g.used},
                  {"Q_fit_m3s", g.q_fit_m3s},
                  {"residual_m3s", g.residual_m3s},
                  {"standardised_residual", g.standardised},
                  {"studentised_residual", Num(g.studentised)},
                  {"outlier", g.outlier}});
  j["gauging_residuals"] = gs;
  j["mcmc"] = {{"method", "adaptive Metropolis (Haario et al. 2001), proposal adapted during burn-in only"},
               {"chains", mcmc.chains},
               {"samples_per_chain", mcmc.samples_per_chain},
               {"burn_in", mcmc.burn_in},
               {"acceptance_rate", mcmc.acceptance_rate},
               {"max_rhat", mcmc.max_rhat},
               {"min_ess", Num(mcmc.min_ess)},
               {"converged", mcmc.converged}};
  Json cv = Json::array();
  for (const auto& p : curve)
    cv.push_back({{"h_m", p.h_m},
                  {"Q_m3s", p.q_m3s},
                  {"Q_median_m3s", p.q_median_m3s},
                  {"interval_95_m3s", {p.p025_m3s, p.p975_m3s}},
                  {"total_interval_95_m3s", {p.total_p025_m3s, p.total_p975_m3s}},
                  {"extrapolated", p.extrapolated}});
  j["curve"] = cv;
  j["seconds"] = seconds;
  j["warnings"] = warnings;
  return j;
}

std::vector<std::string> RatingCurveHeader() {
  return {"h_m", "Q_m3s", "Q_median_m3s", "p025_m3s", "p975_m3s", "total_p025_m3s", "total_p975_m3s", "extrapolated"};
}

std::vector<std::string> GaugingResidualsHeader() {
  return {"time",         "h_m",           "Q_m3s",
          "u_Q_m3s",      "u_h_m",         "Q_fit_m3s",
          "residual_m3s", "total_std_m3s", "standardised_residual",
          "studentised_residual", "outlier", "status",
          "reason",       "source"};
}

std::string RatingPlotSvg(const RatingReport& r) {
  std::string title = fmt::format("Rating curve: {} control(s), {} of {} gaugings used", r.controls, r.gaugings_used,
                                  r.gaugings_total);
  SvgPlot p(title, "discharge Q (m3/s)", "stage h (m)");
  std::vector<double> tx, ty, px, py;
  for (const auto& c : r.curve) tx.push_back(c.total_p025_m3s), ty.push_back(c.h_m);
  for (auto it = r.curve.rbegin(); it != r.curve.rend(); ++it) tx.push_back(it->total_p975_m3s), ty.push_back(it->h_m);
  for (const auto& c : r.curve) px.push_back(c.p025_m3s), py.push_back(c.h_m);
  for (auto it = r.curve.rbegin(); it != r.curve.rend(); ++it) px.push_back(it->p975_m3s), py.push_back(it->h_m);
  p.AddPolygon(tx, ty, "#c6dbef", 0.6, "95 % band with remnant error");
  p.AddPolygon(px, py, "#6baed6", 0.6, "95 % band (parametric)");
  // The curve: solid over the gauged range, dashed where extrapolated.
  std::vector<double> qi, hi, ql, hl, qu, hu;
  for (const auto& c : r.curve) {
    if (c.h_m <= r.h_min_m) ql.push_back(c.q_m3s), hl.push_back(c.h_m);
    if (c.h_m >= r.h_min_m && c.h_m <= r.h_max_m) qi.push_back(c.q_m3s), hi.push_back(c.h_m);
    if (c.h_m >= r.h_max_m) qu.push_back(c.q_m3s), hu.push_back(c.h_m);
  }
  p.AddLine(qi, hi, "#08306b", 2.0, "curve (posterior mode)");
  if (ql.size() > 1) p.AddLine(ql, hl, "#08306b", 1.5, "extrapolated", true);
  if (qu.size() > 1) p.AddLine(qu, hu, "#08306b", 1.5, ql.size() > 1 ? "" : "extrapolated", true);
  double qmax = 0;
  for (const auto& c : r.curve) qmax = std::max(qmax, c.total_p975_m3s);
  for (const auto& g : r.gaugings) qmax = std::max(qmax, g.gauging.q_m3s + 2 * g.gauging.u_q_m3s);
  p.AddLine({0, qmax}, {r.h_min_m, r.h_min_m}, "#999999", 1.0, "gauged range", true);
  p.AddLine({0, qmax}, {r.h_max_m, r.h_max_m}, "#999999", 1.0, "", true);
  std::vector<double> uq, uh, oq, oh, xq, xh;
  for (const auto& g : r.gaugings) {
    const double q = g.gauging.q_m3s, h = g.gauging.h_m, u = 1.96 * g.gauging.u_q_m3s;
    p.AddLine({q - u, q + u}, {h, h}, g.outlier ? "#d62728" : "#444444", 1.0);
    if (g.status == "excluded_by_user") xq.push_back(q), xh.push_back(h);
    else if (g.outlier) oq.push_back(q), oh.push_back(h);
    else uq.push_back(q), uh.push_back(h);
  }
  p.AddPoints(uq, uh, "#000000", 3.0, "gaugings (+-1.96 u(Q))");
  if (!oq.empty()) p.AddPoints(oq, oh, "#d62728", 4.0, "outliers");
  if (!xq.empty()) p.AddPoints(xq, xh, "#aaaaaa", 3.0, "excluded by the user");
  return p.Render(900, 600);
}

void WriteRatingOutputs(const RatingReport& r, const std::string& dir) {
  EnsureDirectory(dir);
  WriteJsonFile(JoinPath(dir, "rating.json"), r.ToJson());
  std::vector<std::vector<std::string>> rows;
  for (const auto& c : r.curve)
    rows.push_back({fmt::format("{:.4f}", c.h_m), fmt::format("{:.6g}", c.q_m3s), fmt::format("{:.6g}", c.q_median_m3s),
                    fmt::format("{:.6g}", c.p025_m3s), fmt::format("{:.6g}", c.p975_m3s),
                    fmt::format("{:.6g}", c.total_p025_m3s), fmt::format("{:.6g}", c.total_p975_m3s),
                    c.extrapolated ? "1" : "0"});
  WriteCsv(JoinPath(dir, "rating_curve.csv"), RatingCurveHeader(), rows);
  rows.clear();
  for (const auto& g : r.gaugings)
    rows.push_back({g.gauging.time, fmt::format("{:.4f}", g.gauging.h_m), fmt::format("{:.6g}", g.gauging.q_m3s),
                    fmt::format("{:.6g}", g.gauging.u_q_m3s), fmt::format("{:.4f}", g.gauging.u_h_m),
                    fmt::format("{:.6g}", g.q_fit_m3s), fmt::format("{:.6g}", g.residual_m3s),
                    fmt::format("{:.6g}", g.total_std_m3s), fmt::format("{:.4f}", g.standardised),
                    std::isfinite(g.studentised) ? fmt::format("{:.4f}", g.studentised) : std::string(),
                    g.outlier ? "1" : "0", g.status, g.reason, g.gauging.source});
  WriteCsv(JoinPath(dir, "gaugings_residuals.csv"), GaugingResidualsHeader(), rows);
  WriteFileAtomic(JoinPath(dir, "rating.svg"), RatingPlotSvg(r));
}

double ConveyanceExponent(const SectionProfile& profile, double h0_m, double h_lo_m, double h_hi_m) {
  if (!(h_lo_m > h0_m) || !(h_hi_m >= h_lo_m))
    ThrowInput("rating: conveyance exponent over [{}, {}] m needs stages above h0 = {} m", h_lo_m, h_hi_m, h0_m);
  const auto& pts = profile.points();
  auto conveyance = [&](double h) {
    // exact for a linear bed between profile points: the depth is linear, its 5/3 power integrated by Simpson on
    // 16 sub-intervals per segment part (the wet part of a segment cut at the water line)
    double k = 0;
    for (size_t i = 1; i < pts.size(); ++i) {
      double s0 = pts[i - 1].station_m, s1 = pts[i].station_m;
      double d0 = h - pts[i - 1].point_in_world.z(), d1 = h - pts[i].point_in_world.z();
      if (s1 <= s0 || (d0 <= 0 && d1 <= 0)) continue;
      if (d0 < 0) {
        s0 += (s1 - s0) * (-d0) / (d1 - d0);
        d0 = 0;
      } else if (d1 < 0) {
        s1 = s0 + (s1 - s0) * d0 / (d0 - d1);
        d1 = 0;
      }
      // integral of (d0 + (d1 - d0) t)^(5/3) (s1 - s0) dt over [0, 1], in closed form
      const double len = s1 - s0;
      k += std::abs(d1 - d0) < 1e-12 ? len * std::pow(d0, 5.0 / 3.0)
                                     : len * (std::pow(d1, 8.0 / 3.0) - std::pow(d0, 8.0 / 3.0)) / (8.0 / 3.0 * (d1 - d0));
    }
    return k;
  };
  const int n = 40;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (int i = 0; i < n; ++i) {
    const double h = h_lo_m + (h_hi_m - h_lo_m) * i / (n - 1);
    const double k = conveyance(h);
    if (!(k > 0)) ThrowInput("rating: section '{}' is dry at {:.3f} m", profile.id(), h);
    const double x = std::log(h - h0_m), y = std::log(k);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  const double den = n * sxx - sx * sx;
  if (!(std::abs(den) > 1e-300)) return 5.0 / 3.0;  // one stage only: the wide-channel value
  return (n * sxy - sx * sy) / den;
}

RatingReport RunRatingStage(const std::vector<Gauging>& gaugings, const SectionProfile* profile,
                            const RatingOptions& options, const std::string& out_dir, const Json& inputs) {
  options.Check();
  const double bed = profile ? profile->LowestBed() : std::numeric_limits<double>::quiet_NaN();
  LogInfo("rating: {} gaugings{}", gaugings.size(),
          profile ? fmt::format(", section '{}' (lowest bed {:.3f} m: prior of h0)", profile->id(), bed) : "");
  RatingOptions o = options;
  double b_geo = std::numeric_limits<double>::quiet_NaN();
  if (profile && options.exponent_prior_from_profile) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& g : gaugings)
      if (g.use && g.h_m > bed) {
        lo = std::min(lo, g.h_m);
        hi = std::max(hi, g.h_m);
      }
    if (lo < hi) {
      b_geo = ConveyanceExponent(*profile, bed + options.h0_prior_offset_m, lo, hi);
      if (b_geo > options.min_exponent && b_geo < options.max_exponent) {
        o.channel_exponent_prior_mean = b_geo;
        LogInfo("rating: section '{}': Manning conveyance exponent {:.3f} over [{:.3f}, {:.3f}] m: prior mean of the "
                "channel exponent", profile->id(), b_geo, lo, hi);
      } else {
        b_geo = std::numeric_limits<double>::quiet_NaN();
      }
    }
  }
  RatingReport r = FitRatingCurve(gaugings, o, bed);
  r.exponent_prior_from_profile = std::isfinite(b_geo);
  r.channel_exponent_prior_mean = o.channel_exponent_prior_mean;
  WriteRatingOutputs(r, out_dir);
  Json eff;
  eff["inputs"] = inputs;
  eff["rating"] = options.ToJson();
  WriteEffectiveOptions(out_dir, "rating", eff);
  std::string acc;
  for (double a : r.mcmc.acceptance_rate) acc += fmt::format("{}{:.2f}", acc.empty() ? "" : ", ", a);
  LogInfo("rating: {} control(s) ({}), {} of {} gaugings used, gauged range [{:.3f}, {:.3f}] m, gamma {:.4f}; MCMC "
          "acceptance {}, max R-hat {:.3f} ({:.2f} s)",
          r.controls, r.controls_choice, r.gaugings_used, r.gaugings_total, r.h_min_m, r.h_max_m, r.gamma_map, acc,
          r.mcmc.max_rhat, r.seconds);
  for (const auto& w : r.warnings) LogWarning("rating: {}", w);
  return r;
}

RatingReport RunRatingStage(const RatingStageInputs& in, const RatingOptions& options, const std::string& out_dir) {
  options.Check();
  if (in.gaugings_csv.empty()) ThrowInput("rating: no gaugings CSV given");
  const std::vector<Gauging> g = ReadGaugingsCsv(in.gaugings_csv);
  Json inputs = {{"gaugings_csv", in.gaugings_csv}, {"profile_csv", in.profile_csv}, {"section_id", in.section_id}};
  if (in.profile_csv.empty()) return RunRatingStage(g, nullptr, options, out_dir, inputs);
  const SectionProfile profile = ReadProfileCsv(in.profile_csv, in.section_id);
  return RunRatingStage(g, &profile, options, out_dir, inputs);
}

RatingOptions ReadRatingConfigFile(const std::string& path) {
  RatingOptions o;
  OptionTable t;
  DescribeOptions(t.Root(), o);
  const YAML::Node root = LoadYamlFile(path);
  const bool nested = root.IsMap() && root["rating"];
  t.ReadYaml(nested ? root["rating"] : root, path, nested ? "rating" : "");
  o.Check();
  return o;
}

}  // namespace rivermetry::discharge
