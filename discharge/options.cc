// The option registrations of the discharge library (core/options.h): the single source of the CLI flags
// of `rivermetry discharge`, the project file's `discharge:` keys, options.json and the Python keywords.
#include "core/options.h"
#include "discharge/discharge.h"
#include "discharge/rating_curve.h"
#include "discharge/velocity_coefficient.h"

namespace rivermetry::discharge {

void DescribeOptions(OptionGroup g, CoefficientOptions& o) {
  g.AddChoice("model", &o.model,
              {{"constant", CoefficientModel::kConstant}, {"power", CoefficientModel::kPowerLaw},
               {"log", CoefficientModel::kLogLaw}},
              "velocity coefficient: constant, power law or log law over the depth")
      .Flag("coefficient-model");
  g.Add("constant", &o.constant, "constant velocity coefficient, in (0, 1.2]").Flag("coefficient");
  g.Add("power_law_exponent", &o.power_law_exponent, "power law: exponent 1/m, in (0, 1)").Flag("power-exponent");
  g.Add("roughness_ks_m", &o.roughness_ks_m, "log law: equivalent sand roughness ks, m").Flag("ks");
  g.Add("roughness_z0_m", &o.roughness_z0_m, "log law: roughness length z0, m (> 0 overrides ks)").Flag("z0");
  g.Add("standard_uncertainty", &o.standard_uncertainty, "standard uncertainty of the coefficient (absolute)")
      .Flag("coefficient-std");
}

void DescribeOptions(OptionGroup g, DischargeOptions& o) {
  g.Add("station_count", &o.station_count, "verticals including both water edges").Flag("stations");
  g.Add("station_spacing_m", &o.station_spacing_m, "vertical spacing, m (> 0 overrides the count)").Flag("spacing");
  g.Add("max_distance_to_section_m", &o.max_distance_to_section_m, "tracks farther from the section line are not used, m")
      .Flag("max-distance");
  g.Add("station_window_m", &o.station_window_m, "half-width of a station's track window along the section, m (0: half "
        "the spacing)")
      .Flag("window");
  g.Add("min_tracks_per_station", &o.min_tracks_per_station, "tracks needed for a measured station").Flag("min-tracks");
  g.AddChoice("fill", &o.fill,
              {{"depth-law", FillMethod::kDepthLaw}, {"interpolate", FillMethod::kInterpolate},
               {"zero", FillMethod::kZeroAtBanks}},
              "how unmeasured stations get a surface velocity");
  g.Add("depth_law_exponent", &o.depth_law_exponent, "p in u = k d^p of the depth-law fill, in (0, 2]");
  DescribeOptions(g.Sub("coefficient"), o.coefficient);
  g.AddChoice("method", &o.method, {{"mid", IntegrationMethod::kMidSection}, {"mean", IntegrationMethod::kMeanSection}},
              "integration: mid-section or mean-section");
  g.Add("auto_orient", &o.auto_orient, "flip the section normal when the median normal velocity is negative");
  g.Add("monte_carlo_draws", &o.monte_carlo_draws, "Monte Carlo draws (0: no uncertainty analysis)").Flag("draws");
  g.Add("seed", &o.seed, "Monte Carlo seed (same seed, same result)");
  g.Add("uncertainty_budget", &o.uncertainty_budget, "split u(Q) by source (one source at a time)")
      .FlagSetsFalse("no-budget");
  g.Add("bed_std_m", &o.bed_std_m, "standard uncertainty of the bed elevation at each vertical, m").Flag("bed-std");
  g.Add("velocity_std_floor_mps", &o.velocity_std_floor_mps,
        "lower bound of a measured station's velocity standard uncertainty, m/s");
  g.Add("velocity_scale_std", &o.velocity_scale_std, "relative standard uncertainty common to all velocities");
  g.Add("fill_relative_std", &o.fill_relative_std, "relative standard uncertainty of a filled station's velocity");
  g.Add("far_away_m", &o.far_away_m, "no track within this distance of the section is an error (CRS mismatch), m");
  g.Add("max_subsection_share", &o.max_subsection_share, "warn when one vertical carries more than this share of Q");
  g.Add("min_verticals", &o.min_verticals, "warn when fewer wet verticals");
  g.Add("max_filled_share", &o.max_filled_share, "warn when filled stations carry more than this share of Q");
}

void DescribeOptions(OptionGroup g, RatingOptions& o) {
  g.AddChoice("controls", &o.controls, {"auto", "1", "2", "3"},
              "number of controls of the segmented power law (auto: lowest BIC among the counts the gaugings allow)");
  g.Add("min_gaugings_per_control", &o.min_gaugings_per_control,
        "auto: k controls are tried only with at least this many usable gaugings per control");
  g.Add("control_types", &o.control_types,
        "control types from low to high stage, comma-separated: section, channel, overbank (empty: 1 = channel; 2 = "
        "section,channel; 3 = section,channel,overbank)");
  g.Add("channel_exponent_prior_mean", &o.channel_exponent_prior_mean,
        "prior mean of the exponent b of a channel or overbank control (Manning, wide channel: 5/3)")
      .Flag("channel-exponent");
  g.Add("exponent_prior_from_profile", &o.exponent_prior_from_profile,
        "with a section profile, the channel exponent's prior mean is its Manning conveyance's log-log slope over the "
        "gauged range instead of channel_exponent_prior_mean");
  g.Add("channel_exponent_prior_std", &o.channel_exponent_prior_std,
        "prior standard deviation of a channel or overbank control's exponent")
      .Flag("channel-exponent-std");
  g.Add("min_exponent", &o.min_exponent, "lower bound of every exponent b (a section control's flat prior)");
  g.Add("max_exponent", &o.max_exponent, "upper bound of every exponent b");
  g.Add("h0_prior_offset_m", &o.h0_prior_offset_m,
        "with a profile: prior mean of h0 of the first control = lowest bed point + this, m")
      .Flag("h0-offset");
  g.Add("h0_prior_std_m", &o.h0_prior_std_m, "with a profile: prior standard deviation of h0 of the first control, m")
      .Flag("h0-std");
  g.Add("max_h0_depth_m", &o.max_h0_depth_m,
        "without a profile: h0 of the first control is at most this far below the lowest gauged stage, m")
      .Flag("max-h0-depth");
  g.AddChoice("remnant_error", &o.remnant_error, {"none", "proportional"},
              "remnant (structural) error: none, or proportional to Q (gamma Q, gamma estimated)")
      .Flag("remnant");
  g.Add("max_remnant", &o.max_remnant, "upper bound of gamma (flat prior on [0, max])");
  g.Add("outlier_threshold", &o.outlier_threshold,
        "a gauging is an outlier beyond this |externally studentised residual| (standard uncertainties)");
  g.Add("exclude_outliers", &o.exclude_outliers, "exclude outliers from the fit (else only flag them)")
      .FlagSetsFalse("keep-outliers");
  g.Add("max_outlier_share", &o.max_outlier_share, "at most this share of the gaugings is excluded as outliers");
  g.Add("mcmc_chains", &o.mcmc_chains, "MCMC chains (R-hat needs 2 or more)").Flag("chains");
  g.Add("mcmc_samples", &o.mcmc_samples, "MCMC iterations kept per chain (after burn-in)").Flag("samples");
  g.Add("mcmc_burn_in", &o.mcmc_burn_in, "MCMC burn-in iterations per chain (proposal adapted, then dropped)")
      .Flag("burn-in");
  g.Add("seed", &o.seed, "MCMC seed (same seed, same result)");
  g.Add("band_samples", &o.band_samples, "posterior samples used for the 95 % band");
  g.Add("grid_points", &o.grid_points, "points of the curve's h grid");
  g.Add("grid_extension", &o.grid_extension,
        "the grid extends this share of the gauged range beyond it on each side (extrapolation, marked)");
  g.Add("max_rhat", &o.max_rhat, "warn when a parameter's Gelman-Rubin R-hat exceeds this");
}

Json RatingOptions::ToJson() const {
  RatingOptions copy = *this;
  OptionTable t;
  DescribeOptions(t.Root(), copy);
  return t.ToJson();
}

Json DischargeOptions::ToJson() const {
  DischargeOptions copy = *this;
  OptionTable t;
  DescribeOptions(t.Root(), copy);
  return t.ToJson();
}

}  // namespace rivermetry::discharge
