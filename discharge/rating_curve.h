// The stage-discharge rating curve of a gauging station: a segmented power law fitted to gaugings (h, Q, u(Q)),
// Bayesian as BaRatin does (Le Coz, Renard, Bonnifait, Branger & Le Boursicaud 2014, "Combining hydraulic
// knowledge and uncertain gaugings in the estimation of hydrometric rating curves: a Bayesian approach",
// J. Hydrol. 509:573-587).
//
// Model. K = 1..3 controls (section, channel, overbank) taking over from each other at breakpoints
// kappa_1 < kappa_2 (stages, m):
//
//   Q(h) = 0                                  h <= h0_1
//   Q(h) = a_k (h - h0_k)^b_k                 kappa_{k-1} < h <= kappa_k   (kappa_0 = h0_1, kappa_K = +inf)
//
// Q is continuous at each breakpoint, so the offset of every control after the first follows from the others
// (BaRatin's continuity equation):  h0_k = kappa_{k-1} - (Q_{k-1}(kappa_{k-1}) / a_k)^(1/b_k).
// Free parameters: h0_1, (a_k, b_k) per control, the K-1 breakpoints, and optionally the remnant (structural)
// error gamma: 3K (+1).
//
// Likelihood. Gauging i: Q_i ~ N(Q(h_i), s_i^2) with s_i^2 = u(Q_i)^2 + (gamma Q(h_i))^2 + (Q'(h_i) u(h_i))^2:
// its discharge uncertainty, the remnant error (proportional to Q, estimated) and the stage uncertainty
// propagated through the curve (effective variance). Without remnant error and u(h), the log-likelihood is
// -chi^2/2 of the u(Q)-weighted least squares, so with flat priors the posterior mode is the weighted
// least-squares fit.
//
// Priors (defaults documented in RatingOptions and docs/discharge.md): h0_1 ~ N(lowest bed of the section
// profile, h0_prior_std_m) when a profile is given, else flat up to max_h0_depth_m below the lowest gauged stage;
// b_k of a channel
// or overbank control ~ N(1.67, 0.2) (Manning, wide rectangular channel), of a section control flat in
// [min_exponent, max_exponent]; a_k flat on (0, inf); breakpoints flat in the gauged range (ordered); gamma flat
// in [0, max_remnant]. Hard bounds: h0_1 below every used gauging's stage, exponents in [min, max].
//
// Fit. (1) Mode: Levenberg-Marquardt on the u-weighted residuals and the Gaussian priors' residuals, started
// from a log-log fit at several breakpoint positions (the best kept); the variances s_i^2 are re-evaluated at
// the current curve and gamma re-estimated between LM solves (iteratively reweighted, 1-D maximum of the
// likelihood in gamma), then a Nelder-Mead polish of the exact log posterior in coordinates whitened by the
// Laplace covariance. (2) Outliers: the externally studentised residual of each gauging (its residual from the
// fit without it, divided by the total standard uncertainty of that difference) beyond outlier_threshold;
// the worst is excluded, the fit repeated, until none is left or max_outlier_share is reached.
// (3) Posterior: adaptive Metropolis (Haario, Saksman & Tamminen 2001: Gaussian proposal with covariance
// 2.38^2/d times the chain's covariance, adapted during burn-in only, then frozen), several chains from
// dispersed starts around the mode with a fixed seed; sampled in (h0_1, ln a_k, b_k, kappa_k, gamma) with the
// Jacobian of ln a so that the prior stays flat in a. Diagnostics: acceptance rate per chain, Gelman-Rubin
// R-hat and the effective sample size per parameter. (4) Band: Q(h) on an h grid for each kept posterior
// sample; the 2.5/97.5 % quantiles (parametric), and with a remnant-error draw N(0, (gamma Q)^2) added per
// sample and stage (total).
// Number of controls: given, or `auto`: the K of lowest BIC = chi2-form -2 ln L(mode) + p ln n among the K
// allowed by the number of gaugings (n >= min_gaugings_per_control K), so few gaugings keep one control.
//
// Algorithms do not print: the report carries the warnings; the stage (rating_stage.h) logs.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/config.h"
#include "core/options.h"

