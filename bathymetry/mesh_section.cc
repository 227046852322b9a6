// Mesh cross sections (CGAL Polygon_mesh_slicer) and ray casting (CGAL AABB tree of faces).
// The only TU of the module with the slicer and AABB headers.
#include "bathymetry/mesh_section.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_slicer.h>
#include <CGAL/Surface_mesh.h>

#include "core/error.h"
#include "core/log.h"

namespace rivermetry {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh = CGAL::Surface_mesh<K::Point_3>;
using Slicer = CGAL::Polygon_mesh_slicer<Mesh, K>;
using FacePrimitive = CGAL::AABB_face_graph_triangle_primitive<Mesh>;
using FaceTree = CGAL::AABB_tree<CGAL::AABB_traits<K, FacePrimitive>>;

// Builds a CGAL mesh in the local frame; returns the number of faces CGAL refused (non-manifold).
size_t BuildCgalMesh(const TriangleMesh& in, const LocalFrame& frame, Mesh* out) {
  std::vector<Mesh::Vertex_index> v;
  v.reserve(in.vertices.size());
  for (const auto& p : in.vertices) {
    const Eigen::Vector3d q = frame.ToLocal(p);
    v.push_back(out->add_vertex(K::Point_3(q.x(), q.y(), q.z())));
  }
  size_t rejected = 0;
  for (const auto& f : in.faces) {
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2] ||
        out->add_face(v[f[0]], v[f[1]], v[f[2]]) == Mesh::null_face())
      ++rejected;
  }
  return rejected;
}

LocalFrame FrameOf(const TriangleMesh& mesh) { return LocalFrame::AroundPoints(mesh.vertices, 100.0); }

struct StationPoint {
  double s, z;
  Eigen::Vector3d p;  // local
};

}  // namespace

void SectionCutOptions::Check() const {
  RM_CHECK_OPTION(std::isfinite(max_join_distance_m) && max_join_distance_m >= 0, "max_join_distance_m",
                  max_join_distance_m);
  RM_CHECK_OPTION(std::isfinite(min_end_gap_m) && min_end_gap_m >= 0, "min_end_gap_m", min_end_gap_m);
}

struct MeshSectionCutter::Impl {
  LocalFrame frame;
  Mesh mesh;
  std::unique_ptr<Slicer> slicer;
  size_t rejected = 0;
  double build_seconds = 0;
};

MeshSectionCutter::MeshSectionCutter(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>()) {
  mesh.Check("section mesh");
  if (mesh.faces.empty()) ThrowInput("section mesh: the mesh has no faces");
  const Timer timer;
  impl_->frame = FrameOf(mesh);
  impl_->rejected = BuildCgalMesh(mesh, impl_->frame, &impl_->mesh);
  if (impl_->mesh.number_of_faces() == 0)
    ThrowInput("section mesh: CGAL accepted none of the {} faces (degenerate or non-manifold)", mesh.faces.size());
  if (impl_->rejected > 0)
    LogWarning("section mesh: {} of {} faces are degenerate or non-manifold and were left out", impl_->rejected,
               mesh.faces.size());
  impl_->slicer = std::make_unique<Slicer>(impl_->mesh);  // builds the AABB tree of edges once
  impl_->build_seconds = timer.Seconds();
}

MeshSectionCutter::~MeshSectionCutter() = default;
size_t MeshSectionCutter::faces() const { return impl_->mesh.number_of_faces(); }
size_t MeshSectionCutter::rejected_faces() const { return impl_->rejected; }
double MeshSectionCutter::build_seconds() const { return impl_->build_seconds; }

