// The option registrations of the discharge library (core/options.h): the single source of the CLI flags
// of `rivermetry discharge`, the project file's `discharge:` keys, options.json and the Python keywords.
#include "core/options.h"
#include "discharge/discharge.h"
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

Json DischargeOptions::ToJson() const {
  DischargeOptions copy = *this;
  OptionTable t;
  DescribeOptions(t.Root(), copy);
  return t.ToJson();
}

}  // namespace rivermetry::discharge