namespace rivermetry::discharge {

// One gauging: a measured discharge at a stage.
struct Gauging {
  std::string time;      // ISO 8601 as given (optional, only reported)
  double h_m = 0;        // stage (water level), m
  double q_m3s = 0;      // discharge, m^3/s (> 0)
  double u_q_m3s = 0;    // standard uncertainty of Q, m^3/s (> 0)
  double u_h_m = 0;      // standard uncertainty of the stage, m (0: none)
  bool use = true;       // false: excluded by the user (a `use` column 0)
  std::string source;    // where it came from, for messages ("gaugings.csv:12"); may be empty
};

enum class ControlType { kSection, kChannel, kOverbank };
const char* ControlTypeName(ControlType t);

struct RatingOptions {
  // Number of controls: "1", "2", "3", or "auto" (lowest BIC among the counts the gaugings allow).
  std::string controls = "auto";
  // auto: K controls are considered only with at least this many used gaugings per control.
  int min_gaugings_per_control = 6;
  // Control types in order from low to high stages, comma-separated names (section, channel, overbank); empty:
  // 1 control = channel; 2 = section,channel; 3 = section,channel,overbank. The type sets the exponent prior.
  std::string control_types;
  // Exponent prior of channel and overbank controls: N(mean, std) (Manning, wide channel: 5/3).
  double channel_exponent_prior_mean = 1.67;
  double channel_exponent_prior_std = 0.2;
  // With a section profile: the prior mean of the channel control's exponent is instead the log-log slope of the
  // section's Manning conveyance K(h) = integral of (h - z)^(5/3) over the wet width against h - h0 over the gauged
  // range (ConveyanceExponent; a rectangle gives 5/3, a triangle 8/3, a natural section's widening in between).
  bool exponent_prior_from_profile = true;
  // Hard bounds of every exponent b_k (a section control's prior is flat between them).
  double min_exponent = 0.5;
  double max_exponent = 5.0;
  // h0 of the first control with a section profile: N(lowest bed + h0_prior_offset_m, h0_prior_std_m), m.
  double h0_prior_offset_m = 0.0;
  double h0_prior_std_m = 0.05;
  // Without a profile, h0 of the first control is flat in [lowest used stage - max_h0_depth_m, lowest used stage)
  // (a bound keeps the posterior proper when the gaugings show little curvature), m.
  double max_h0_depth_m = 5.0;
  // Remnant (structural) error: "none" or "proportional" (standard deviation gamma Q(h), gamma estimated).
  std::string remnant_error = "proportional";
  // Upper bound of gamma (flat prior on [0, max_remnant]).
  double max_remnant = 0.5;
  // A gauging is an outlier when its externally studentised residual exceeds this (in standard uncertainties).
  double outlier_threshold = 3.0;
  // Exclude outliers from the fit (else they are only flagged).
  bool exclude_outliers = true;
  // At most this share of the used gaugings is excluded as outliers.
  double max_outlier_share = 0.2;
  // MCMC: chains, iterations per chain after burn-in, burn-in (proposal adapted), seed.
  int mcmc_chains = 3;
  int mcmc_samples = 20000;
  int mcmc_burn_in = 10000;
  uint64_t seed = 1;
  // Posterior samples (evenly spread over the kept ones) for the band.
  int band_samples = 2000;
  // The h grid of the curve: points, and how far it extends beyond the gauged range on each side (share of the
  // range; the lower end never goes below h0_1).
  int grid_points = 101;
  double grid_extension = 0.2;
  // Warn when a chain's R-hat exceeds this or its acceptance rate leaves [0.1, 0.6].
  double max_rhat = 1.05;

