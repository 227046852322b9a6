// Internals of the rating-curve fit shared by rating_curve.cc (the fit's steps and the report), rating_fit.cc (the
// mode: Levenberg-Marquardt, Nelder-Mead, starts) and rating_mcmc.cc (the posterior). Not part of the API.
#pragma once

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "discharge/rating_curve.h"

namespace rivermetry::discharge::rating_internal {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kInf = std::numeric_limits<double>::infinity();

// The curve and its slope for parameters in the sampling form x = (h0_1, ln a_1, b_1, kappa_1, ln a_2, b_2, ...).
struct CurveValue {
  double q = 0, dq_dh = 0;
};
inline CurveValue EvalX(const double* x, int k, double h) {
  double h0 = x[0], a = std::exp(x[1]), b = x[2];
  if (h <= h0) return {};
  for (int c = 1; c < k; ++c) {
    const double kappa = x[3 * c];
    if (h <= kappa) break;
    const double q_at = a * std::pow(kappa - h0, b);
    a = std::exp(x[3 * c + 1]);
    b = x[3 * c + 2];
    h0 = kappa - std::pow(q_at / a, 1.0 / b);
  }
  const double d = h - h0;
  const double q = a * std::pow(d, b);
  return {q, b * q / d};
}


// Offsets h0_k of every control for x (the first is x[0]).
std::vector<double> Offsets(const double* x, int k);

// Everything one fit needs: the used gaugings, the priors and bounds.
struct Problem {
  int k = 1;
  bool remnant = false;
  std::vector<double> h, q, u2, uh;  // used gaugings
  std::vector<ControlType> types;
  double h_max_bound = 0;           // h0_1 < this (lowest used stage)
  double h0_depth = kInf;           // without an h0 prior: h0_1 >= h_max_bound - h0_depth
  double kappa_lo = 0, kappa_hi = 0;  // breakpoint support
  double b_lo = 0.5, b_hi = 5;
  double gamma_hi = 0.5;
  bool h0_prior = false;
  double h0_mean = 0, h0_std = 1;
  double bch_mean = 1.67, bch_std = 0.2;

  int dims() const { return 3 * k + (remnant ? 1 : 0); }
  int n() const { return static_cast<int>(h.size()); }

  bool Valid(const double* x) const {
    if (!(x[0] < h_max_bound) || (!h0_prior && !(x[0] >= h_max_bound - h0_depth))) return false;
    for (int c = 0; c < k; ++c) {
      const double b = x[3 * c + 2];
      if (!(b >= b_lo && b <= b_hi) || !std::isfinite(x[3 * c + 1])) return false;
      if (c > 0) {
        const double kappa = x[3 * c];
        const double prev = c == 1 ? x[0] : x[3 * (c - 1)];
        if (!(kappa > prev && kappa >= kappa_lo && kappa <= kappa_hi)) return false;
      }
    }
    if (remnant && !(x[3 * k] >= 0 && x[3 * k] <= gamma_hi)) return false;
    return true;
  }
  double Gamma(const double* x) const { return remnant ? x[3 * k] : 0.0; }
  double Var(int i, const CurveValue& v, double gamma) const {
    const double s = gamma * v.q, t = v.dq_dh * uh[i];
    return u2[i] + s * s + t * t;
  }
  // Log prior in the natural parameters (a flat: no term), up to a constant.
  double LogPrior(const double* x) const {
    double lp = 0;
    if (h0_prior) lp -= 0.5 * std::pow((x[0] - h0_mean) / h0_std, 2);
    for (int c = 0; c < k; ++c)
      if (types[c] != ControlType::kSection) lp -= 0.5 * std::pow((x[3 * c + 2] - bch_mean) / bch_std, 2);
    return lp;
  }
  // -2 ln L (without n ln 2 pi).
  double Neg2LogLik(const double* x) const {
    const double g = Gamma(x);
    double s = 0;
    for (int i = 0; i < n(); ++i) {
      const CurveValue v = EvalX(x, k, h[i]);
      const double var = Var(i, v, g), e = q[i] - v.q;
      s += e * e / var + std::log(var);
    }
    return s;
  }
  // Log posterior density over the natural parameters (h0_1, a, b, kappa, gamma), evaluated at x.
  double LogPostNatural(const double* x) const {
    if (!Valid(x)) return -kInf;
    const double v = -0.5 * Neg2LogLik(x) + LogPrior(x);
    return std::isfinite(v) ? v : -kInf;
  }
  // The sampling density over x (ln a): + sum ln a_k, the Jacobian that keeps the prior flat in a.
  double LogTarget(const double* x) const {
    double v = LogPostNatural(x);
    if (!std::isfinite(v)) return v;
    for (int c = 0; c < k; ++c) v += x[3 * c + 1];
    return v;
  }
};


struct Mode {
  Eigen::VectorXd x;            // sampling form, gamma last when remnant
  Eigen::MatrixXd cov;          // Laplace covariance of x (gamma: a guessed variance)
  double log_post = -kInf;
  bool ok = false;
};


// Variances of the gaugings for the curve and gamma of x (standard deviations).
std::vector<double> Stds(const Problem& P, const Eigen::VectorXd& x);
// Levenberg-Marquardt over the curve parameters of x with the standard deviations s fixed; returns the cost and
// the information matrix J^T J at the solution.
double LevenbergMarquardt(const Problem& P, Eigen::VectorXd* x, const std::vector<double>& s, Eigen::MatrixXd* info);
// Iteratively reweighted LM from x (variances and gamma re-evaluated between solves), with its Laplace covariance.
Mode Irls(const Problem& P, Eigen::VectorXd x);
// Nelder-Mead polish of the exact log posterior in coordinates whitened by the Laplace covariance.
void Polish(const Problem& P, Mode* m);
// The mode for P.k controls from several starts (the 1-control fit first for k > 1).
Mode FitMode(const Problem& P);
// Variance of the curve at h from the Laplace covariance.
double PredictionVariance(const Problem& P, const Mode& m, double h);
// `base` with other gaugings.
Problem Subset(const Problem& base, const std::vector<double>& h, const std::vector<double>& q,
               const std::vector<double>& u2, const std::vector<double>& uh);

// Split Gelman-Rubin R-hat of one parameter over the chains; effective sample size summed over the chains.
double RHat(const std::vector<std::vector<double>>& chains);
double Ess(const std::vector<std::vector<double>>& chains);
// Adaptive Metropolis chains from dispersed starts around the mode: the kept samples per chain.
std::vector<std::vector<Eigen::VectorXd>> RunMcmc(const Problem& P, const Mode& mode, const RatingOptions& o,
                                                  McmcDiagnostics* diag);

}  // namespace rivermetry::discharge::rating_internal
