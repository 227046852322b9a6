// The rating curve (discharge/rating_curve.h, rating_stage.h): synthetic gaugings drawn from a known 1-control and
// 2-control law with Gaussian noise of known u(Q) at several seeds; the fit against the truth (parameters within
// their uncertainty, the true curve inside the 95 % band, its coverage over seeds, the curve's error), outliers,
// extrapolation, the files and the input errors.
#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/config.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "discharge/rating_stage.h"
#include "tests/test_util.h"

namespace rivermetry::discharge {
namespace {

// Truths: one channel control Q = 12 (h - 100)^1.67; two controls: a section control 8 (h - 100)^2.5 up to
// kappa = 100.7 m, then a channel control with a = 20, b = 1.67 (its h0 from continuity: 100.362 m). (A milder
// change of control, 2.2 -> 1.67 with a = 15 at 100.6 m, is not identified by 24 gaugings at 3 %: one seed in five
// puts the breakpoint at 101.25 m with an equally good fit.)
const std::vector<double> kOne = {100.0, 12.0, 1.67};
const std::vector<double> kTwo = {100.0, 8.0, 2.5, 100.7, 20.0, 1.67};

// n gaugings spread over [h_lo, h_hi] (jittered), u(Q) = rel_u Q, Q drawn N(Q_true, u).
std::vector<Gauging> Synthetic(const std::vector<double>& truth, int controls, int n, double rel_u, uint64_t seed,
                               double h_lo = 100.15, double h_hi = 101.5) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<Gauging> g;
  for (int i = 0; i < n; ++i) {
    Gauging x;
    const double spacing = (h_hi - h_lo) / n;
    x.h_m = h_lo + spacing * (i + 0.5) + 0.25 * spacing * std::uniform_real_distribution<double>(-1, 1)(rng);
    const double q = SegmentedPowerLaw(truth, controls, x.h_m);
    x.u_q_m3s = rel_u * q;
    x.q_m3s = q + x.u_q_m3s * n01(rng);
    x.source = fmt::format("synthetic:{}", i + 1);
    g.push_back(x);
  }
  return g;
}

const ParameterSummary& Param(const RatingReport& r, const std::string& name) {
  for (const auto& p : r.parameters)
    if (p.name == name) return p;
  throw std::runtime_error("no parameter " + name);
}

struct BandStats {
  int points = 0, inside = 0;
  double max_rel_error = 0, mean_rel_error = 0, mean_rel_half_width = 0;
};
BandStats Compare(const RatingReport& r, const std::vector<double>& truth, int controls) {
  BandStats s;
  for (const auto& c : r.curve) {
    if (c.extrapolated) continue;
    const double t = SegmentedPowerLaw(truth, controls, c.h_m);
    ++s.points;
    s.inside += t >= c.p025_m3s && t <= c.p975_m3s;
    const double e = std::abs(c.q_m3s / t - 1);
    s.max_rel_error = std::max(s.max_rel_error, e);
    s.mean_rel_error += e;
    s.mean_rel_half_width += 0.5 * (c.p975_m3s - c.p025_m3s) / t;
  }
  s.mean_rel_error /= s.points;
  s.mean_rel_half_width /= s.points;
  return s;
}

TEST(RatingCurve, SegmentedPowerLawIsContinuousAtItsBreakpoint) {
  const double below = SegmentedPowerLaw(kTwo, 2, 100.7 - 1e-9), above = SegmentedPowerLaw(kTwo, 2, 100.7 + 1e-9);
  EXPECT_NEAR(below, 8.0 * std::pow(0.7, 2.5), 1e-6);
  EXPECT_NEAR(above, below, 1e-6);
  EXPECT_EQ(SegmentedPowerLaw(kOne, 1, 99.9), 0.0);
  // Above the breakpoint: 20 (h - h0_2)^1.67 with h0_2 = 100.7 - (Q(100.7) / 20)^(1/1.67).
  const double h0_2 = 100.7 - std::pow(8.0 * std::pow(0.7, 2.5) / 20.0, 1 / 1.67);
  EXPECT_NEAR(SegmentedPowerLaw(kTwo, 2, 101.2), 20.0 * std::pow(101.2 - h0_2, 1.67), 1e-9);
}

// 10 gaugings at 3 % u(Q), one control, 20 seeds: each parameter within 3 posterior std of the truth; the true
// curve inside the 95 % band at >= 85 % of the gauged grid points pooled over seeds (with the band's mean
// relative half-width <= 5 %, so a band cannot pass by being huge); the curve within 3 % of the truth on average
// over the gauged range in every seed, and at every gauged point in >= 75 % of the seeds.
TEST(RatingCurve, OneControlRecoversTheTruthAndItsBandCoversIt) {
  RatingOptions o;
  o.controls = "1";
  BandStats pooled;
  int seeds_within_3pc = 0;
  double worst_max = 0, worst_mean = 0, width = 0, max_z = 0;
  const int seeds = 20;
  for (int s = 0; s < seeds; ++s) {
    const RatingReport r = FitRatingCurve(Synthetic(kOne, 1, 10, 0.03, 100 + s), o);
    ASSERT_EQ(r.controls, 1);
    const char* names[] = {"h0_1", "a_1", "b_1"};
    for (int j = 0; j < 3; ++j) {
      const ParameterSummary& p = Param(r, names[j]);
      const double z = std::abs(p.map - kOne[j]) / p.std;
      max_z = std::max(max_z, z);
      EXPECT_LT(z, 3.0) << "seed " << s << " " << names[j] << " map " << p.map << " std " << p.std;
    }
    const BandStats b = Compare(r, kOne, 1);
    pooled.points += b.points, pooled.inside += b.inside;
    width += b.mean_rel_half_width / seeds;
    worst_max = std::max(worst_max, b.max_rel_error);
    worst_mean = std::max(worst_mean, b.mean_rel_error);
    EXPECT_LE(b.mean_rel_error, 0.03) << "seed " << s;
    seeds_within_3pc += b.max_rel_error <= 0.03;
    EXPECT_TRUE(r.mcmc.converged) << "seed " << s << " R-hat " << r.mcmc.max_rhat;
  }
  const double coverage = static_cast<double>(pooled.inside) / pooled.points;
  EXPECT_GE(coverage, 0.85);
  EXPECT_LE(width, 0.05);
  EXPECT_GE(seeds_within_3pc, 15);
  RecordProperty("coverage", fmt::format("{:.3f}", coverage));
  std::printf("[ rating 1 control ] coverage %.3f, mean band half-width %.2f %%, max |z| %.2f, curve error: worst "
              "mean %.2f %%, worst max %.2f %%, %d/%d seeds within 3 %% everywhere\n",
              coverage, 100 * width, max_z, 100 * worst_mean, 100 * worst_max, seeds_within_3pc, seeds);
}

// 24 gaugings of the 2-control truth at 3 %: `auto` picks 2 controls (BIC) in most seeds; with 2 controls the
// parameters are within 3 std of the truth and the true curve inside the band at >= 85 % of the gauged points.
TEST(RatingCurve, TwoControlsAreFoundAndRecoverTheTruth) {
  RatingOptions o;
  int two = 0, points = 0, inside = 0;
  double worst_rhat = 1, worst_mean = 0;
  const int seeds = 5;
  for (int s = 0; s < seeds; ++s) {
    const RatingReport r = FitRatingCurve(Synthetic(kTwo, 2, 24, 0.03, 200 + s), o);
    two += r.controls == 2;
    EXPECT_EQ(r.candidates.size(), 3u);  // 24 gaugings, 6 per control: 1, 2 and 3 controls compared
    if (r.controls != 2) continue;
    const char* names[] = {"h0_1", "a_1", "b_1", "kappa_1", "a_2", "b_2"};
    for (int j = 0; j < 6; ++j) {
      const ParameterSummary& p = Param(r, names[j]);
      EXPECT_LT(std::abs(p.median - kTwo[j]) / p.std, 3.0) << "seed " << s << " " << names[j];
    }
    const BandStats b = Compare(r, kTwo, 2);
    points += b.points, inside += b.inside;
    worst_mean = std::max(worst_mean, b.mean_rel_error);
    worst_rhat = std::max(worst_rhat, r.mcmc.max_rhat);
  }
  EXPECT_GE(two, seeds - 1);
  EXPECT_GE(static_cast<double>(inside) / points, 0.85);
  EXPECT_LE(worst_mean, 0.03);
  std::printf("[ rating 2 controls ] chosen in %d/%d seeds, coverage %.3f, worst mean curve error %.2f %%, worst "
              "R-hat %.3f\n",
              two, seeds, static_cast<double>(inside) / points, 100 * worst_mean, worst_rhat);
}

TEST(RatingCurve, FewGaugingsKeepOneControl) {
  const RatingReport r = FitRatingCurve(Synthetic(kTwo, 2, 9, 0.03, 7), RatingOptions());
  EXPECT_EQ(r.controls, 1);
  EXPECT_TRUE(r.candidates.empty());  // 9 < 2 x 6: only one control was considered
  RatingOptions o;
  o.controls = "3";
  EXPECT_THROW(FitRatingCurve(Synthetic(kTwo, 2, 9, 0.03, 7), o), InputError);  // 9 parameters, 9 gaugings
  // Five gaugings at two stages: no curve.
  std::vector<Gauging> two_stages = Synthetic(kOne, 1, 5, 0.03, 8);
  for (size_t i = 0; i < two_stages.size(); ++i) two_stages[i].h_m = i % 2 ? 100.5 : 100.9;
  EXPECT_THROW(FitRatingCurve(two_stages, RatingOptions()), InputError);
}

// One gauging 30 % too high (10 u): flagged, excluded, and the curve is the fit without it.
TEST(RatingCurve, AnOutlierIsFlaggedAndDoesNotBiasTheFit) {
  RatingOptions o;
  o.controls = "1";
  std::vector<Gauging> clean = Synthetic(kOne, 1, 12, 0.03, 31);
  std::vector<Gauging> dirty = clean;
  dirty[6].q_m3s *= 1.3;
  const RatingReport rc = FitRatingCurve(clean, o), rd = FitRatingCurve(dirty, o);
  int flagged = 0;
  for (size_t i = 0; i < rd.gaugings.size(); ++i) {
    flagged += rd.gaugings[i].outlier;
    if (i == 6) {
      EXPECT_TRUE(rd.gaugings[i].outlier);
      EXPECT_EQ(rd.gaugings[i].status, "outlier");
      EXPECT_FALSE(rd.gaugings[i].used);
      EXPECT_GT(rd.gaugings[i].studentised, 5.0);
      EXPECT_NE(rd.gaugings[i].reason.find("beyond +-3: excluded"), std::string::npos) << rd.gaugings[i].reason;
    }
  }
  EXPECT_EQ(flagged, 1);
  for (const auto& g : rc.gaugings) EXPECT_FALSE(g.outlier) << g.gauging.source << " " << g.studentised;
  EXPECT_EQ(rd.gaugings_used, 11);
  double max_diff = 0, max_diff_kept = 0;
  o.exclude_outliers = false;
  const RatingReport rk = FitRatingCurve(dirty, o);
  EXPECT_EQ(rk.gaugings[6].status, "outlier_kept");
  for (size_t j = 0; j < rd.curve.size(); ++j) {
    if (rd.curve[j].extrapolated) continue;
    const double h = rd.curve[j].h_m;
    max_diff = std::max(max_diff, std::abs(rd.DischargeAt(h) / rc.DischargeAt(h) - 1));
    max_diff_kept = std::max(max_diff_kept, std::abs(rk.DischargeAt(h) / rc.DischargeAt(h) - 1));
  }
  // Without the outlier the gaugings are the clean ones but for its stage range: the curves agree to 1 %; kept,
  // it pulls the curve by more (so the comparison can tell).
  EXPECT_LT(max_diff, 0.01);
  EXPECT_GT(max_diff_kept, 2 * max_diff);
  std::printf("[ rating outlier ] studentised %.1f, curve vs clean fit: excluded %.3f %%, kept %.2f %%\n",
              rd.gaugings[6].studentised, 100 * max_diff, 100 * max_diff_kept);
}

TEST(RatingCurve, ExtrapolationIsMarkedOutsideTheGaugedRange) {
  RatingOptions o;
  o.controls = "1";
  o.grid_points = 51;
  const RatingReport r = FitRatingCurve(Synthetic(kOne, 1, 10, 0.03, 5), o);
  double h_min = 1e9, h_max = -1e9;
  for (const auto& g : r.gaugings) h_min = std::min(h_min, g.gauging.h_m), h_max = std::max(h_max, g.gauging.h_m);
  EXPECT_DOUBLE_EQ(r.h_min_m, h_min);
  EXPECT_DOUBLE_EQ(r.h_max_m, h_max);
  ASSERT_EQ(r.curve.size(), 51u);
  int below = 0, above = 0;
  for (const auto& c : r.curve) {
    EXPECT_EQ(c.extrapolated, c.h_m < h_min || c.h_m > h_max) << c.h_m;
    below += c.h_m < h_min, above += c.h_m > h_max;
    EXPECT_LE(c.p025_m3s, c.q_m3s * 1.02);
    EXPECT_GE(c.p975_m3s, c.q_m3s * 0.98);
    EXPECT_LE(c.total_p025_m3s, c.p025_m3s + 1e-9 + 0.02 * c.q_m3s);
  }
  EXPECT_GT(below, 0);
  EXPECT_GT(above, 0);
  // The band is wider where the curve is extrapolated (relative half-width at the top end vs the middle).
  const auto rel = [](const CurvePoint& c) { return (c.p975_m3s - c.p025_m3s) / c.q_m3s; };
  EXPECT_GT(rel(r.curve.back()), rel(r.curve[r.curve.size() / 2]));
}

// A section profile puts the prior of h0_1 at its lowest bed point: the posterior of h0_1 narrows around it.
TEST(RatingCurve, TheProfileSetsThePriorOfH0) {
  RatingOptions o;
  o.controls = "1";
  o.control_types = "section";  // flat exponent prior: h0 is then less constrained by the data alone
  o.h0_prior_std_m = 0.01;      // a well-surveyed control
  const std::vector<Gauging> g = Synthetic(kOne, 1, 10, 0.03, 11);
  const RatingReport free = FitRatingCurve(g, o), bed = FitRatingCurve(g, o, 100.0);
  EXPECT_TRUE(bed.h0_prior_from_profile);
  EXPECT_LT(Param(bed, "h0_1").std, 0.8 * Param(free, "h0_1").std);
  EXPECT_NEAR(Param(bed, "h0_1").map, 100.0, 2 * o.h0_prior_std_m);
  // A stage more than 3 prior std below the bed is an input error naming the gauging.
  std::vector<Gauging> low = g;
  low[0].h_m = 99.95;  // 5 prior std below the bed
  try {
    FitRatingCurve(low, o, 100.0);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("synthetic:1"), std::string::npos) << e.what();
  }
}