  void Check() const;
  Json ToJson() const;
};
// Its fields for the CLI (`rivermetry rating`), config files, options.json and Python (discharge/options.cc).
void DescribeOptions(OptionGroup g, RatingOptions& o);

// A parameter's posterior summary.
struct ParameterSummary {
  std::string name;     // "h0_1", "a_1", "b_1", "kappa_1", ..., "gamma"
  double map = 0;       // posterior mode (point estimate)
  double median = 0;
  double std = 0;
  double p025 = 0, p975 = 0;
  double rhat = 1;      // Gelman-Rubin (sampled parameters only; 1 for derived ones)
  double ess = 0;       // effective sample size (all chains)
};

struct RatingControl {
  ControlType type = ControlType::kChannel;
  double a = 0, b = 0, h0_m = 0;  // at the mode
  double from_h_m = 0;            // the stage where it takes over (h0_1 for the first)
  double to_h_m = std::numeric_limits<double>::infinity();
};

struct GaugingResidual {
  Gauging gauging;
  bool used = false;           // in the final fit
  std::string status;          // "used", "outlier" (excluded), "outlier_kept", "excluded_by_user"
  std::string reason;          // why it is not used or flagged (empty when used)
  double q_fit_m3s = 0;        // curve at the mode
  double residual_m3s = 0;     // Q - Q_fit
  double total_std_m3s = 0;    // s_i: u(Q), remnant and u(h) combined
  double standardised = 0;     // residual / total_std
  double studentised = 0;      // externally studentised residual (fit without this gauging); the outlier rule
  bool outlier = false;
};

struct CurvePoint {
  double h_m = 0;
  double q_m3s = 0;             // at the mode
  double q_median_m3s = 0;
  double p025_m3s = 0, p975_m3s = 0;              // parametric
  double total_p025_m3s = 0, total_p975_m3s = 0;  // with the remnant error
  bool extrapolated = false;    // outside the gauged range [h_min, h_max] of the used gaugings
};

struct McmcDiagnostics {
  int chains = 0, samples_per_chain = 0, burn_in = 0;
  std::vector<double> acceptance_rate;  // per chain
  double max_rhat = 1, min_ess = 0;
  bool converged = true;                // every R-hat <= max_rhat
};

struct ModelChoice {
  int controls = 0;
  double neg2_log_likelihood = 0, bic = 0;
  int parameters = 0;
};

struct RatingReport {
  int controls = 1;
  std::string controls_choice;   // "given" or "auto (BIC)"
  std::vector<ModelChoice> candidates;
  std::vector<RatingControl> control;
  std::vector<ParameterSummary> parameters;  // h0_1, a_k, b_k, kappa_k, derived h0_k (k>1), gamma
  std::vector<std::string> parameter_names;  // of the covariance below
  Eigen::MatrixXd covariance, correlation;   // posterior, of parameter_names
  std::string remnant_error;
  double gamma_map = 0;
  bool h0_prior_from_profile = false;
  bool exponent_prior_from_profile = false;  // the channel exponent's prior mean came from the section (below)
  double channel_exponent_prior_mean = 1.67; // the prior mean used
  double h0_prior_mean_m = std::numeric_limits<double>::quiet_NaN();
  double h_min_m = 0, h_max_m = 0;           // gauged range (used gaugings)
  int gaugings_total = 0, gaugings_used = 0;
  std::vector<GaugingResidual> gaugings;
  std::vector<CurvePoint> curve;
  McmcDiagnostics mcmc;
  double chi2 = 0;                           // sum of standardised residuals^2 of the used gaugings
  double seconds = 0;
  std::vector<std::string> warnings;

  // The curve at the mode (0 at and below h0_1).
  double DischargeAt(double h_m) const;
  Json ToJson() const;
};

// Fits the curve. `lowest_bed_m` (finite: from a section profile) sets the prior of h0_1. InputError for fewer
// than 3 usable gaugings or fewer than 3 distinct stages (1 mm apart), non-finite or non-positive values, a stage at
// or below lowest_bed_m - 3 h0_prior_std_m, or more controls than gaugings allow; ProcessingError if no fit is
// found.
RatingReport FitRatingCurve(const std::vector<Gauging>& gaugings, const RatingOptions& options,
                            double lowest_bed_m = std::numeric_limits<double>::quiet_NaN());

// The segmented power law for parameters in the fitting order (h0_1, a_1, b_1, [kappa_1, a_2, b_2, [kappa_2, a_3,
// b_3]]) (for tests and the batch runner's checks).
double SegmentedPowerLaw(const std::vector<double>& params, int controls, double h_m);

}  // namespace rivermetry::discharge
