// Done-when on the virtual river: given the true coefficient, Q within 3 % of the truth at every truth section
// and the 95 % interval contains the truth. Tracks are drawn from the true surface velocity field with noise,
// outliers and unmeasured shallow margins; the profile comes from the true bed.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "discharge/discharge.h"
#include "simulation/scene.h"
#include "testing/discharge_synthetic.h"

namespace rivermetry::discharge {
namespace {

struct Case {
  FillMethod fill;
  IntegrationMethod method;
};

class VirtualRiverDischarge : public ::testing::TestWithParam<Case> {};

TEST_P(VirtualRiverDischarge, WithinThreePercentAndIntervalContainsTruth) {
  const VirtualRiver river(SceneOptions{});
  const double alpha = river.VelocityCoefficient();
  DischargeOptions o;
  o.coefficient.constant = alpha;
  o.coefficient.standard_uncertainty = 0.01;
  o.fill = GetParam().fill;
  o.method = GetParam().method;
  o.monte_carlo_draws = 1000;
  o.uncertainty_budget = false;
  o.bed_std_m = 0.01;
  // The water level as a water-level stage would give it: 4 mm off, with a 1 cm standard uncertainty.
  const WaterLevel level{river.WaterLevel() + 0.004, 0.01};
  int k = 0;
  for (const SectionLine& line : river.TruthSections()) {
    const SectionTruth truth = river.TrueSection(line);
    SyntheticTrackOptions to;
    to.seed = 100 + k++;
    const auto tracks = SampleSyntheticTracks(river, line, to);
    const SectionProfile profile = ProfileFromVirtualRiver(river, line, 0.05, 0.005);
    const DischargeReport r = ComputeDischarge(profile, tracks, level, o);
    const double err = (r.discharge_m3s - truth.discharge_m3s) / truth.discharge_m3s;
    EXPECT_LT(std::abs(err), 0.03) << line.id << " Q " << r.discharge_m3s << " truth " << truth.discharge_m3s;
    EXPECT_LE(r.uncertainty.p025_m3s, truth.discharge_m3s) << line.id;
    EXPECT_GE(r.uncertainty.p975_m3s, truth.discharge_m3s) << line.id;
    EXPECT_LT(r.uncertainty.std_m3s / r.discharge_m3s, 0.05) << line.id;  // an informative interval
    EXPECT_NEAR(r.top_width_m, truth.top_width_m, 0.15) << line.id;
    EXPECT_GT(r.measured_stations, 15) << line.id;
    EXPECT_LT(r.measured_share, 1.0) << line.id;  // the shallow margins were filled
    RecordProperty(line.id + "_rel_error", std::to_string(err));
    std::printf("  %s %-11s %-12s Q %.4f truth %.4f err %+.2f %%  u %.4f  95%% [%.4f, %.4f]\n", line.id.c_str(),
                FillMethodName(o.fill), IntegrationMethodName(o.method), r.discharge_m3s, truth.discharge_m3s,
                100 * err, r.uncertainty.std_m3s, r.uncertainty.p025_m3s, r.uncertainty.p975_m3s);
  }
}

INSTANTIATE_TEST_SUITE_P(Methods, VirtualRiverDischarge,
                         ::testing::Values(Case{FillMethod::kDepthLaw, IntegrationMethod::kMidSection},
                                           Case{FillMethod::kDepthLaw, IntegrationMethod::kMeanSection},
                                           Case{FillMethod::kInterpolate, IntegrationMethod::kMidSection}));

// Water-level sensitivity against an independent reference: with the measured surface velocities held fixed (a
// water-level error does not change them), Q(h + delta) = alpha int u_n (h + delta - z)+ dl, integrated finely
// along the true section (u_n = 0 where dry at the nominal level).
TEST(VirtualRiverDischarge, SensitivityMatchesFixedVelocityIntegral) {
  const VirtualRiver river(SceneOptions{});
  for (const SectionLine& line : river.TruthSections()) {
    DischargeOptions o;
    o.monte_carlo_draws = 0;
    o.station_count = 30;
    o.coefficient.constant = river.VelocityCoefficient();
    SyntheticTrackOptions to;
    to.count = 2000;
    to.velocity_noise_mps = 0.0;
    to.outlier_fraction = 0.0;
    const DischargeReport r = ComputeDischarge(ProfileFromVirtualRiver(river, line, 0.02),
                                               SampleSyntheticTracks(river, line, to), {river.WaterLevel(), 0.01}, o);
    const auto samples = river.SampleSection(line, 0.002);
    auto flux = [&](double delta) {
      double q = 0;
      for (const auto& smp : samples)
        q += smp.normal_velocity_m_s * std::max(0.0, river.WaterLevel() + delta - smp.point_in_world.z());
      return q;
    };
    const double q0 = flux(0);
    for (const auto& s : r.sensitivity) {
      const double want = flux(s.delta_level_m) / q0 - 1;
      EXPECT_NEAR(s.relative_change, want, 0.1 * std::abs(want)) << line.id << " " << s.delta_level_m;
    }
  }
}

}  // namespace
}  // namespace rivermetry::discharge

namespace rivermetry::discharge {
namespace {

// Coverage: with the coefficient known exactly, water-level errors drawn from their stated uncertainty and
// fresh track noise per trial, the 95 % interval must contain the truth in most trials (an honest interval).
TEST(VirtualRiverDischarge, IntervalCoverage) {
  const VirtualRiver river(SceneOptions{});
  const auto lines = river.TruthSections();
  DischargeOptions o;
  o.coefficient.constant = river.VelocityCoefficient();
  o.coefficient.standard_uncertainty = 0.0;
  o.monte_carlo_draws = 400;
  o.uncertainty_budget = false;
  o.bed_std_m = 0.005;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01(0.0, 1.0);
  int inside = 0, trials = 0;
  double rel_u = 0;
  for (int t = 0; t < 40; ++t) {
    const SectionLine& line = lines[t % lines.size()];
    SyntheticTrackOptions to;
    to.seed = 1000 + t;
    const WaterLevel wl{river.WaterLevel() + 0.01 * n01(rng), 0.01};
    o.seed = 77 + t;
    const DischargeReport r =
        ComputeDischarge(ProfileFromVirtualRiver(river, line, 0.05, 0.005, 300 + t), SampleSyntheticTracks(river, line, to), wl, o);
    const double q = river.TrueSection(line).discharge_m3s;
    inside += r.uncertainty.p025_m3s <= q && q <= r.uncertainty.p975_m3s;
    rel_u += r.uncertainty.std_m3s / r.discharge_m3s / 40;
    ++trials;
  }
  std::printf("  coverage %d / %d, mean relative u(Q) %.2f %%\n", inside, trials, 100 * rel_u);
  EXPECT_GE(inside, 34);  // >= 85 % of 40 (binomial 95 %: P(X < 34) ~ 2 %)
}

}  // namespace
}  // namespace rivermetry::discharge
