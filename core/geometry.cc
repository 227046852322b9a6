#include "core/geometry.h"

#include <cmath>
#include <limits>

#include <Eigen/Dense>
#include <Eigen/SVD>

#include "core/camera.h"

namespace rivermetry {

Rigid3d operator*(const Rigid3d& a, const Rigid3d& b) {
  return {a.rotation * b.rotation, a.rotation * b.translation + a.translation};
}

Sim3d Sim3d::Inverse() const {
  Sim3d inv;
  inv.scale = 1.0 / scale;
  inv.rotation = rotation.conjugate();
  inv.translation = -(inv.scale * (inv.rotation * translation));
  return inv;
}

Rigid3d Sim3d::TransformPose(const Rigid3d& cam_from_old) const {
  // x_cam = R_c x_old + t_c ; x_old = (R^T (x_new - t)) / s
  // x_cam = R_c R^T x_new / s - R_c R^T t / s + t_c ; multiply by s for a rigid transform of scaled units.
  const Eigen::Quaterniond q = cam_from_old.rotation * rotation.conjugate();
  const Eigen::Vector3d t = scale * cam_from_old.translation - (q * translation);
  return {q, t};
}

bool EstimateSim3d(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst, Sim3d* out) {
  if (src.size() != dst.size() || src.size() < 3) return false;
  const int n = static_cast<int>(src.size());
  Eigen::Matrix3Xd A(3, n), B(3, n);
  for (int i = 0; i < n; ++i) {
    A.col(i) = src[i];
    B.col(i) = dst[i];
  }
  // Degeneracy: the second singular value of the centred source must not vanish (collinear points).
  const Eigen::Vector3d ca = A.rowwise().mean();
  const Eigen::Matrix3Xd Ac = A.colwise() - ca;
  Eigen::JacobiSVD<Eigen::Matrix3Xd> svd(Ac);
  const Eigen::Vector3d sv = svd.singularValues();
  if (!(sv(0) > 0) || sv(1) < 1e-9 * sv(0)) return false;
  const Eigen::Matrix4d T = Eigen::umeyama(A, B, true);
  if (!T.allFinite()) return false;
  const Eigen::Matrix3d sR = T.topLeftCorner<3, 3>();
  const double s = std::cbrt(sR.determinant());
  if (!(s > 0)) return false;
  out->scale = s;
  out->rotation = Eigen::Quaterniond(sR / s).normalized();
  out->translation = T.topRightCorner<3, 1>();
  return true;
}

Eigen::Vector3d CameraCenterInWorld(const Rigid3d& cam_from_world) {
  return -(cam_from_world.rotation.conjugate() * cam_from_world.translation);
}

Ray PixelRayInWorld(const Camera& camera, const Rigid3d& cam_from_world, const Eigen::Vector2d& pixel) {
  Ray r;
  r.origin = CameraCenterInWorld(cam_from_world);
  r.direction = (cam_from_world.rotation.conjugate() * camera.PixelToRay(pixel)).normalized();
  return r;
}

RayPlaneHit IntersectRayPlane(const Ray& ray, const Plane& plane, double min_cos) {
  RayPlaneHit hit;
  const Eigen::Vector3d dir = ray.direction.normalized();
  const double denom = plane.normal.dot(dir);
  hit.incidence_angle_rad = std::acos(std::min(1.0, std::abs(denom)));
  if (!(std::abs(denom) >= min_cos)) {
    hit.status = RayPlaneStatus::kParallel;
    return hit;
  }
  hit.t = (plane.d - plane.normal.dot(ray.origin)) / denom;
  hit.point = ray.origin + hit.t * dir;
  hit.status = hit.t >= 0 ? RayPlaneStatus::kHit : RayPlaneStatus::kBehind;
  return hit;
}

const char* ToString(RayPlaneStatus s) {
  switch (s) {
    case RayPlaneStatus::kHit: return "hit";
    case RayPlaneStatus::kBehind: return "behind the ray origin";
    case RayPlaneStatus::kParallel: return "parallel to the plane";
  }
  return "?";
}

bool TriangulateRays(const std::vector<Ray>& rays, Eigen::Vector3d* point, double* rms) {
  if (rays.size() < 2) return false;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Ray& r : rays) {
    const Eigen::Vector3d d = r.direction.normalized();
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - d * d.transpose();
    A += P;
    b += P * r.origin;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(A);
  const Eigen::Vector3d ev = es.eigenvalues();
  if (!(ev(0) > 1e-12 * ev(2))) return false;
  *point = A.ldlt().solve(b);
  if (!point->allFinite()) return false;
  if (rms) {
    double s = 0;
    for (const Ray& r : rays) {
      const Eigen::Vector3d d = r.direction.normalized();
      const Eigen::Vector3d v = *point - r.origin;
      s += (v - d * d.dot(v)).squaredNorm();
    }
    *rms = std::sqrt(s / rays.size());
  }
  return true;
}

double RayAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace rivermetry
