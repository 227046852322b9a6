#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/log.h"
#include "refraction/bed_filter.h"

namespace rivermetry {
namespace {

// A noisy horizontal bed at z = 99 (projected-CRS coordinates) plus dry points at z = 101.
PointCloud NoisyBed(size_t n_bed, size_t n_dry, double noise_m, std::vector<bool>* select) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 5.0);
  std::normal_distribution<double> g(0.0, noise_m);
  PointCloud c;
  for (size_t i = 0; i < n_bed; ++i) c.xyz.emplace_back(412000 + u(rng), 5654000 + u(rng), 99.0 + g(rng));
  for (size_t i = 0; i < n_dry; ++i) c.xyz.emplace_back(412000 + u(rng), 5654000 + u(rng), 101.0 + g(rng));
  select->assign(c.size(), false);
  for (size_t i = 0; i < n_bed; ++i) (*select)[i] = true;
  return c;
}

TEST(BedFilter, SmoothsTheBedRemovesOutliersAndNeverTouchesDryPoints) {
  std::vector<bool> select;
  PointCloud c = NoisyBed(10000, 500, 0.01, &select);
  // Outliers 0.5 m below the bed.
  for (int k = 0; k < 10; ++k) {
    c.xyz.emplace_back(412000.5 + 0.4 * k, 5654002.5, 98.5);
    select.push_back(true);
  }
  const PointCloud before = c;
  BedFilterOptions opt;
  opt.mls_radius_m = 0.2;
  const BedFilterReport rep = FilterBed(&c, &select, opt);
  EXPECT_EQ(rep.input, 10010u);
  EXPECT_GE(rep.sor_removed, 10u);
  EXPECT_LT(rep.sor_removed, 300u);
  EXPECT_EQ(rep.mls_input, rep.input - rep.sor_removed - rep.duplicates_removed);
  EXPECT_EQ(rep.mls_output + rep.mls_unfitted_kept, rep.mls_input);
  EXPECT_EQ(rep.output, rep.mls_input);
  ASSERT_EQ(c.size(), select.size());
  double sq = 0;
  size_t bed = 0, dry = 0;
  for (size_t i = 0; i < c.size(); ++i) {
    if (select[i]) {
      EXPECT_GT(c.xyz[i].z(), 98.9);  // every outlier is gone
      sq += (c.xyz[i].z() - 99.0) * (c.xyz[i].z() - 99.0);
      ++bed;
    } else {
      ++dry;
    }
  }
  EXPECT_EQ(dry, 500u);
  // The dry points are bit-identical and in their original order, after the bed points.
  for (size_t k = 0; k < 500; ++k) EXPECT_EQ(c.xyz[bed + k], before.xyz[10000 + k]);
  // MLS reduces the 1 cm noise substantially.
  EXPECT_LT(std::sqrt(sq / bed), 0.005);
  EXPECT_GT(rep.mls_median_shift_m, 0.0);
}

TEST(BedFilter, HandlesNonFiniteAndManyDuplicatesQuickly) {
  std::vector<bool> select;
  PointCloud c = NoisyBed(2000, 10, 0.005, &select);
  for (int k = 0; k < 20000; ++k) {
    c.xyz.emplace_back(412001.0, 5654001.0, 99.0);  // 20,000 identical points (PCL SOR is quadratic on these)
    select.push_back(true);
  }
  c.xyz.emplace_back(NAN, 0, 0);
  select.push_back(true);
  c.xyz.emplace_back(412001.0, INFINITY, 99.0);
  select.push_back(true);
  Timer t;
  BedFilterOptions opt;
  opt.mls_radius_m = 0.3;
  const BedFilterReport rep = FilterBed(&c, &select, opt);
  EXPECT_LT(t.Seconds(), 5.0);
  EXPECT_EQ(rep.non_finite_removed, 2u);
  EXPECT_EQ(rep.duplicates_removed, 19999u);
  for (const auto& p : c.xyz) EXPECT_TRUE(p.allFinite());
}

TEST(BedFilter, MlsUnfittedPointsAreCountedAndOptionallyRemoved) {
  std::vector<bool> select;
  PointCloud c = NoisyBed(3000, 0, 0.002, &select);
  // Isolated points far from the rest: MLS finds fewer than 3 neighbours.
  for (int k = 0; k < 5; ++k) {
    c.xyz.emplace_back(412100.0 + 10 * k, 5654100.0, 99.0);
    select.push_back(true);
  }
  BedFilterOptions opt;
  opt.sor = false;
  opt.mls_radius_m = 0.35;
  PointCloud kept = c;
  std::vector<bool> sel_kept = select;
  BedFilterReport rep = FilterBed(&kept, &sel_kept, opt);
  EXPECT_EQ(rep.mls_unfitted_kept, 5u);
  EXPECT_EQ(kept.size(), c.size());
  opt.mls_keep_unfitted = false;
  rep = FilterBed(&c, &select, opt);
  EXPECT_EQ(rep.mls_unfitted_removed, 5u);
  EXPECT_EQ(c.size(), 3000u);
  opt.mls_radius_m = -1;
  EXPECT_THROW(opt.Check(), InputError);
}

}  // namespace
}  // namespace rivermetry
