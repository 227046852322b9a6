// The rating curve fit (rating_curve.h): mode by iteratively reweighted Levenberg-Marquardt and a Nelder-Mead
// polish, outliers by externally studentised residuals, posterior by adaptive Metropolis, band on an h grid.
#include "discharge/rating_curve.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>
#include <sstream>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "core/error.h"
#include "core/stats.h"
#include "discharge/rating_internal.h"

namespace rivermetry::discharge {

const char* ControlTypeName(ControlType t) {
  switch (t) {
    case ControlType::kSection: return "section";
    case ControlType::kChannel: return "channel";
    case ControlType::kOverbank: return "overbank";
  }
  return "?";
}

using namespace rating_internal;  // NOLINT: the fit's internals (rating_internal.h), this file only

namespace {

std::vector<std::string> SplitNames(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

ControlType ParseControlType(const std::string& s) {
  if (s == "section") return ControlType::kSection;
  if (s == "channel") return ControlType::kChannel;
  if (s == "overbank") return ControlType::kOverbank;
  ThrowInput("invalid option control_types: '{}' is not a control type (section, channel, overbank)", s);
}

std::vector<ControlType> ControlTypes(const RatingOptions& o, int k) {
  const std::vector<std::string> names = SplitNames(o.control_types);
  std::vector<ControlType> t;
  if (names.empty()) {
    if (k == 1) return {ControlType::kChannel};
    t = {ControlType::kSection, ControlType::kChannel, ControlType::kOverbank};
  } else {
    for (const auto& n : names) t.push_back(ParseControlType(n));
    if (static_cast<int>(t.size()) < k)
      ThrowInput("option control_types '{}' names {} controls but the fit uses {}", o.control_types, t.size(), k);
  }
  t.resize(k);
  return t;
}

}  // namespace


void RatingOptions::Check() const {
  RM_CHECK_OPTION(controls == "auto" || controls == "1" || controls == "2" || controls == "3", "controls", controls);
  RM_CHECK_OPTION(min_gaugings_per_control >= 3, "min_gaugings_per_control", min_gaugings_per_control);
  for (const auto& n : SplitNames(control_types)) ParseControlType(n);
  RM_CHECK_OPTION(SplitNames(control_types).size() <= 3, "control_types", control_types);
  RM_CHECK_OPTION(channel_exponent_prior_std > 0, "channel_exponent_prior_std", channel_exponent_prior_std);
  RM_CHECK_OPTION(min_exponent > 0 && min_exponent < max_exponent, "min_exponent", min_exponent);
  RM_CHECK_OPTION(max_exponent <= 10, "max_exponent", max_exponent);
  RM_CHECK_OPTION(channel_exponent_prior_mean > min_exponent && channel_exponent_prior_mean < max_exponent,
                  "channel_exponent_prior_mean", channel_exponent_prior_mean);
  RM_CHECK_OPTION(std::isfinite(h0_prior_offset_m), "h0_prior_offset_m", h0_prior_offset_m);
  RM_CHECK_OPTION(h0_prior_std_m > 0, "h0_prior_std_m", h0_prior_std_m);
  RM_CHECK_OPTION(max_h0_depth_m > 0, "max_h0_depth_m", max_h0_depth_m);
  RM_CHECK_OPTION(remnant_error == "none" || remnant_error == "proportional", "remnant_error", remnant_error);
  RM_CHECK_OPTION(max_remnant > 0 && max_remnant <= 2, "max_remnant", max_remnant);
  RM_CHECK_OPTION(outlier_threshold > 0, "outlier_threshold", outlier_threshold);
  RM_CHECK_OPTION(max_outlier_share >= 0 && max_outlier_share < 0.5, "max_outlier_share", max_outlier_share);
  RM_CHECK_OPTION(mcmc_chains >= 1 && mcmc_chains <= 16, "mcmc_chains", mcmc_chains);
  RM_CHECK_OPTION(mcmc_samples >= 100, "mcmc_samples", mcmc_samples);
  RM_CHECK_OPTION(mcmc_burn_in >= 100, "mcmc_burn_in", mcmc_burn_in);
  RM_CHECK_OPTION(band_samples >= 50, "band_samples", band_samples);
  RM_CHECK_OPTION(grid_points >= 2 && grid_points <= 100000, "grid_points", grid_points);
  RM_CHECK_OPTION(grid_extension >= 0 && grid_extension <= 10, "grid_extension", grid_extension);
  RM_CHECK_OPTION(max_rhat > 1, "max_rhat", max_rhat);
}

double SegmentedPowerLaw(const std::vector<double>& params, int controls, double h_m) {
  RM_CHECK(static_cast<int>(params.size()) >= 3 * controls && controls >= 1 && controls <= 3);
  std::vector<double> x(params.begin(), params.begin() + 3 * controls);
  for (int c = 0; c < controls; ++c) x[3 * c + 1] = std::log(params[3 * c + 1]);
  return EvalX(x.data(), controls, h_m).q;
}

double RatingReport::DischargeAt(double h_m) const {
  std::vector<double> p;
  for (size_t c = 0; c < control.size(); ++c) {
    p.push_back(c == 0 ? control[0].h0_m : control[c].from_h_m);
    p.push_back(control[c].a);
    p.push_back(control[c].b);
  }
  return p.empty() ? 0.0 : SegmentedPowerLaw(p, static_cast<int>(control.size()), h_m);
}

RatingReport FitRatingCurve(const std::vector<Gauging>& gaugings, const RatingOptions& o, double lowest_bed_m) {
  o.Check();
  const auto t0 = std::chrono::steady_clock::now();
  RatingReport rep;
  rep.gaugings_total = static_cast<int>(gaugings.size());
  rep.remnant_error = o.remnant_error;
  const bool has_bed = std::isfinite(lowest_bed_m);
  rep.h0_prior_from_profile = has_bed;
  const double h0_mean = has_bed ? lowest_bed_m + o.h0_prior_offset_m : kNaN;
  rep.h0_prior_mean_m = h0_mean;
  for (const auto& g : gaugings) {
    const std::string where = g.source.empty() ? std::string("gauging") : g.source;
    if (!std::isfinite(g.h_m)) ThrowInput("{}: stage h = {} is not finite", where, g.h_m);
    if (!(g.q_m3s > 0) || !std::isfinite(g.q_m3s)) ThrowInput("{}: discharge Q = {} must be positive", where, g.q_m3s);
    if (!(g.u_q_m3s > 0) || !std::isfinite(g.u_q_m3s))
      ThrowInput("{}: u(Q) = {} must be positive", where, g.u_q_m3s);
    if (!(g.u_h_m >= 0) || !std::isfinite(g.u_h_m)) ThrowInput("{}: u(h) = {} must be >= 0", where, g.u_h_m);
    if (has_bed && g.h_m <= h0_mean - 3 * o.h0_prior_std_m)
      ThrowInput("{}: stage h = {} m is below the prior h0 of the first control ({:.3f} m, the lowest bed point of "
                 "the section; 3 sigma = {:.3f} m below it)",
                 where, g.h_m, h0_mean, 3 * o.h0_prior_std_m);
  }
  std::vector<int> user_used;
  for (int i = 0; i < rep.gaugings_total; ++i)
    if (gaugings[i].use) user_used.push_back(i);
  if (user_used.size() < 3)
    ThrowInput("rating: {} usable gaugings (of {}); at least 3 are needed", user_used.size(), gaugings.size());

  // Base problem on the user's gaugings.
  Problem base;
  base.remnant = o.remnant_error == "proportional";
  base.b_lo = o.min_exponent, base.b_hi = o.max_exponent, base.gamma_hi = o.max_remnant;
  base.h0_prior = has_bed, base.h0_mean = h0_mean, base.h0_std = o.h0_prior_std_m;
  base.h0_depth = o.max_h0_depth_m;
  base.bch_mean = o.channel_exponent_prior_mean, base.bch_std = o.channel_exponent_prior_std;
  std::vector<double> sorted_h;
  for (int i : user_used) sorted_h.push_back(gaugings[i].h_m);
  std::sort(sorted_h.begin(), sorted_h.end());
  const int nu = static_cast<int>(sorted_h.size());
  int distinct = 1;
  for (int i = 1; i < nu; ++i) distinct += sorted_h[i] - sorted_h[i - 1] >= 1e-3;
  if (distinct < 3)
    ThrowInput("rating: the {} usable gaugings are at {} distinct stage(s) (1 mm apart); a curve needs at least 3", nu,
               distinct);
  // Breakpoints flat between the 3rd-lowest and 3rd-highest stage (each segment keeps gaugings to fit it).
  base.kappa_lo = sorted_h[std::min(nu - 1, 2)];
  base.kappa_hi = sorted_h[std::max(0, nu - 3)];

  auto make_problem = [&](int k, const std::vector<int>& idx) {
    Problem P = base;
    P.k = k;
    P.types = ControlTypes(o, k);
    std::vector<double> h, q, u2, uh;
    for (int i : idx) {
      h.push_back(gaugings[i].h_m), q.push_back(gaugings[i].q_m3s);
      u2.push_back(gaugings[i].u_q_m3s * gaugings[i].u_q_m3s), uh.push_back(gaugings[i].u_h_m);
    }
    return Subset(P, h, q, u2, uh);
  };

  // The outlier loop for k controls: returns the used set, the outliers excluded and each gauging's
  // externally studentised residual.
  struct OutlierResult {
    std::vector<int> used;
    std::vector<int> excluded;
    std::vector<double> studentised;  // per gauging index (NaN: not computed)
    Mode mode;
  };
  auto outlier_loop = [&](int k) {
    OutlierResult r;
    r.used = user_used;
    r.studentised.assign(gaugings.size(), kNaN);
    const int max_excl = static_cast<int>(std::floor(o.max_outlier_share * user_used.size()));
    for (;;) {
      const Problem P = make_problem(k, r.used);
      r.mode = FitMode(P);
      if (!r.mode.ok) ThrowProcessing("rating: no fit found for {} control(s) on {} gaugings", k, r.used.size());
      // Externally studentised residuals of the used gaugings (the fit without each one).
      int worst = -1;
      double worst_abs = 0;
      for (size_t j = 0; j < r.used.size(); ++j) {
        std::vector<int> others = r.used;
        others.erase(others.begin() + j);
        const int i = r.used[j];
        double stud = kNaN;
        if (static_cast<int>(others.size()) >= 3 * k + 1) {
          const Problem Q = make_problem(k, others);
          Eigen::VectorXd x0 = r.mode.x;
          Mode m = Irls(Q, x0);
          if (m.ok) {
            const CurveValue v = EvalX(m.x.data(), k, gaugings[i].h_m);
            const double g = Q.Gamma(m.x.data()), su = gaugings[i].u_h_m * v.dq_dh, sr = g * v.q;
            const double var = gaugings[i].u_q_m3s * gaugings[i].u_q_m3s + sr * sr + su * su +
                               PredictionVariance(Q, m, gaugings[i].h_m);
            stud = (gaugings[i].q_m3s - v.q) / std::sqrt(var);
          }
        }
        r.studentised[i] = stud;
        if (std::isfinite(stud) && std::abs(stud) > worst_abs) worst_abs = std::abs(stud), worst = i;
      }
      if (!o.exclude_outliers || worst < 0 || worst_abs <= o.outlier_threshold ||
          static_cast<int>(r.excluded.size()) >= max_excl || static_cast<int>(r.used.size()) - 1 < 3 * k + 1)
        break;
      r.excluded.push_back(worst);
      r.used.erase(std::find(r.used.begin(), r.used.end(), worst));
    }
    // The excluded ones against the final fit (which did not use them: external by construction).
    const Problem P = make_problem(k, r.used);
    for (int i : r.excluded) {
      const CurveValue v = EvalX(r.mode.x.data(), k, gaugings[i].h_m);
      const double g = P.Gamma(r.mode.x.data()), su = gaugings[i].u_h_m * v.dq_dh, sr = g * v.q;
      const double var = gaugings[i].u_q_m3s * gaugings[i].u_q_m3s + sr * sr + su * su +
                         PredictionVariance(P, r.mode, gaugings[i].h_m);
      r.studentised[i] = (gaugings[i].q_m3s - v.q) / std::sqrt(var);
    }
    return r;
  };

  // Number of controls.
  int k = 1;
  if (o.controls == "auto") {
    int k_max = 1;
    for (int c = 2; c <= 3; ++c)
      if (nu >= o.min_gaugings_per_control * c) k_max = c;
    rep.controls_choice = "auto (BIC)";
    if (k_max > 1) {
      // Outliers against the most flexible model, then BIC of each k on the same gaugings.
      const OutlierResult flex = outlier_loop(k_max);
      double best_bic = kInf;
      for (int c = 1; c <= k_max; ++c) {
        const Problem P = make_problem(c, flex.used);
        const Mode m = FitMode(P);
        if (!m.ok) continue;
        ModelChoice mc;
        mc.controls = c;
        mc.parameters = P.dims();
        mc.neg2_log_likelihood = P.Neg2LogLik(m.x.data());
        mc.bic = mc.neg2_log_likelihood + mc.parameters * std::log(static_cast<double>(P.n()));
        rep.candidates.push_back(mc);
        if (mc.bic < best_bic) best_bic = mc.bic, k = c;
      }
    }
  } else {
    k = std::stoi(o.controls);
    rep.controls_choice = "given";
    if (nu < 3 * k + 1)
      ThrowInput("rating: {} control(s) have {} parameters; {} usable gaugings are too few (need at least {})", k,
                 3 * k, nu, 3 * k + 1);
  }
  rep.controls = k;

  OutlierResult fit = outlier_loop(k);
  const Problem P = make_problem(k, fit.used);
  Mode mode = fit.mode;
  Polish(P, &mode);
  // The Laplace covariance at the polished mode (LM information with the variances there).
  {
    Eigen::VectorXd x = mode.x;
    Eigen::MatrixXd info;
    Eigen::VectorXd y = x;
    LevenbergMarquardt(P, &y, Stds(P, x), &info);  // y moves only if LM finds a lower fixed-variance cost
    Eigen::FullPivLU<Eigen::MatrixXd> lu(info);
    if (lu.rank() == 3 * k) mode.cov.topLeftCorner(3 * k, 3 * k) = lu.inverse();
  }
  const Eigen::VectorXd& xm = mode.x;
  rep.gamma_map = P.Gamma(xm.data());

  // Controls at the mode.
  const std::vector<double> offsets = Offsets(xm.data(), k);
  for (int c = 0; c < k; ++c) {
    RatingControl rc;
    rc.type = P.types[c];
    rc.a = std::exp(xm[3 * c + 1]);
    rc.b = xm[3 * c + 2];
    rc.h0_m = offsets[c];
    rc.from_h_m = c == 0 ? xm[0] : xm[3 * c];
    rc.to_h_m = c + 1 < k ? xm[3 * (c + 1)] : kInf;
    rep.control.push_back(rc);
  }

  // Posterior.
  const auto chains = RunMcmc(P, mode, o, &rep.mcmc);
  // Natural parameters per sample: h0_1, a_k, b_k, kappa_k, gamma; then derived h0_k.
  std::vector<std::string> names{"h0_1"};
  for (int c = 0; c < k; ++c) {
    if (c > 0) names.push_back(fmt::format("kappa_{}", c));
    names.push_back(fmt::format("a_{}", c + 1));
    names.push_back(fmt::format("b_{}", c + 1));
  }
  // Map from names to x index (a: exp).
  std::vector<int> xi;
  std::vector<bool> is_log;
  xi.push_back(0), is_log.push_back(false);
  for (int c = 0; c < k; ++c) {
    if (c > 0) xi.push_back(3 * c), is_log.push_back(false);
    xi.push_back(3 * c + 1), is_log.push_back(true);
    xi.push_back(3 * c + 2), is_log.push_back(false);
  }
  if (P.remnant) names.push_back("gamma"), xi.push_back(3 * k), is_log.push_back(false);
  const int np = static_cast<int>(names.size());
  auto natural = [&](const Eigen::VectorXd& x, int j) { return is_log[j] ? std::exp(x[xi[j]]) : x[xi[j]]; };
  std::vector<std::vector<std::vector<double>>> per_chain(np);  // [param][chain][sample]
  for (int j = 0; j < np; ++j) {
    per_chain[j].resize(chains.size());
    for (size_t ch = 0; ch < chains.size(); ++ch)
      for (const auto& x : chains[ch]) per_chain[j][ch].push_back(natural(x, j));
  }
  std::vector<Eigen::VectorXd> all;
  for (const auto& c : chains) all.insert(all.end(), c.begin(), c.end());
  const int ns = static_cast<int>(all.size());
  Eigen::MatrixXd S(ns, np);
  for (int s = 0; s < ns; ++s)
    for (int j = 0; j < np; ++j) S(s, j) = natural(all[s], j);
  const Eigen::RowVectorXd mean = S.colwise().mean();
  const Eigen::MatrixXd centred = S.rowwise() - mean;
  rep.covariance = centred.transpose() * centred / std::max(1, ns - 1);
  rep.correlation = rep.covariance;
  for (int a = 0; a < np; ++a)
    for (int b = 0; b < np; ++b) {
      const double den = std::sqrt(rep.covariance(a, a) * rep.covariance(b, b));
      rep.correlation(a, b) = den > 0 ? rep.covariance(a, b) / den : (a == b ? 1.0 : 0.0);
    }
  rep.parameter_names = names;
  rep.mcmc.max_rhat = 1, rep.mcmc.min_ess = kInf;
  auto summarise = [&](const std::string& name, double map, std::vector<double> v, double rhat, double ess) {
    ParameterSummary ps;
    ps.name = name;
    ps.map = map;
    std::sort(v.begin(), v.end());
    ps.median = QuantileOfSorted(v, 0.5);
    ps.p025 = QuantileOfSorted(v, 0.025);
    ps.p975 = QuantileOfSorted(v, 0.975);
    const double mu = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
    double var = 0;
    for (double x : v) var += (x - mu) * (x - mu);
    ps.std = std::sqrt(var / std::max<size_t>(1, v.size() - 1));
    ps.rhat = rhat;
    ps.ess = ess;
    rep.parameters.push_back(ps);
  };
  for (int j = 0; j < np; ++j) {
    const double rhat = o.mcmc_chains > 1 ? RHat(per_chain[j]) : 1.0;
    const double ess = Ess(per_chain[j]);
    if (std::isfinite(rhat)) rep.mcmc.max_rhat = std::max(rep.mcmc.max_rhat, rhat);
    rep.mcmc.min_ess = std::min(rep.mcmc.min_ess, ess);
    std::vector<double> v(ns);
    for (int s = 0; s < ns; ++s) v[s] = S(s, j);
    summarise(names[j], natural(xm, j), v, rhat, ess);
  }
  for (int c = 1; c < k; ++c) {  // derived offsets: their own R-hat and ESS
    std::vector<std::vector<double>> per(chains.size());
    std::vector<double> v;
    for (size_t ch = 0; ch < chains.size(); ++ch)
      for (const auto& x : chains[ch]) per[ch].push_back(Offsets(x.data(), k)[c]), v.push_back(per[ch].back());
    const double rhat = o.mcmc_chains > 1 ? RHat(per) : 1.0;
    if (std::isfinite(rhat)) rep.mcmc.max_rhat = std::max(rep.mcmc.max_rhat, rhat);
    summarise(fmt::format("h0_{}", c + 1), offsets[c], v, rhat, Ess(per));
  }
  rep.mcmc.converged = rep.mcmc.max_rhat <= o.max_rhat;
  if (!rep.mcmc.converged)
    rep.warnings.push_back(fmt::format("MCMC: R-hat {:.3f} > {:.3f}: the chains disagree (more samples or burn-in)",
                                       rep.mcmc.max_rhat, o.max_rhat));
  for (size_t c = 0; c < rep.mcmc.acceptance_rate.size(); ++c)
    if (rep.mcmc.acceptance_rate[c] < 0.1 || rep.mcmc.acceptance_rate[c] > 0.6)
      rep.warnings.push_back(fmt::format("MCMC: chain {} acceptance rate {:.3f} outside [0.1, 0.6]", c + 1,
                                         rep.mcmc.acceptance_rate[c]));

  // Gauged range and residuals.
  rep.h_min_m = kInf, rep.h_max_m = -kInf;
  for (int i : fit.used)
    rep.h_min_m = std::min(rep.h_min_m, gaugings[i].h_m), rep.h_max_m = std::max(rep.h_max_m, gaugings[i].h_m);
  rep.gaugings_used = static_cast<int>(fit.used.size());
  rep.chi2 = 0;
  for (int i = 0; i < rep.gaugings_total; ++i) {
    GaugingResidual gr;
    gr.gauging = gaugings[i];
    const bool used = std::find(fit.used.begin(), fit.used.end(), i) != fit.used.end();
    const bool excluded = std::find(fit.excluded.begin(), fit.excluded.end(), i) != fit.excluded.end();
    gr.used = used;
    const CurveValue v = EvalX(xm.data(), k, gaugings[i].h_m);
    const double sr = rep.gamma_map * v.q, su = gaugings[i].u_h_m * v.dq_dh;
    gr.q_fit_m3s = v.q;
    gr.residual_m3s = gaugings[i].q_m3s - v.q;
    gr.total_std_m3s = std::sqrt(gaugings[i].u_q_m3s * gaugings[i].u_q_m3s + sr * sr + su * su);
    gr.standardised = gr.residual_m3s / gr.total_std_m3s;
    gr.studentised = fit.studentised[i];
    gr.outlier = std::isfinite(gr.studentised) && std::abs(gr.studentised) > o.outlier_threshold;
    if (!gaugings[i].use) {
      gr.status = "excluded_by_user", gr.outlier = false;
      gr.reason = "use = 0 in the input";
    } else if (excluded) {
      gr.status = "outlier";
      gr.reason = fmt::format("externally studentised residual {:.2f} beyond +-{}: excluded", gr.studentised,
                              o.outlier_threshold);
    } else if (gr.outlier) {
      gr.status = "outlier_kept";
      gr.reason = fmt::format(
          "externally studentised residual {:.2f} beyond +-{}: kept ({})", gr.studentised, o.outlier_threshold,
          o.exclude_outliers ? "max_outlier_share or the gaugings needed reached" : "exclude_outliers off");
    } else {
      gr.status = "used";
    }
    if (used) rep.chi2 += gr.standardised * gr.standardised;
    rep.gaugings.push_back(gr);
  }
  if (!fit.excluded.empty())
    rep.warnings.push_back(fmt::format("{} gauging(s) excluded as outliers (|externally studentised residual| > {})",
                                       fit.excluded.size(), o.outlier_threshold));
  for (const auto& g : rep.gaugings)
    if (g.status == "outlier_kept")
      rep.warnings.push_back(fmt::format("gauging {} (h = {} m) is an outlier ({:.2f}) but kept (exclude_outliers "
                                         "off, or max_outlier_share reached)",
                                         g.gauging.source.empty() ? g.gauging.time : g.gauging.source, g.gauging.h_m,
                                         g.studentised));

  // Curve and band.
  const double range = rep.h_max_m - rep.h_min_m;
  const double lo = std::max(xm[0], rep.h_min_m - o.grid_extension * range);
  const double hi = rep.h_max_m + o.grid_extension * range;
  std::vector<int> pick;
  const int nb = std::min(o.band_samples, ns);
  for (int s = 0; s < nb; ++s) pick.push_back(static_cast<int>((static_cast<int64_t>(s) * ns) / nb));
  std::mt19937_64 rng(o.seed * 31337ull + 5ull);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<double> qs(nb), qt(nb);
  for (int g = 0; g < o.grid_points; ++g) {
    CurvePoint cp;
    cp.h_m = lo + (hi - lo) * g / (o.grid_points - 1);
    cp.q_m3s = EvalX(xm.data(), k, cp.h_m).q;
    for (int s = 0; s < nb; ++s) {
      const Eigen::VectorXd& x = all[pick[s]];
      const double q = EvalX(x.data(), k, cp.h_m).q;
      qs[s] = q;
      qt[s] = q + P.Gamma(x.data()) * q * n01(rng);
    }
    std::sort(qs.begin(), qs.end());
    std::sort(qt.begin(), qt.end());
    cp.q_median_m3s = QuantileOfSorted(qs, 0.5);
    cp.p025_m3s = QuantileOfSorted(qs, 0.025);
    cp.p975_m3s = QuantileOfSorted(qs, 0.975);
    cp.total_p025_m3s = QuantileOfSorted(qt, 0.025);
    cp.total_p975_m3s = QuantileOfSorted(qt, 0.975);
    cp.extrapolated = cp.h_m < rep.h_min_m || cp.h_m > rep.h_max_m;
    rep.curve.push_back(cp);
  }
  if (rep.gaugings_used < 3 * k + 3)
    rep.warnings.push_back(fmt::format("{} gaugings for {} parameters: the curve is poorly constrained",
                                       rep.gaugings_used, P.dims()));
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace rivermetry::discharge
