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

}  // namespace rivermetry