// u(h) enters each gauging's total standard uncertainty through the curve's slope: s^2 = u(Q)^2 + (Q'(h) u(h))^2
// (no remnant error); and gaugings scattered at 8 % with a stated u(Q) of 2 % give an estimated remnant error
// gamma near sqrt(8^2 - 2^2) % = 7.7 %, with the total band wider than the parametric one.
TEST(RatingCurve, StageUncertaintyAndRemnantErrorEnterTheFit) {
  RatingOptions o;
  o.controls = "1";
  o.remnant_error = "none";
  std::vector<Gauging> g = Synthetic(kOne, 1, 12, 0.03, 41);
  for (auto& x : g) x.u_h_m = 0.01;
  const RatingReport r = FitRatingCurve(g, o);
  for (const auto& gr : r.gaugings) {
    const double h = gr.gauging.h_m, dq = (r.DischargeAt(h + 1e-6) - r.DischargeAt(h - 1e-6)) / 2e-6;
    EXPECT_NEAR(gr.total_std_m3s, std::hypot(gr.gauging.u_q_m3s, dq * 0.01), 1e-6 * gr.total_std_m3s);
    EXPECT_GT(gr.total_std_m3s, 1.01 * gr.gauging.u_q_m3s);  // Q' u(h) / Q = b u(h) / (h - h0): 1.2-8 % here
  }
  o.remnant_error = "proportional";
  std::vector<Gauging> scattered = Synthetic(kOne, 1, 40, 0.08, 43);
  for (auto& x : scattered) x.u_q_m3s *= 0.25;  // stated 2 %, actual scatter 8 %
  const RatingReport rr = FitRatingCurve(scattered, o);
  EXPECT_NEAR(rr.gamma_map, std::sqrt(0.08 * 0.08 - 0.02 * 0.02), 0.025);
  EXPECT_EQ(rr.gaugings_used, 40);
  const CurvePoint& mid = rr.curve[rr.curve.size() / 2];
  EXPECT_GT(mid.total_p975_m3s - mid.total_p025_m3s, 2 * (mid.p975_m3s - mid.p025_m3s));
  std::printf("[ rating remnant ] gamma %.4f (scatter 8 %%, stated 2 %%), total / parametric band width %.2f\n",
              rr.gamma_map, (mid.total_p975_m3s - mid.total_p025_m3s) / (mid.p975_m3s - mid.p025_m3s));
}

