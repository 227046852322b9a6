#include "core/point_cloud.h"

#include <cmath>

#include "core/error.h"

namespace rivermetry {

void PointCloud::CheckConsistent() const {
  const size_t n = xyz.size();
  auto chk = [&](size_t m, const char* name) {
    if (m != 0 && m != n) ThrowProcessing("point cloud attribute '{}' has {} entries for {} points", name, m, n);
  };
  chk(rgb.size(), "rgb");
  chk(normals.size(), "normals");
  chk(classification.size(), "classification");
  chk(observations.size(), "observations");
  for (const auto& [name, v] : scalars) chk(v.size(), name.c_str());
}

void PointCloud::CheckFinite(const std::string& what) const {
  for (size_t i = 0; i < xyz.size(); ++i)
    if (!xyz[i].allFinite())
      ThrowInput("{}: point {} has a non-finite coordinate ({}, {}, {})", what, i, xyz[i].x(), xyz[i].y(), xyz[i].z());
}

PointCloud PointCloud::Select(const std::vector<bool>& keep) const {
  CheckConsistent();
  RM_CHECK(keep.size() == xyz.size());
  PointCloud out;
  for (const auto& [name, v] : scalars) out.scalars[name];
  for (size_t i = 0; i < xyz.size(); ++i) {
    if (!keep[i]) continue;
    out.xyz.push_back(xyz[i]);
    if (HasRgb()) out.rgb.push_back(rgb[i]);
    if (HasNormals()) out.normals.push_back(normals[i]);
    if (HasClassification()) out.classification.push_back(classification[i]);
    if (HasObservations()) out.observations.push_back(observations[i]);
    for (const auto& [name, v] : scalars) out.scalars[name].push_back(v[i]);
  }
  return out;
}

void PointCloud::Append(const PointCloud& o) {
  CheckConsistent();
  o.CheckConsistent();
  const bool first = xyz.empty();
  auto merge = [&](auto& mine, const auto& theirs) {
    if ((first || !mine.empty()) && !theirs.empty()) mine.insert(mine.end(), theirs.begin(), theirs.end());
    else mine.clear();
  };
  merge(rgb, o.rgb);
  merge(normals, o.normals);
  merge(classification, o.classification);
  merge(observations, o.observations);
  for (auto it = scalars.begin(); it != scalars.end();) {
    auto jt = o.scalars.find(it->first);
    if (jt == o.scalars.end()) { it = scalars.erase(it); continue; }
    it->second.insert(it->second.end(), jt->second.begin(), jt->second.end());
    ++it;
  }
  if (first) scalars = o.scalars;
  xyz.insert(xyz.end(), o.xyz.begin(), o.xyz.end());
}

void PointCloud::Reserve(size_t n) { xyz.reserve(n); }

bool PointCloud::Bounds(Eigen::Vector3d* lo, Eigen::Vector3d* hi) const {
  if (xyz.empty()) return false;
  *lo = *hi = xyz[0];
  for (const auto& p : xyz) {
    *lo = lo->cwiseMin(p);
    *hi = hi->cwiseMax(p);
  }
  return true;
}

void TriangleMesh::Check(const std::string& what) const {
  for (size_t i = 0; i < vertices.size(); ++i)
    if (!vertices[i].allFinite()) ThrowInput("{}: vertex {} is not finite", what, i);
  const int n = static_cast<int>(vertices.size());
  for (size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k)
      if (faces[f][k] < 0 || faces[f][k] >= n)
        ThrowInput("{}: face {} refers to vertex {} but there are {} vertices", what, f, faces[f][k], n);
  if (!vertex_rgb.empty() && vertex_rgb.size() != vertices.size())
    ThrowInput("{}: {} vertex colours for {} vertices", what, vertex_rgb.size(), vertices.size());
}

LocalFrame LocalFrame::AroundPoints(const std::vector<Eigen::Vector3d>& points, double round_m) {
  LocalFrame f;
  if (points.empty()) return f;
  Eigen::Vector3d lo = points[0], hi = points[0];
  for (const auto& p : points) {
    if (!p.allFinite()) continue;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d c = 0.5 * (lo + hi);
  for (int k = 0; k < 3; ++k) f.origin[k] = std::round(c[k] / round_m) * round_m;
  return f;
}

}  // namespace rivermetry
