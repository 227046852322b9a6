// Poses, transforms, rays and planes. All double precision; frames are named in variables:
//   cam_from_world.Apply(point_in_world) == point_in_cam
// A camera pose is `cam_from_world` (COLMAP's convention); its centre in the world is
// cam_from_world.Inverse().translation.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

namespace rivermetry {

struct Camera;

// Rigid transform  y = R x + t.
struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) : rotation(q.normalized()), translation(t) {}
  static Rigid3d FromMatrix(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) { return {Eigen::Quaterniond(R), t}; }
  Eigen::Matrix3d R() const { return rotation.toRotationMatrix(); }
  Eigen::Vector3d Apply(const Eigen::Vector3d& x) const { return rotation * x + translation; }
  Rigid3d Inverse() const {
    const Eigen::Quaterniond qi = rotation.conjugate();
    return {qi, -(qi * translation)};
  }
  Eigen::Matrix<double, 3, 4> Matrix() const {
    Eigen::Matrix<double, 3, 4> m;
    m << R(), translation;
    return m;
  }
};
// (a * b).Apply(x) == a.Apply(b.Apply(x))
Rigid3d operator*(const Rigid3d& a, const Rigid3d& b);

// Similarity  y = s R x + t.
struct Sim3d {
  double scale = 1.0;
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d Apply(const Eigen::Vector3d& x) const { return scale * (rotation * x) + translation; }
  Sim3d Inverse() const;
  // The pose of a camera after the model is transformed by this similarity (world_new_from_world_old):
  // cam_from_new = cam_from_old * new_from_old^-1 with the scale removed from the translation.
  Rigid3d TransformPose(const Rigid3d& cam_from_world_old) const;
};

// Least-squares similarity dst ≈ s R src + t (Umeyama 1991). Needs >= 3 non-collinear pairs.
// Returns false when degenerate (fewer than 3 points, collinear or coincident points).
bool EstimateSim3d(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst, Sim3d* out);

// A ray x(t) = origin + t direction, direction unit length, t >= 0 in front of the origin.
struct Ray {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d At(double t) const { return origin + t * direction; }
};

// The world ray through a pixel of a camera with pose cam_from_world.
Ray PixelRayInWorld(const Camera& camera, const Rigid3d& cam_from_world, const Eigen::Vector2d& pixel);
Eigen::Vector3d CameraCenterInWorld(const Rigid3d& cam_from_world);

// Plane n·x = d with unit normal n. A horizontal water surface at level h: {(0,0,1), h}.
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double d = 0.0;
  static Plane Horizontal(double z) { return {Eigen::Vector3d::UnitZ(), z}; }
  double SignedDistance(const Eigen::Vector3d& x) const { return normal.dot(x) - d; }
};

enum class RayPlaneStatus {
  kHit,              // intersection in front of the ray origin
  kBehind,           // the plane is crossed only behind the origin (t < 0)
  kParallel,         // ray (nearly) parallel to the plane: |cos| below the threshold
};
struct RayPlaneHit {
  RayPlaneStatus status = RayPlaneStatus::kParallel;
  double t = 0.0;                       // ray parameter (distance, for a unit direction)
  Eigen::Vector3d point = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  double incidence_angle_rad = 0.0;     // angle between the ray and the plane normal
  bool ok() const { return status == RayPlaneStatus::kHit; }
};
// `min_cos` is the smallest |cos(angle between ray and plane normal)| accepted (1e-9: only exactly
// parallel rays are rejected; use e.g. cos(85°) to reject grazing rays).
RayPlaneHit IntersectRayPlane(const Ray& ray, const Plane& plane, double min_cos = 1e-9);
const char* ToString(RayPlaneStatus s);

// Least-squares intersection of N >= 2 rays: the point minimising the sum of squared perpendicular
// distances. Returns false when the rays are (nearly) parallel. `rms_distance` is the RMS perpendicular
// distance of the point to the rays.
bool TriangulateRays(const std::vector<Ray>& rays, Eigen::Vector3d* point, double* rms_distance = nullptr);

// Angle in radians between two rays' directions (for triangulation-angle checks).
double RayAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

// Principal axes (columns, by descending extent) and extents (standard deviations along them) of a point set:
// the collinearity and coplanarity gates of the resection and the planar pose. `axes` may be null.
template <int D>
void PrincipalAxes(const std::vector<Eigen::Matrix<double, D, 1>>& pts, Eigen::Matrix<double, D, 1>* extents,
                   Eigen::Matrix<double, D, D>* axes = nullptr) {
  Eigen::Matrix<double, D, 1> mean = Eigen::Matrix<double, D, 1>::Zero();
  for (const auto& p : pts) mean += p;
  mean /= double(pts.size());
  Eigen::Matrix<double, D, D> cov = Eigen::Matrix<double, D, D>::Zero();
  for (const auto& p : pts) cov += (p - mean) * (p - mean).transpose();
  cov /= double(pts.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, D, D>> es(cov);  // ascending eigenvalues
  for (int k = 0; k < D; ++k) {
    (*extents)(k) = std::sqrt(std::max(0.0, es.eigenvalues()(D - 1 - k)));
    if (axes) axes->col(k) = es.eigenvectors().col(D - 1 - k);
  }
}

}  // namespace rivermetry