TEST(RatingCurve, SameSeedSameResult) {
  RatingOptions o;
  o.controls = "1";
  o.mcmc_samples = 2000;
  o.mcmc_burn_in = 1000;
  const std::vector<Gauging> g = Synthetic(kOne, 1, 10, 0.03, 3);
  Json a = FitRatingCurve(g, o).ToJson(), b = FitRatingCurve(g, o).ToJson();
  a.erase("seconds"), b.erase("seconds");
  EXPECT_EQ(a, b);
  o.seed = 2;
  Json c = FitRatingCurve(g, o).ToJson();
  c.erase("seconds");
  EXPECT_NE(a["parameters"], c["parameters"]);
}

void WriteGaugings(const std::string& path, const std::vector<Gauging>& g) {
  std::vector<std::vector<std::string>> rows;
  for (size_t i = 0; i < g.size(); ++i)
    rows.push_back({fmt::format("2026-0{}-01T12:00:00Z", 1 + i % 9), fmt::format("{:.4f}", g[i].h_m),
                    fmt::format("{:.5f}", g[i].q_m3s), fmt::format("{:.3f}", 100 * g[i].u_q_m3s / g[i].q_m3s)});
  WriteCsv(path, {"time", "level_m", "Q", "u_Q_percent"}, rows);
}

