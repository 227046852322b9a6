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

namespace rivermetry::discharge {

const char* ControlTypeName(ControlType t) {
  switch (t) {
    case ControlType::kSection: return "section";
    case ControlType::kChannel: return "channel";
    case ControlType::kOverbank: return "overbank";
  }
  return "?";
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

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
std::vector<double> Offsets(const double* x, int k) {
  std::vector<double> h0s{x[0]};
  double h0 = x[0], a = std::exp(x[1]), b = x[2];
  for (int c = 1; c < k; ++c) {
    const double kappa = x[3 * c];
    const double q_at = a * std::pow(kappa - h0, b);
    a = std::exp(x[3 * c + 1]);
    b = x[3 * c + 2];
    h0 = kappa - std::pow(q_at / a, 1.0 / b);
    h0s.push_back(h0);
  }
  return h0s;
}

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

// Weighted residuals (data / s_i, then Gaussian priors) for fixed variances.
Eigen::VectorXd Residuals(const Problem& P, const Eigen::VectorXd& x, const std::vector<double>& s) {
  const int np = (P.h0_prior ? 1 : 0) + static_cast<int>(std::count_if(P.types.begin(), P.types.end(), [](ControlType t) {
                   return t != ControlType::kSection;
                 }));
  Eigen::VectorXd r(P.n() + np);
  for (int i = 0; i < P.n(); ++i) r[i] = (P.q[i] - EvalX(x.data(), P.k, P.h[i]).q) / s[i];
  int j = P.n();
  if (P.h0_prior) r[j++] = (x[0] - P.h0_mean) / P.h0_std;
  for (int c = 0; c < P.k; ++c)
    if (P.types[c] != ControlType::kSection) r[j++] = (x[3 * c + 2] - P.bch_mean) / P.bch_std;
  return r;
}

// Levenberg-Marquardt over the first 3k entries of x (gamma fixed), variances fixed. Returns the cost and
// the information matrix J^T J at the solution.
double LevenbergMarquardt(const Problem& P, Eigen::VectorXd* x, const std::vector<double>& s, Eigen::MatrixXd* info) {
  const int d = 3 * P.k;
  auto cost = [&](const Eigen::VectorXd& y) { return Residuals(P, y, s).squaredNorm(); };
  auto jacobian = [&](const Eigen::VectorXd& y, const Eigen::VectorXd& r0) {
    Eigen::MatrixXd J(r0.size(), d);
    for (int j = 0; j < d; ++j) {
      const double step = 1e-6 * std::max(1.0, std::abs(y[j]));
      Eigen::VectorXd yp = y, ym = y;
      yp[j] += step;
      ym[j] -= step;
      const bool vp = P.Valid(yp.data()), vm = P.Valid(ym.data());
      if (vp && vm) J.col(j) = (Residuals(P, yp, s) - Residuals(P, ym, s)) / (2 * step);
      else if (vp) J.col(j) = (Residuals(P, yp, s) - r0) / step;
      else if (vm) J.col(j) = (r0 - Residuals(P, ym, s)) / step;
      else J.col(j).setZero();
    }
    return J;
  };
  Eigen::VectorXd r = Residuals(P, *x, s);
  double f = r.squaredNorm();
  double lambda = 1e-3;
  Eigen::MatrixXd J = jacobian(*x, r);
  for (int it = 0; it < 200 && lambda < 1e14; ++it) {
    const Eigen::MatrixXd A = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * r;
    const double dmax = std::max(1e-30, A.diagonal().maxCoeff());
    Eigen::MatrixXd D = A;
    for (int j = 0; j < d; ++j) D(j, j) += lambda * (A(j, j) + 1e-9 * dmax);
    const Eigen::VectorXd delta = D.ldlt().solve(-g);
    Eigen::VectorXd y = *x;
    y.head(d) += delta;
    if (delta.allFinite() && P.Valid(y.data())) {
      const double fy = cost(y);
      if (fy < f) {
        const bool small = f - fy < 1e-12 * (1 + f);
        *x = y;
        f = fy;
        r = Residuals(P, *x, s);
        J = jacobian(*x, r);
        lambda = std::max(1e-12, lambda / 3);
        if (small) break;
        continue;
      }
    }
    lambda *= 4;
  }
  if (info) *info = J.transpose() * J;
  return f;
}

std::vector<double> Stds(const Problem& P, const Eigen::VectorXd& x) {
  std::vector<double> s(P.n());
  const double g = P.Gamma(x.data());
  for (int i = 0; i < P.n(); ++i) s[i] = std::sqrt(P.Var(i, EvalX(x.data(), P.k, P.h[i]), g));
  return s;
}

// The remnant error's maximum-likelihood gamma for the curve of x (golden section on [0, gamma_hi]).
double BestGamma(const Problem& P, Eigen::VectorXd x) {
  auto nll = [&](double g) {
    x[3 * P.k] = g;
    return P.Neg2LogLik(x.data());
  };
  double lo = 0, hi = P.gamma_hi;
  const double r = 0.5 * (std::sqrt(5.0) - 1);
  double c = hi - r * (hi - lo), d = lo + r * (hi - lo), fc = nll(c), fd = nll(d);
  for (int it = 0; it < 80; ++it) {
    if (fc < fd) {
      hi = d, d = c, fd = fc, c = hi - r * (hi - lo), fc = nll(c);
    } else {
      lo = c, c = d, fc = fd, d = lo + r * (hi - lo), fd = nll(d);
    }
  }
  const double g = 0.5 * (lo + hi);
  return nll(0) <= nll(g) ? 0.0 : g;
}

struct Mode {
  Eigen::VectorXd x;            // sampling form, gamma last when remnant
  Eigen::MatrixXd cov;          // Laplace covariance of x (gamma: a guessed variance)
  double log_post = -kInf;
  bool ok = false;
};

// Iteratively reweighted LM from x0: variances and gamma re-evaluated between solves.
Mode Irls(const Problem& P, Eigen::VectorXd x) {
  Mode m;
  if (!P.Valid(x.data())) return m;
  Eigen::MatrixXd info;
  for (int it = 0; it < 15; ++it) {
    const Eigen::VectorXd before = x;
    LevenbergMarquardt(P, &x, Stds(P, x), &info);
    if (P.remnant) x[3 * P.k] = BestGamma(P, x);
    const double change = (x - before).cwiseAbs().maxCoeff();
    if (!P.remnant && it >= 1 && change < 1e-10) break;
    if (change < 1e-9) break;
    bool has_uh = false;
    for (double u : P.uh) has_uh |= u > 0;
    if (!P.remnant && !has_uh) break;  // fixed variances: one solve is the optimum
  }
  const int d = P.dims();
  m.x = x;
  m.cov = Eigen::MatrixXd::Zero(d, d);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(info);
  if (lu.rank() == 3 * P.k) m.cov.topLeftCorner(3 * P.k, 3 * P.k) = lu.inverse();
  else m.cov.topLeftCorner(3 * P.k, 3 * P.k) = (info + 1e-6 * Eigen::MatrixXd::Identity(3 * P.k, 3 * P.k)).inverse();
  if (P.remnant) {
    const double g = x[3 * P.k];
    m.cov(d - 1, d - 1) = std::pow(std::max(0.3 * g, 0.005), 2);
  }
  m.log_post = P.LogPostNatural(x.data());
  m.ok = std::isfinite(m.log_post);
  return m;
}

// Nelder-Mead on the exact log posterior (natural parameters) in coordinates whitened by the Laplace covariance.
void Polish(const Problem& P, Mode* m) {
  const int d = P.dims();
  Eigen::LLT<Eigen::MatrixXd> llt(m->cov + 1e-14 * Eigen::MatrixXd::Identity(d, d));
  if (llt.info() != Eigen::Success) return;
  const Eigen::MatrixXd L = llt.matrixL();
  const Eigen::VectorXd x0 = m->x;
  auto f = [&](const Eigen::VectorXd& z) {
    const Eigen::VectorXd x = x0 + L * z;
    const double v = P.LogPostNatural(x.data());
    return std::isfinite(v) ? -v : kInf;
  };
  std::vector<Eigen::VectorXd> simplex(d + 1, Eigen::VectorXd::Zero(d));
  for (int j = 0; j < d; ++j) simplex[j + 1][j] = 0.3;
  std::vector<double> fv(d + 1);
  for (int j = 0; j <= d; ++j) fv[j] = f(simplex[j]);
  for (int it = 0; it < 300 * d; ++it) {
    std::vector<int> idx(d + 1);
    std::iota(idx.begin(), idx.end(), 0);
    std::sort(idx.begin(), idx.end(), [&](int a, int b) { return fv[a] < fv[b]; });
    std::vector<Eigen::VectorXd> s2;
    std::vector<double> f2;
    for (int i : idx) s2.push_back(simplex[i]), f2.push_back(fv[i]);
    simplex = s2, fv = f2;
    if (std::isfinite(fv[d]) && fv[d] - fv[0] < 1e-11 * (1 + std::abs(fv[0]))) break;
    Eigen::VectorXd c = Eigen::VectorXd::Zero(d);
    for (int j = 0; j < d; ++j) c += simplex[j] / d;
    const Eigen::VectorXd xr = c + (c - simplex[d]);
    const double fr = f(xr);
    if (fr < fv[0]) {
      const Eigen::VectorXd xe = c + 2 * (c - simplex[d]);
      const double fe = f(xe);
      if (fe < fr) simplex[d] = xe, fv[d] = fe;
      else simplex[d] = xr, fv[d] = fr;
    } else if (fr < fv[d - 1]) {
      simplex[d] = xr, fv[d] = fr;
    } else {
      const Eigen::VectorXd xc = c + 0.5 * (simplex[d] - c);
      const double fc = f(xc);
      if (fc < fv[d]) {
        simplex[d] = xc, fv[d] = fc;
      } else {
        for (int j = 1; j <= d; ++j) simplex[j] = simplex[0] + 0.5 * (simplex[j] - simplex[0]), fv[j] = f(simplex[j]);
      }
    }
  }
  const int best = static_cast<int>(std::min_element(fv.begin(), fv.end()) - fv.begin());
  if (-fv[best] > m->log_post) {
    m->x = x0 + L * simplex[best];
    m->log_post = -fv[best];
  }
}

// Starting points for k controls: the 1-control log-log fits, then identical segments at several breakpoints.
std::vector<Eigen::VectorXd> Starts(const Problem& P, const Eigen::VectorXd* one_control) {
  std::vector<Eigen::VectorXd> out;
  const int d = P.dims();
  const double h_min = P.h_max_bound;
  double h_hi = *std::max_element(P.h.begin(), P.h.end());
  const double range = std::max(1e-3, h_hi - h_min);
  if (P.k == 1 || !one_control) {
    std::vector<double> h0s;
    if (P.h0_prior) {
      for (double f : {0.0, -1.0, 1.0, -2.0}) h0s.push_back(std::min(P.h0_mean + f * P.h0_std, h_min - 1e-3 * range));
    }
    for (double f : {0.003, 0.02, 0.1, 0.3, 0.7, 1.5, 3.0})
      if (P.h0_prior || f * range < P.h0_depth) h0s.push_back(h_min - f * range);
    if (h0s.empty()) h0s.push_back(h_min - 0.5 * P.h0_depth);
    for (double h0 : h0s) {
      // Weighted log-log line ln Q = c + b ln(h - h0), weights (Q/u)^2.
      double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
      for (int i = 0; i < P.n(); ++i) {
        const double w = P.q[i] * P.q[i] / P.u2[i], lx = std::log(P.h[i] - h0), ly = std::log(P.q[i]);
        sw += w, sx += w * lx, sy += w * ly, sxx += w * lx * lx, sxy += w * lx * ly;
      }
      const double den = sw * sxx - sx * sx;
      double b = std::abs(den) > 1e-300 ? (sw * sxy - sx * sy) / den : 1.67;
      b = std::clamp(std::isfinite(b) ? b : 1.67, P.b_lo + 1e-6, P.b_hi - 1e-6);
      const double c = (sy - b * sx) / sw;
      Eigen::VectorXd x = Eigen::VectorXd::Zero(d);
      x[0] = h0, x[1] = c, x[2] = b;
      if (P.k > 1) {  // no 1-control fit given: identical segments
        for (int j = 1; j < P.k; ++j) {
          x[3 * j] = P.kappa_lo + (P.kappa_hi - P.kappa_lo) * j / P.k;
          x[3 * j + 1] = c, x[3 * j + 2] = b;
        }
      }
      if (P.remnant) x[d - 1] = 0.02;
      out.push_back(x);
    }
    return out;
  }
  std::vector<std::vector<double>> fractions;
  if (P.k == 2) fractions = {{0.15}, {0.35}, {0.5}, {0.65}, {0.85}};
  else fractions = {{0.2, 0.5}, {0.25, 0.75}, {0.4, 0.8}, {0.2, 0.8}, {0.5, 0.85}, {0.15, 0.45}};
  for (const auto& fr : fractions)
    for (double db : {0.0, -0.4, 0.4}) {
      Eigen::VectorXd x = Eigen::VectorXd::Zero(d);
      x.head(3) = one_control->head(3);
      for (int j = 1; j < P.k; ++j) {
        x[3 * j] = P.kappa_lo + fr[j - 1] * (P.kappa_hi - P.kappa_lo);
        x[3 * j + 1] = (*one_control)[1];
        x[3 * j + 2] = std::clamp((*one_control)[2] + db * j, P.b_lo + 1e-6, P.b_hi - 1e-6);
      }
      // Continuity with another exponent: ln a_k so that the segment passes through the previous one at kappa.
      for (int j = 1; j < P.k; ++j) {
        const double kappa = x[3 * j];
        const CurveValue v = EvalX(x.data(), j, kappa);
        // h0_k equal to the previous control's: a_k = Q(kappa) / (kappa - h0_prev)^b_k
        const double h0prev = Offsets(x.data(), j).back();
        if (v.q > 0) x[3 * j + 1] = std::log(v.q) - x[3 * j + 2] * std::log(kappa - h0prev);
      }
      if (P.remnant) x[d - 1] = 0.02;
      if (P.Valid(x.data())) out.push_back(x);
    }
  return out;
}

Mode FitFromStarts(const Problem& P, const std::vector<Eigen::VectorXd>& starts) {
  Mode best;
  for (const auto& x0 : starts) {
    Mode m = Irls(P, x0);
    if (m.ok && m.log_post > best.log_post) best = m;
  }
  return best;
}

// The mode for k controls from scratch (1-control fit first for k > 1).
Mode FitMode(const Problem& P) {
  if (P.k == 1) return FitFromStarts(P, Starts(P, nullptr));
  Problem P1 = P;
  P1.k = 1;
  P1.types = {P.types.front()};
  const Mode m1 = FitFromStarts(P1, Starts(P1, nullptr));
  std::vector<Eigen::VectorXd> starts;
  if (m1.ok) starts = Starts(P, &m1.x);
  for (const auto& s : Starts(P, nullptr)) starts.push_back(s);
  return FitFromStarts(P, starts);
}

// Variance of the curve at h from the Laplace covariance (numeric gradient over the curve parameters).
double PredictionVariance(const Problem& P, const Mode& m, double h) {
  const int d = 3 * P.k;
  Eigen::VectorXd g(d);
  for (int j = 0; j < d; ++j) {
    const double step = 1e-6 * std::max(1.0, std::abs(m.x[j]));
    Eigen::VectorXd a = m.x, b = m.x;
    a[j] += step, b[j] -= step;
    g[j] = (EvalX(a.data(), P.k, h).q - EvalX(b.data(), P.k, h).q) / (2 * step);
  }
  return std::max(0.0, g.dot(m.cov.topLeftCorner(d, d) * g));
}

Problem Subset(const Problem& base, const std::vector<double>& h, const std::vector<double>& q,
               const std::vector<double>& u2, const std::vector<double>& uh) {
  Problem P = base;
  P.h = h, P.q = q, P.u2 = u2, P.uh = uh;
  P.h_max_bound = *std::min_element(h.begin(), h.end());
  return P;
}

double RHat(const std::vector<std::vector<double>>& chains) {
  // Split R-hat: each chain cut in halves.
  std::vector<std::vector<double>> parts;
  for (const auto& c : chains) {
    const size_t n = c.size() / 2;
    parts.emplace_back(c.begin(), c.begin() + n);
    parts.emplace_back(c.begin() + n, c.begin() + 2 * n);
  }
  const double m = parts.size(), n = parts.front().size();
  if (n < 2) return kNaN;
  std::vector<double> means, vars;
  for (const auto& p : parts) {
    const double mu = std::accumulate(p.begin(), p.end(), 0.0) / n;
    double v = 0;
    for (double x : p) v += (x - mu) * (x - mu);
    means.push_back(mu), vars.push_back(v / (n - 1));
  }
  const double mu = std::accumulate(means.begin(), means.end(), 0.0) / m;
  double B = 0;
  for (double x : means) B += (x - mu) * (x - mu);
  B *= n / (m - 1);
  const double W = std::accumulate(vars.begin(), vars.end(), 0.0) / m;
  if (W <= 0) return 1.0;
  return std::sqrt(((n - 1) / n * W + B / n) / W);
}

// Effective sample size: per chain, Geyer's initial positive sequence on the autocorrelation of the chain thinned
// to at most 5,000 values (bounded cost): n / max(step, tau) ~ the ESS when the autocorrelation time tau exceeds
// the thinning step, a lower bound otherwise; summed over the chains.
double Ess(const std::vector<std::vector<double>>& chains) {
  double total = 0;
  for (const auto& full : chains) {
    const size_t step = std::max<size_t>(1, (full.size() + 4999) / 5000);
    std::vector<double> c;
    for (size_t i = 0; i < full.size(); i += step) c.push_back(full[i]);
    const int n = static_cast<int>(c.size());
    const double mu = std::accumulate(c.begin(), c.end(), 0.0) / n;
    double v0 = 0;
    for (double x : c) v0 += (x - mu) * (x - mu);
    if (v0 <= 0) {
      total += full.size();
      continue;
    }
    auto rho = [&](int t) {
      double s = 0;
      for (int i = 0; i + t < n; ++i) s += (c[i] - mu) * (c[i + t] - mu);
      return s / v0;
    };
    double sum = 0;
    for (int t = 1; t + 1 < n; t += 2) {
      const double pair = rho(t) + rho(t + 1);
      if (pair <= 0) break;
      sum += pair;
    }
    total += n / std::max(1.0, 1 + 2 * sum);
  }
  return total;
}

// The breakpoint move along the ridge of the posterior: kappa_j changes by delta while every later offset h0_k
// (k > j) is held, the coefficients ln a_k re-derived from continuity. In (kappa, h0) coordinates this is a
// translation; in the sampled (kappa, ln a) coordinates its Jacobian is (kappa_j - h0_{j+1}) / (kappa_j' - h0_{j+1}).
// Returns false when the move leaves the support. Reversible: the move by -delta comes back.
bool RidgeMove(const Problem& P, const Eigen::VectorXd& x, int j, double delta, Eigen::VectorXd* y, double* log_jac) {
  const std::vector<double> h0s = Offsets(x.data(), P.k);
  *y = x;
  const double kappa = x[3 * j], kappa2 = kappa + delta;
  const double h0_next = h0s[j];
  if (!(kappa2 > h0_next)) return false;
  (*y)[3 * j] = kappa2;
  for (int c = j; c < P.k; ++c) {
    const double kc = (*y)[3 * c];
    const double q_at = EvalX(y->data(), c, kc).q;  // the first c controls at their last breakpoint
    if (!(q_at > 0) || !(kc > h0s[c])) return false;
    (*y)[3 * c + 1] = std::log(q_at) - (*y)[3 * c + 2] * std::log(kc - h0s[c]);
  }
  *log_jac = std::log(kappa - h0_next) - std::log(kappa2 - h0_next);
  return true;
}

// Adaptive Metropolis chains from dispersed starts around the mode. Returns the kept samples per chain.
std::vector<std::vector<Eigen::VectorXd>> RunMcmc(const Problem& P, const Mode& mode, const RatingOptions& o,
                                                  McmcDiagnostics* diag) {
  const int d = P.dims();
  const double sd = 2.38 * 2.38 / d;
  Eigen::MatrixXd c0 = mode.cov;
  for (int j = 0; j < d; ++j) c0(j, j) = std::max(c0(j, j), 1e-14);
  std::vector<std::vector<Eigen::VectorXd>> kept(o.mcmc_chains);
  diag->chains = o.mcmc_chains;
  diag->samples_per_chain = o.mcmc_samples;
  diag->burn_in = o.mcmc_burn_in;
  for (int ch = 0; ch < o.mcmc_chains; ++ch) {
    std::mt19937_64 rng(o.seed * 1000003ull + static_cast<uint64_t>(ch) * 7919ull + 17ull);
    std::normal_distribution<double> n01(0.0, 1.0);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    Eigen::LLT<Eigen::MatrixXd> llt0(c0);
    Eigen::MatrixXd L0 = llt0.info() == Eigen::Success ? Eigen::MatrixXd(llt0.matrixL())
                                                         : Eigen::MatrixXd(c0.diagonal().cwiseSqrt().asDiagonal());
    // Dispersed start: the mode plus a draw of the Laplace approximation (chain 0 starts at the mode).
    Eigen::VectorXd x = mode.x;
    for (int tries = 0; ch > 0 && tries < 50; ++tries) {
      Eigen::VectorXd z(d);
      for (int j = 0; j < d; ++j) z[j] = n01(rng);
      const Eigen::VectorXd y = mode.x + L0 * z * (tries < 25 ? 1.0 : 0.3);
      if (std::isfinite(P.LogTarget(y.data()))) {
        x = y;
        break;
      }
    }
    double lp = P.LogTarget(x.data());
    Eigen::MatrixXd L = L0 * std::sqrt(sd);
    double scale = 1.0;
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(d);
    Eigen::MatrixXd m2 = Eigen::MatrixXd::Zero(d, d);
    int count = 0, accepted = 0, window_acc = 0;
    const int total = o.mcmc_burn_in + o.mcmc_samples;
    kept[ch].reserve(o.mcmc_samples);
    // Ridge moves of the breakpoints (k > 1): step per breakpoint, adapted during burn-in.
    std::vector<double> ridge_step(P.k, 0.0);
    std::vector<int> ridge_tries(P.k, 0), ridge_acc(P.k, 0);
    for (int j = 1; j < P.k; ++j) ridge_step[j] = std::max(1e-4, 0.5 * std::sqrt(c0(3 * j, 3 * j)));
    for (int it = 0; it < total; ++it) {
      if (P.k > 1 && it % 2 == 1) {
        const int j = 1 + static_cast<int>(u01(rng) * (P.k - 1)) % (P.k - 1);
        Eigen::VectorXd y;
        double log_jac = 0;
        bool acc = false;
        if (RidgeMove(P, x, j, ridge_step[j] * n01(rng), &y, &log_jac)) {
          const double ly = P.LogTarget(y.data());
          acc = std::isfinite(ly) && std::log(u01(rng)) < ly - lp + log_jac;
          if (acc) x = y, lp = ly;
        }
        if (it < o.mcmc_burn_in) {
          ++ridge_tries[j], ridge_acc[j] += acc;
          if (ridge_tries[j] == 100) {
            if (ridge_acc[j] < 15) ridge_step[j] *= 0.7;
            else if (ridge_acc[j] > 40) ridge_step[j] *= 1.4;
            ridge_tries[j] = ridge_acc[j] = 0;
          }
        }
      }
      Eigen::VectorXd z(d);
      for (int j = 0; j < d; ++j) z[j] = n01(rng);
      const Eigen::VectorXd y = x + scale * (L * z);
      const double ly = P.LogTarget(y.data());
      const bool acc = std::isfinite(ly) && std::log(u01(rng)) < ly - lp;
      if (acc) x = y, lp = ly;
      if (it < o.mcmc_burn_in) {
        window_acc += acc;
        // Welford's running covariance of the chain (burn-in only).
        ++count;
        const Eigen::VectorXd delta = x - mean;
        mean += delta / count;
        m2 += delta * (x - mean).transpose();
        if ((it + 1) % 100 == 0) {
          const double rate = window_acc / 100.0;
          window_acc = 0;
          if (rate < 0.15) scale *= 0.8;
          else if (rate > 0.40) scale *= 1.25;
          if (count > 500 && (it + 1) % 500 == 0) {
            Eigen::MatrixXd cov = m2 / (count - 1);
            for (int j = 0; j < d; ++j) cov(j, j) += 1e-6 * c0(j, j);
            Eigen::LLT<Eigen::MatrixXd> llt(cov * sd);
            if (llt.info() == Eigen::Success) L = llt.matrixL();
          }
        }
      } else {
        accepted += acc;
        kept[ch].push_back(x);
      }
    }
    diag->acceptance_rate.push_back(o.mcmc_samples > 0 ? static_cast<double>(accepted) / o.mcmc_samples : 0.0);
  }
  return kept;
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
  for (int i : fit.used) rep.h_min_m = std::min(rep.h_min_m, gaugings[i].h_m), rep.h_max_m = std::max(rep.h_max_m, gaugings[i].h_m);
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
    if (!gaugings[i].use) gr.status = "excluded_by_user", gr.outlier = false;
    else if (excluded) gr.status = "outlier";
    else if (gr.outlier) gr.status = "outlier_kept";
    else gr.status = "used";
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
