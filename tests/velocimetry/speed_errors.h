// Relative speed errors of the kept PTV velocities against a true surface-velocity field (tests only).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "velocimetry/ptv.h"

namespace rivermetry::testing {

struct SpeedErrors {
  double median = 1, p90 = 1;  // |speed - true speed| / true speed
  int n = 0;                   // kept velocities evaluated
};

// `truth(xy)` gives the true surface velocity (m/s) at a world position; points where it vanishes are skipped.
template <typename TrueVelocity>
SpeedErrors RelativeSpeedErrors(const PtvResult& r, const TrueVelocity& truth) {
  std::vector<double> e;
  for (const auto& v : r.velocities) {
    if (!v.rejected_by.empty()) continue;
    const double t = Eigen::Vector2d(truth(Eigen::Vector2d(v.center_in_world.head<2>()))).norm();
    if (t < 1e-6) continue;
    e.push_back(std::abs(v.speed_m_s - t) / t);
  }
  SpeedErrors out;
  out.n = int(e.size());
  if (e.empty()) return out;
  std::sort(e.begin(), e.end());
  out.median = e[e.size() / 2];
  out.p90 = e[size_t(0.9 * (e.size() - 1))];
  return out;
}

}  // namespace rivermetry::testing
