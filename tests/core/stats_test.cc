#include "core/stats.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/constants.h"

namespace rivermetry {
namespace {

TEST(Quantile, EmptyInputIsNaN) {
  EXPECT_TRUE(std::isnan(Quantile({}, 0.5)));
  EXPECT_TRUE(std::isnan(QuantileOfSorted({}, 0.5)));
  EXPECT_TRUE(std::isnan(Median({})));
}

TEST(Quantile, InterpolatesBetweenOrderStatistics) {
  const std::vector<double> v = {4, 1, 3, 2};  // sorted 1 2 3 4, positions q * 3
  EXPECT_DOUBLE_EQ(Quantile(v, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(Quantile(v, 1.0), 4.0);
  EXPECT_DOUBLE_EQ(Quantile(v, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(Quantile(v, 0.1), 1.3);
  EXPECT_DOUBLE_EQ(Quantile(v, -1.0), 1.0);  // clamped
  EXPECT_DOUBLE_EQ(Quantile(v, 2.0), 4.0);
  EXPECT_DOUBLE_EQ(Quantile({7.5}, 0.9), 7.5);
  EXPECT_DOUBLE_EQ(Quantile(v, 0.5), Median(v));
}

TEST(Quantile, SelectionAgreesWithTheSortedVersion) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n01;
  std::vector<double> v(101);
  for (double& x : v) x = n01(rng);
  std::vector<double> sorted = v;
  std::sort(sorted.begin(), sorted.end());
  for (double q : {0.0, 0.02, 0.1, 0.25, 0.5, 0.77, 0.975, 1.0})
    EXPECT_DOUBLE_EQ(Quantile(v, q), QuantileOfSorted(sorted, q)) << q;
}

TEST(OrderStatistic, IsAMemberOfTheSetWithoutInterpolation) {
  EXPECT_EQ(OrderStatistic({5, 1, 4, 2, 3}, 0.5), 3);
  EXPECT_EQ(OrderStatistic({5, 1, 4, 2, 3}, 0.02), 1);
  EXPECT_EQ(OrderStatistic({5, 1, 4, 2, 3}, 0.98), 4);  // floor(0.98 * 4) = 3: the 4th smallest
  EXPECT_EQ(OrderStatistic({5, 1, 4, 2, 3}, 1.0), 5);
  EXPECT_EQ(OrderStatistic({5, 1, 4, 2, 3}, 2.0), 5);   // clamped
  EXPECT_TRUE(std::isnan(OrderStatistic({}, 0.5)));
  EXPECT_DOUBLE_EQ(Quantile({5, 1, 4, 2, 3}, 0.98), 4.92);  // the interpolating quantile differs
}

TEST(Pi, DegreeConversionsRoundTrip) {
  EXPECT_DOUBLE_EQ(kPi, std::acos(-1.0));
  EXPECT_DOUBLE_EQ(180.0 * kDegToRad, kPi);
  EXPECT_DOUBLE_EQ(kPi * kRadToDeg, 180.0);
}

}  // namespace
}  // namespace rivermetry
