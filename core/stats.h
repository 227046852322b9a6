// Small order statistics shared by the stages.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace rivermetry {

// Median (mean of the two middle values for an even count); NaN for an empty set.
inline double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t n = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + n, v.end());
  const double hi = v[n];
  if (v.size() % 2) return hi;
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + n));
}

// Median absolute deviation from the median; NaN for an empty set.
inline double MedianAbsoluteDeviation(const std::vector<double>& v) {
  const double m = Median(v);
  std::vector<double> d;
  d.reserve(v.size());
  for (double x : v) d.push_back(std::abs(x - m));
  return Median(d);
}

// Quantile q in [0, 1] by linear interpolation between order statistics (Hyndman & Fan type 7, the default
// of R and NumPy): position q (n - 1) in the sorted values, so q = 0 is the minimum, q = 1 the maximum and
// q = 0.5 the median. q outside [0, 1] is clamped. Empty input: NaN (callers with possibly empty input must
// check, e.g. with std::isnan, or test for emptiness first). O(n) (selection, no full sort).
inline double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  q = std::clamp(q, 0.0, 1.0);
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(std::floor(pos)));
  const double f = pos - static_cast<double>(i);
  std::nth_element(v.begin(), v.begin() + i, v.end());
  const double lo = v[i];
  if (i + 1 >= v.size() || f == 0.0) return lo;
  const double hi = *std::min_element(v.begin() + i + 1, v.end());
  return lo + f * (hi - lo);
}

// Same for values already sorted in increasing order (no copy); NaN for an empty vector.
inline double QuantileOfSorted(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return std::numeric_limits<double>::quiet_NaN();
  q = std::clamp(q, 0.0, 1.0);
  const double pos = q * static_cast<double>(sorted.size() - 1);
  const size_t i = std::min(sorted.size() - 1, static_cast<size_t>(std::floor(pos)));
  const double f = pos - static_cast<double>(i);
  if (i + 1 >= sorted.size() || f == 0.0) return sorted[i];
  return sorted[i] + f * (sorted[i + 1] - sorted[i]);
}

// The order statistic at q in [0, 1]: the k-th smallest value with k = floor(q (n - 1)), a member of the set
// (no interpolation; dense matching's robust depth and residual bounds use it). q outside [0, 1] is clamped.
// Empty input: NaN. O(n).
inline double OrderStatistic(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  q = std::clamp(q, 0.0, 1.0);
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

}  // namespace rivermetry
