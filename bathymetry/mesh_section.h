// Cutting cross sections from a surface mesh, and casting rays onto it (CGAL in mesh_section.cc only).
//
// MeshSectionCutter builds CGAL's Polygon_mesh_slicer and its AABB tree of edges ONCE for a mesh, then
// cuts any number of section lines (PITFALLS: 2 M triangles take ~0.7 s to build, ~15 ms per slice).
// A cut intersects the mesh with the vertical plane through the line, keeps the part between the end
// points (stations 0 .. length) and orders it by station. Where the cut is interrupted (the line crosses
// a hole or leaves the mesh, including before the first and after the last surface point) a gap is
// recorded in Profile::gaps and never bridged.
//
// MeshRayCaster finds the first intersection of a ray with the mesh (AABB tree of faces), used to
// intersect single water-line rays with the dry-bank surface.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "bathymetry/section.h"
#include "core/geometry.h"
#include "core/point_cloud.h"
#include "core/options.h"

namespace rivermetry {

struct SectionCutOptions {
  // Pieces of the cut farther apart than this (in station) are separated by a gap (m).
  double max_join_distance_m = 1e-4;
  // Gaps shorter than this at the line's ends are ignored (the line ends a hair outside the mesh) (m).
  double min_end_gap_m = 1e-4;
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (bathymetry/options.cc).
void DescribeOptions(OptionGroup g, SectionCutOptions& o);

struct SectionCutReport {
  size_t polylines = 0;         // pieces returned by the slicer
  size_t points = 0;            // profile points kept between the end points
  size_t gaps = 0;
  double gap_length_m = 0.0;
  bool overlapping_pieces = false;  // the surface folds over (not a height field) along the line
  double seconds = 0.0;
};

class MeshSectionCutter {
 public:
  // Throws InputError for an empty/invalid mesh. Faces CGAL cannot add (non-manifold) are counted.
  explicit MeshSectionCutter(const TriangleMesh& mesh);
  ~MeshSectionCutter();
  MeshSectionCutter(const MeshSectionCutter&) = delete;
  MeshSectionCutter& operator=(const MeshSectionCutter&) = delete;

  // The profile along `line` (InputError for a zero-length line). A line that misses the mesh gives a
  // profile with no points and one gap over the whole line (check profile.points.size() >= 2).
  Profile Cut(const ProfileLine& line, const SectionCutOptions& options = {}, SectionCutReport* report = nullptr) const;

  size_t faces() const;
  size_t rejected_faces() const;  // faces dropped when building the CGAL mesh (non-manifold)
  double build_seconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class MeshRayCaster {
 public:
  explicit MeshRayCaster(const TriangleMesh& mesh);
  ~MeshRayCaster();
  MeshRayCaster(const MeshRayCaster&) = delete;
  MeshRayCaster& operator=(const MeshRayCaster&) = delete;
  // First hit in front of the ray origin within max_distance_m; false when the ray misses.
  bool Intersect(const Ray& ray_in_world, double max_distance_m, Eigen::Vector3d* point_in_world) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rivermetry
