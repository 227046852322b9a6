// The discharge through the river-frame line at station s by the trapezoid rule over n of alpha * u_s * depth:
// independent of the library's Gauss rules, for the scene and stage tests.
#pragma once

#include <Eigen/Core>

#include "simulation/scene.h"

namespace rivermetry::testing {

inline double TrapezoidDischarge(const VirtualRiver& river, double s, int n_samples) {
  double n_lo, n_hi;
  river.WaterEdges(s, &n_lo, &n_hi);
  double sum = 0.0;
  const double h = (n_hi - n_lo) / n_samples;
  for (int i = 0; i <= n_samples; ++i) {
    const double n = n_lo + i * h;
    const Eigen::Vector2d en = river.FromRiver(s, n);
    const double f = river.VelocityCoefficient() * river.Depth(en.x(), en.y()) * river.SurfaceVelocityRiver(s, n).x();
    sum += (i == 0 || i == n_samples ? 0.5 : 1.0) * f;
  }
  return sum * h;
}

}  // namespace rivermetry::testing
