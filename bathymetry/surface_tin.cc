// 2.5D Delaunay meshes (CGAL). The only TU of the module with CGAL's triangulation headers.
#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Projection_traits_xy_3.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include "bathymetry/surface.h"
#include "core/error.h"
#include "core/log.h"

namespace rivermetry {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Gt = CGAL::Projection_traits_xy_3<K>;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<uint32_t, Gt>;
using Tds = CGAL::Triangulation_data_structure_2<Vb>;
using Delaunay = CGAL::Delaunay_triangulation_2<Gt, Tds>;

// Triangulates points given in a local frame (origin subtracted); returns the mesh in world coordinates.
TriangleMesh Triangulate(const std::vector<Eigen::Vector3d>& local, const Eigen::Vector3d& origin, double max_edge_m,
                         TinReport* report) {
  const Timer timer;
  std::vector<std::pair<K::Point_3, uint32_t>> in;
  in.reserve(local.size());
  for (size_t i = 0; i < local.size(); ++i)
    in.emplace_back(K::Point_3(local[i].x(), local[i].y(), local[i].z()), static_cast<uint32_t>(i));
  Delaunay dt;
  dt.insert(in.begin(), in.end());
  // Re-index the vertices actually in the triangulation (duplicates in plan are merged).
  TriangleMesh mesh;
  std::vector<int> index(local.size(), -1);
  for (auto v = dt.finite_vertices_begin(); v != dt.finite_vertices_end(); ++v) {
    index[v->info()] = static_cast<int>(mesh.vertices.size());
    mesh.vertices.push_back(local[v->info()] + origin);
  }
  TinReport rep;
  const double max2 = max_edge_m * max_edge_m;
  for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
    const uint32_t a = f->vertex(0)->info(), b = f->vertex(1)->info(), c = f->vertex(2)->info();
    auto d2 = [&](uint32_t i, uint32_t j) { return (local[i] - local[j]).head<2>().squaredNorm(); };
    if (d2(a, b) > max2 || d2(b, c) > max2 || d2(c, a) > max2) {
      ++rep.faces_dropped_long_edge;
      continue;
    }
    mesh.faces.emplace_back(index[a], index[b], index[c]);  // counter-clockwise seen from above
  }
  rep.vertices = mesh.vertices.size();
  rep.faces = mesh.faces.size();
  rep.seconds = timer.Seconds();
  if (report) *report = rep;
  return mesh;
}

}  // namespace

TriangleMesh MeshFromDem(const Dem& dem, const TinOptions& options, TinReport* report) {
  options.Check();
  if (dem.cols <= 0 || dem.rows <= 0) ThrowInput("mesh from DEM: the DEM is empty");
  const Eigen::Vector3d origin(std::round(dem.x_min), std::round(dem.y_max), 0.0);
  std::vector<Eigen::Vector3d> local;
  for (int r = 0; r < dem.rows; ++r)
    for (int c = 0; c < dem.cols; ++c)
      if (dem.Valid(c, r))
        local.emplace_back(dem.CellCenterX(c) - origin.x(), dem.CellCenterY(r) - origin.y(), dem.z[dem.Index(c, r)]);
  if (local.size() < 3) ThrowProcessing("mesh from DEM: only {} valid cells, need 3", local.size());
  return Triangulate(local, origin, options.max_edge_cells * dem.cell_size_m * (1 + 1e-9), report);
}

TriangleMesh MeshFromPoints(const std::vector<Eigen::Vector3d>& points, const TinOptions& options,
                            TinReport* report) {
  options.Check();
  if (points.size() < 3) ThrowInput("mesh from points: need at least 3 points (have {})", points.size());
  Eigen::Vector3d lo = points[0], hi = points[0];
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) ThrowInput("mesh from points: point {} is not finite", i);
    lo = lo.cwiseMin(points[i]);
    hi = hi.cwiseMax(points[i]);
  }
  const Eigen::Vector3d origin(std::round(0.5 * (lo.x() + hi.x())), std::round(0.5 * (lo.y() + hi.y())), 0.0);
  std::vector<Eigen::Vector3d> local(points.size());
  for (size_t i = 0; i < points.size(); ++i) local[i] = points[i] - origin;
  return Triangulate(local, origin, options.max_edge_m, report);
}

}  // namespace rivermetry