TEST(RatingStage, FilesInFilesOut) {
  const std::string dir = rivermetry::testing::TempDir("rating_stage");
  WriteGaugings(dir + "/g.csv", Synthetic(kOne, 1, 10, 0.03, 1));
  WriteCsv(dir + "/xs.csv", {"station_m", "x", "y", "z"},
           {{"0", "0", "0", "101.8"}, {"2", "2", "0", "100.0"}, {"4", "4", "0", "101.8"}});
  RatingOptions o;
  o.mcmc_samples = 2000;
  o.mcmc_burn_in = 1000;
  o.grid_points = 21;
  const RatingReport r = RunRatingStage(RatingStageInputs{dir + "/g.csv", dir + "/xs.csv", ""}, o, dir + "/out");
  EXPECT_TRUE(r.h0_prior_from_profile);
  EXPECT_DOUBLE_EQ(r.h0_prior_mean_m, 100.0);
  for (const char* f : {"rating.json", "rating_curve.csv", "gaugings_residuals.csv", "rating.svg", "options.json"})
    EXPECT_TRUE(FileExists(dir + "/out/" + f)) << f;
  const CsvTable curve = CsvTable::Read(dir + "/out/rating_curve.csv");
  EXPECT_EQ(curve.header(), RatingCurveHeader());
  EXPECT_EQ(curve.rows(), 21u);
  const CsvTable res = CsvTable::Read(dir + "/out/gaugings_residuals.csv");
  EXPECT_EQ(res.header(), GaugingResidualsHeader());
  EXPECT_EQ(res.rows(), 10u);
  EXPECT_EQ(res.Cell(0, res.Column("time")), "2026-01-01T12:00:00Z");
  EXPECT_NE(res.Cell(0, res.Column("source")).find("g.csv:2"), std::string::npos);
  const Json j = LoadJsonFile(dir + "/out/rating.json");
  for (const char* k : {"controls", "parameters", "covariance", "correlation", "gauged_range_m", "gauging_residuals",
                        "mcmc", "curve", "warnings"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["mcmc"]["acceptance_rate"].size(), 3u);
  const Json opt = LoadJsonFile(dir + "/out/options.json");
  EXPECT_EQ(opt["options"]["rating"]["mcmc_samples"], 2000);
  EXPECT_EQ(opt["options"]["inputs"]["profile_csv"], dir + "/xs.csv");
  const std::string svg = ReadFileToString(dir + "/out/rating.svg");
  EXPECT_NE(svg.find("gauged range"), std::string::npos);
}

// Each bad CSV: an InputError whose message names the file and line (and the column and value where one is bad).
TEST(RatingStage, BadCsvsAreInputErrorsNamingFileAndLine) {
  const std::string dir = rivermetry::testing::TempDir("rating_bad");
  struct Case {
    std::string text, expect;
  };
  const std::vector<Case> cases = {
      {"h_m,Q_m3s,u_Q_m3s\n100.3,1.2,0.04\n100.5,abc,0.05\n100.9,4.1,0.1\n", "g.csv:3: column 'Q_m3s': 'abc'"},
      {"h_m,Q_m3s,u_Q_m3s\n100.3,1.2,0.04\n100.5,-2,0.05\n100.9,4.1,0.1\n", "g.csv:3: column 'Q_m3s': '-2'"},
      {"h_m,Q_m3s,u_Q_m3s\n100.3,1.2,0.04\n100.5,2,0\n100.9,4.1,0.1\n", "g.csv:3: column 'u_Q_m3s': '0'"},
      {"h,Q,u_Q_percent\n100.3,1.2,3\n100.5,2,-1\n100.9,4.1,3\n", "g.csv:3: column 'u_Q_percent': '-1'"},
      {"h_m,Q_m3s,u_Q_m3s\n100.3,1.2,0.04\n100.5,2,0.05\n", "g.csv: 2 usable gaugings"},
      {"h_m,Q_m3s\n100.3,1.2\n100.5,2\n100.9,4.1\n", "g.csv: missing column u_Q_m3s or u_Q_percent"},
      {"stage,Q_m3s,u_Q_m3s\n100.3,1.2,0.04\n", "g.csv: missing column h_m or level_m or h"},
      {"h_m,Q_m3s,u_Q_m3s,u_h_m\n100.3,1.2,0.04,0.01\n100.5,2,0.05,-0.01\n100.9,4.1,0.1,0\n",
       "g.csv:3: column 'u_h_m': '-0.01'"},
  };
  for (const auto& c : cases) {
    WriteFileAtomic(dir + "/g.csv", c.text);
    try {
      ReadGaugingsCsv(dir + "/g.csv");
      ADD_FAILURE() << "no error for " << c.expect;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(c.expect), std::string::npos) << e.what();
    }
  }
  // A stage below the profile's lowest bed point (prior h0) through the stage API: file and line named.
  WriteFileAtomic(dir + "/g.csv", "h_m,Q_m3s,u_Q_m3s\n100.3,1.2,0.04\n99.5,2,0.05\n100.9,4.1,0.1\n100.6,3,0.1\n");
  WriteCsv(dir + "/xs.csv", {"station_m", "x", "y", "z"},
           {{"0", "0", "0", "101.8"}, {"2", "2", "0", "100.0"}, {"4", "4", "0", "101.8"}});
  try {
    RunRatingStage(RatingStageInputs{dir + "/g.csv", dir + "/xs.csv", ""}, RatingOptions(), dir + "/out");
    ADD_FAILURE() << "no error for a stage below the bed";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("g.csv:3: stage h = 99.5"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(FileExists(dir + "/out/rating.json"));
}

// The conveyance exponent against closed forms: a rectangular channel's K is W (h - z0)^(5/3), a symmetric triangle's
// (h - z0)^(8/3) times a constant, so their log-log slopes are 5/3 and 8/3 exactly.
TEST(RatingStage, ConveyanceExponentOfARectangleAndATriangle) {
  auto profile = [](std::vector<std::pair<double, double>> sz) {
    std::vector<ProfilePoint> pts;
    for (const auto& [s, z] : sz) pts.push_back({s, Eigen::Vector3d(1000 + s, 2000, z)});
    return SectionProfile::FromPoints("test", pts, "test profile");
  };
  // vertical walls 3 m high, flat bed at 10 m, 8 m wide
  const SectionProfile rect = profile({{0, 13}, {0.0, 10}, {8, 10}, {8, 13}});
  EXPECT_NEAR(ConveyanceExponent(rect, 10.0, 10.2, 12.5), 5.0 / 3.0, 1e-9);
  const SectionProfile tri = profile({{0, 13}, {6, 10}, {12, 13}});
  EXPECT_NEAR(ConveyanceExponent(tri, 10.0, 10.2, 12.5), 8.0 / 3.0, 1e-9);
  // A trapezoid lies in between: 5/3 near its flat bed, rising towards 8/3 as the banks take over.
  const SectionProfile trap = profile({{0, 13}, {3, 10}, {9, 10}, {12, 13}});
  const double low = ConveyanceExponent(trap, 10.0, 10.01, 10.05), mid = ConveyanceExponent(trap, 10.0, 11.0, 11.5),
               high = ConveyanceExponent(trap, 10.0, 12.0, 12.9);
  EXPECT_GT(low, 5.0 / 3.0);
  EXPECT_LT(low, 1.68);
  EXPECT_GT(mid, low);
  EXPECT_GT(high, mid);
  EXPECT_LT(high, 8.0 / 3.0);
  EXPECT_THROW(ConveyanceExponent(rect, 10.0, 9.9, 12.0), InputError);
}

}  // namespace
}  // namespace rivermetry::discharge
