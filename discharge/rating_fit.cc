// The mode of the rating-curve posterior (rating_curve.h, "Fit" (1)): iteratively reweighted Levenberg-Marquardt from
// log-log starts, then a Nelder-Mead polish of the exact log posterior.
#include <algorithm>
#include <cmath>
#include <numeric>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "discharge/rating_internal.h"

namespace rivermetry::discharge::rating_internal {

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


// Weighted residuals (data / s_i, then Gaussian priors) for fixed variances.
Eigen::VectorXd Residuals(const Problem& P, const Eigen::VectorXd& x, const std::vector<double>& s) {
  const int np =
      (P.h0_prior ? 1 : 0) + static_cast<int>(std::count_if(P.types.begin(), P.types.end(),
                                                            [](ControlType t) { return t != ControlType::kSection; }));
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


}  // namespace rivermetry::discharge::rating_internal
