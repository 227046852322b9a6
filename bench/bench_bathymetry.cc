// Bathymetry benchmark: DEM + mesh from 5 million points, and cutting sections through a mesh of about
// one million faces (slicer built once, then many cuts). Prints its figures; not a unit test.
//   bench_bathymetry [points=5000000] [cell_m=0.1]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <random>

#include "bathymetry/mesh_section.h"
#include "bathymetry/section.h"
#include "bathymetry/surface.h"
#include "core/log.h"

using namespace rivermetry;

// Process CPU seconds (wall time is inflated when the machine is shared).
static double Cpu() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

int main(int argc, char** argv) {
  const size_t n = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 5000000;
  const double cell = argc > 2 ? std::atof(argv[2]) : 0.1;
  SetLogLevel(LogLevel::kWarning);
  // A 100 m x 50 m reach at UTM coordinates: a meandering trapezoidal channel with banks and micro-relief.
  const double x0 = 412000, y0 = 5654000;
  auto bed = [](double x, double y) {
    const double axis = 25 + 6 * std::sin(x / 15.0);
    const double c = std::abs(y - axis);
    const double z = c < 3 ? 99.0 + 0.05 * c * c : c < 6 ? 99.45 + 0.4 * (c - 3) : 100.65 + 0.02 * (c - 6);
    return z + 0.02 * std::sin(3 * x) * std::cos(2 * y);
  };
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> ux(0, 100), uy(0, 50);
  std::normal_distribution<double> noise(0, 0.005);
  Timer t;
  PointCloud cloud;
  cloud.xyz.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const double x = ux(rng), y = uy(rng);
    cloud.xyz.emplace_back(x0 + x, y0 + y, bed(x, y) + noise(rng));
  }
  std::printf("generated %zu points in %.2f s\n", n, t.Seconds());

  DemOptions dopt;
  dopt.cell_size_m = cell;
  dopt.epsg = 32633;
  DemReport drep;
  t.Restart();
  double c0 = Cpu();
  const Dem dem = BuildDem(cloud, dopt, &drep);
  const double t_dem = t.Seconds(), c_dem = Cpu() - c0;
  std::printf("DEM (median, %.2f m cells): %d x %d = %zu cells measured, %zu filled, in %.2f s wall, %.2f s CPU\n",
              cell, dem.cols, dem.rows, drep.cells_measured, drep.cells_filled, t_dem, c_dem);
  TinReport trep;
  t.Restart();
  c0 = Cpu();
  const TriangleMesh mesh = MeshFromDem(dem, {}, &trep);
  const double t_mesh = t.Seconds(), c_mesh = Cpu() - c0;
  std::printf("mesh (CGAL 2.5D Delaunay of the DEM cells): %zu vertices, %zu faces in %.2f s wall, %.2f s CPU\n",
              trep.vertices, trep.faces, t_mesh, c_mesh);
  std::printf("DEM + mesh from %zu points: %.2f s wall, %.2f s CPU\n", n, t_dem + t_mesh, c_dem + c_mesh);

  t.Restart();
  c0 = Cpu();
  MeshSectionCutter cutter(mesh);
  const double t_build = t.Seconds(), c_build = Cpu() - c0;
  std::printf("section cutter (CGAL slicer + AABB tree) on %zu faces: built in %.3f s wall, %.3f s CPU\n",
              cutter.faces(), t_build, c_build);
  const int cuts = 50;
  double area_sum = 0;
  size_t points = 0;
  t.Restart();
  c0 = Cpu();
  for (int k = 0; k < cuts; ++k) {
    const double x = 2 + 96.0 * k / (cuts - 1);
    ProfileLine line;
    line.name = "xs" + std::to_string(k);
    line.start_in_world = {x0 + x, y0 + 0.5};
    line.end_in_world = {x0 + x + 3, y0 + 49.5};
    const Profile p = cutter.Cut(line);
    points += p.points.size();
    area_sum += WettedArea(p, 100.2);
  }
  const double t_cut = t.Seconds(), c_cut = Cpu() - c0;
  std::printf("cut %d sections (49 m each, %zu profile points in all): %.2f ms wall, %.2f ms CPU per section "
              "(mean area %.3f m2)\n",
              cuts, points, 1000 * t_cut / cuts, 1000 * c_cut / cuts, area_sum / cuts);
  std::printf("first section incl. building the cutter: %.3f s\n", t_build + t_cut / cuts);
  std::printf("peak memory %.0f MiB\n", PeakMemoryMiB());
  return 0;
}
