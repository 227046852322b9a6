// The posterior of the rating curve (rating_curve.h, "Fit" (3)): adaptive Metropolis with breakpoint ridge moves,
// split R-hat and effective sample sizes.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include <Eigen/Cholesky>

#include "discharge/rating_internal.h"

namespace rivermetry::discharge::rating_internal {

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


}  // namespace rivermetry::discharge::rating_internal