Profile MeshSectionCutter::Cut(const ProfileLine& line, const SectionCutOptions& options,
                               SectionCutReport* report) const {
  options.Check();
  const Timer timer;
  const double L = line.length_m();
  if (!(L > 0) || !line.start_in_world.allFinite() || !line.end_in_world.allFinite())
    ThrowInput("section '{}': the line has zero length or non-finite end points", line.name);
  const Eigen::Vector2d u = line.direction();
  const Eigen::Vector2d n(-u.y(), u.x());
  const Eigen::Vector3d p0 = impl_->frame.ToLocal(Eigen::Vector3d(line.start_in_world.x(), line.start_in_world.y(), 0.0));
  const Eigen::Vector2d p0xy = p0.head<2>();
  const K::Plane_3 plane(n.x(), n.y(), 0.0, -(n.dot(p0xy)));
  std::vector<std::vector<K::Point_3>> polylines;
  (*impl_->slicer)(plane, std::back_inserter(polylines));

  SectionCutReport rep;
  rep.polylines = polylines.size();
  // Clip each polyline to stations [0, L] and orient it by increasing station.
  std::vector<std::vector<StationPoint>> pieces;
  auto station = [&](const K::Point_3& q) { return (Eigen::Vector2d(q.x(), q.y()) - p0xy).dot(u); };
  for (const auto& pl : polylines) {
    std::vector<StationPoint> cur;
    auto flush = [&]() {
      if (cur.size() >= 2) pieces.push_back(cur);
      cur.clear();
    };
    for (size_t i = 0; i < pl.size(); ++i) {
      const StationPoint sp{station(pl[i]), pl[i].z(), Eigen::Vector3d(pl[i].x(), pl[i].y(), pl[i].z())};
      const bool inside = sp.s >= 0 && sp.s <= L;
      if (i > 0) {
        const StationPoint prev{station(pl[i - 1]), pl[i - 1].z(),
                                Eigen::Vector3d(pl[i - 1].x(), pl[i - 1].y(), pl[i - 1].z())};
        for (double bound : {0.0, L}) {  // crossings of the end stations between prev and sp
          if ((prev.s - bound) * (sp.s - bound) < 0) {
            const double t = (bound - prev.s) / (sp.s - prev.s);
            const Eigen::Vector3d q = prev.p + t * (sp.p - prev.p);
            const bool entering = !(prev.s >= 0 && prev.s <= L);
            if (!entering) {
              cur.push_back({bound, q.z(), q});
              flush();
            } else {
              cur.push_back({bound, q.z(), q});
            }
          }
        }
      }
      if (inside) {
        if (cur.empty() || std::abs(cur.back().s - sp.s) > 1e-12 || std::abs(cur.back().z - sp.z) > 1e-12)
          cur.push_back(sp);
      } else {
        flush();
      }
    }
    flush();
  }
  for (auto& pc : pieces) {
    if (pc.front().s > pc.back().s) std::reverse(pc.begin(), pc.end());
    for (size_t i = 1; i < pc.size(); ++i)
      if (pc[i].s < pc[i - 1].s - 1e-9) {
        rep.overlapping_pieces = true;
        std::stable_sort(pc.begin(), pc.end(), [](const StationPoint& a, const StationPoint& b) { return a.s < b.s; });
        break;
      }
  }
  std::sort(pieces.begin(), pieces.end(), [](const auto& a, const auto& b) { return a.front().s < b.front().s; });

  Profile prof;
  prof.line = line;
  prof.source = "mesh";
  auto push = [&](const StationPoint& sp) {
    const Eigen::Vector3d w = impl_->frame.ToWorld(sp.p);
    prof.points.push_back({sp.s, w});
  };
  for (const auto& pc : pieces) {
    if (prof.points.empty()) {
      if (pc.front().s > options.min_end_gap_m) prof.gaps.push_back({0.0, pc.front().s});
      for (const auto& sp : pc) push(sp);
      continue;
    }
    const double last = prof.points.back().station_m;
    size_t start = 0;
    if (pc.front().s > last + options.max_join_distance_m) {
      prof.gaps.push_back({last, pc.front().s});
    } else if (pc.front().s < last - options.max_join_distance_m) {
      rep.overlapping_pieces = true;  // keep only the part beyond what we have
      while (start < pc.size() && pc[start].s <= last) ++start;
    } else {
      start = 1;  // joins the previous piece: skip the shared point
    }
    for (size_t i = start; i < pc.size(); ++i) push(pc[i]);
  }
  if (prof.points.empty()) {
    prof.gaps.push_back({0.0, L});
  } else if (prof.points.back().station_m < L - options.min_end_gap_m) {
    prof.gaps.push_back({prof.points.back().station_m, L});
  }
  if (rep.overlapping_pieces)
    LogWarning("section '{}': the mesh folds over along the line (not a height field); the upper part may be mixed in",
               line.name);
  rep.points = prof.points.size();
  rep.gaps = prof.gaps.size();
  for (const auto& g : prof.gaps) rep.gap_length_m += g.to_station_m - g.from_station_m;
  rep.seconds = timer.Seconds();
  if (report) *report = rep;
  return prof;
}

// ---- Ray caster ------------------------------------------------------------------------------------------

struct MeshRayCaster::Impl {
  LocalFrame frame;
  Mesh mesh;
  std::unique_ptr<FaceTree> tree;
};

MeshRayCaster::MeshRayCaster(const TriangleMesh& mesh) : impl_(std::make_unique<Impl>()) {
  mesh.Check("ray-cast mesh");
  if (mesh.faces.empty()) ThrowInput("ray-cast mesh: the mesh has no faces");
  impl_->frame = FrameOf(mesh);
  BuildCgalMesh(mesh, impl_->frame, &impl_->mesh);
  impl_->tree = std::make_unique<FaceTree>(faces(impl_->mesh).first, faces(impl_->mesh).second, impl_->mesh);
  impl_->tree->build();
}

MeshRayCaster::~MeshRayCaster() = default;

bool MeshRayCaster::Intersect(const Ray& ray, double max_distance_m, Eigen::Vector3d* out) const {
  const Eigen::Vector3d o = impl_->frame.ToLocal(ray.origin);
  const K::Ray_3 r(K::Point_3(o.x(), o.y(), o.z()), K::Vector_3(ray.direction.x(), ray.direction.y(), ray.direction.z()));
  const auto hit = impl_->tree->first_intersection(r);
  if (!hit) return false;
  Eigen::Vector3d q;
  if (const K::Point_3* p = boost::get<K::Point_3>(&hit->first)) {
    q = Eigen::Vector3d(p->x(), p->y(), p->z());
  } else if (const K::Segment_3* s = boost::get<K::Segment_3>(&hit->first)) {
    const K::Point_3& a = s->source();
    const K::Point_3& b = s->target();
    const Eigen::Vector3d qa(a.x(), a.y(), a.z()), qb(b.x(), b.y(), b.z());
    q = (qa - o).norm() < (qb - o).norm() ? qa : qb;
  } else {
    return false;
  }
  if ((q - o).norm() > max_distance_m) return false;
  *out = impl_->frame.ToWorld(q);
  return true;
}

}  // namespace rivermetry
