// The virtual river's true bed/bank surface as a mesh around the reach (0.25 m grid, s from -10 m, n from -10 m
// to +10 m), the surface a survey's mesh stands for: the video tests and benchmarks clip it at the water level
// for their search masks. Test support (testing/): no library includes it.
#pragma once

#include <Eigen/Core>

#include "core/point_cloud.h"
#include "simulation/scene.h"

namespace rivermetry::testing {

inline TriangleMesh VirtualRiverBedMesh(const VirtualRiver& river) {
  TriangleMesh m;
  const int ns = 241, nn = 81;
  for (int j = 0; j < nn; ++j)
    for (int i = 0; i < ns; ++i) {
      const Eigen::Vector2d en = river.FromRiver(-10 + 0.25 * i, -10 + 0.25 * j);
      m.vertices.emplace_back(en.x(), en.y(), river.BedElevation(en.x(), en.y()));
    }
  for (int j = 0; j + 1 < nn; ++j)
    for (int i = 0; i + 1 < ns; ++i) {
      const int a = j * ns + i;
      m.faces.emplace_back(a, a + 1, a + ns + 1);
      m.faces.emplace_back(a, a + ns + 1, a + ns);
    }
  return m;
}

}  // namespace rivermetry::testing
