#include "refraction/snell.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace rivermetry {

void RefractiveIndices::Check() const {
  RM_CHECK_OPTION(std::isfinite(air) && air >= 1.0, "refractive_index_air", air);
  RM_CHECK_OPTION(std::isfinite(water) && water >= 1.0 && water < 3.0, "refractive_index_water", water);
  RM_CHECK_OPTION(water > air, "refractive_index_water (must exceed refractive_index_air)", water);
}

bool SnellRefract(const Eigen::Vector3d& incident, const Eigen::Vector3d& normal_toward_incident, double n_from,
                      double n_to, Eigen::Vector3d* refracted) {
  const double cos_i = -normal_toward_incident.dot(incident);
  if (!(cos_i > 0)) return false;
  const double eta = n_from / n_to;
  const double sin2_t = eta * eta * std::max(0.0, 1.0 - cos_i * cos_i);
  if (sin2_t > 1.0) return false;  // total internal reflection
  const double cos_t = std::sqrt(1.0 - sin2_t);
  *refracted = (eta * incident + (eta * cos_i - cos_t) * normal_toward_incident).normalized();
  return true;
}

const char* ToString(SurfaceRayStatus s) {
  switch (s) {
    case SurfaceRayStatus::kOk: return "ok";
    case SurfaceRayStatus::kOriginBelowSurface: return "camera not above the water surface";
    case SurfaceRayStatus::kMissesSurface: return "ray does not reach the water surface";
    case SurfaceRayStatus::kGrazing: return "ray too close to grazing incidence";
  }
  return "?";
}

UnderwaterRay RefractRayAtSurface(const Ray& ray_in_world, const Plane& plane, const RefractiveIndices& indices,
                                  double max_incidence_rad) {
  UnderwaterRay out;
  const double height = plane.SignedDistance(ray_in_world.origin);
  if (!(height > 0)) {
    out.status = SurfaceRayStatus::kOriginBelowSurface;
    return out;
  }
  const double cos_i = -plane.normal.dot(ray_in_world.direction);
  if (!(cos_i > 0)) {
    out.status = SurfaceRayStatus::kMissesSurface;
    return out;
  }
  out.incidence_angle_rad = std::acos(std::min(1.0, cos_i));
  if (!(out.incidence_angle_rad <= max_incidence_rad)) {
    out.status = SurfaceRayStatus::kGrazing;
    return out;
  }
  Eigen::Vector3d dir;
  if (!SnellRefract(ray_in_world.direction, plane.normal, indices.air, indices.water, &dir)) {
    out.status = SurfaceRayStatus::kMissesSurface;  // cannot happen from air (eta < 1)
    return out;
  }
  out.ray_in_world.origin = ray_in_world.origin + (height / cos_i) * ray_in_world.direction;
  out.ray_in_world.direction = dir;
  out.refraction_angle_rad = std::acos(std::min(1.0, -plane.normal.dot(dir)));
  out.status = SurfaceRayStatus::kOk;
  return out;
}

bool SurfaceEntryPoint(const Eigen::Vector3d& camera_center, const Eigen::Vector3d& point, const Plane& plane,
                       const RefractiveIndices& indices, Eigen::Vector3d* entry) {
  const double H = plane.SignedDistance(camera_center);
  const double h = -plane.SignedDistance(point);
  if (!(H > 0) || !(h >= 0)) return false;
  const Eigen::Vector3d foot_cam = camera_center - H * plane.normal;
  const Eigen::Vector3d foot_pt = point + h * plane.normal;
  const Eigen::Vector3d horiz = foot_pt - foot_cam;
  const double D = horiz.norm();
  if (!(D > 1e-15 * (H + h + 1.0))) {
    *entry = foot_cam;
    return true;
  }
  if (h == 0) {
    *entry = foot_pt;
    return true;
  }
  const double n = indices.Ratio();
  // f(x) = sin(air angle) - n sin(water angle), increasing on [0, D], f(0) < 0 < f(D).
  double lo = 0.0, hi = D;
  // Start from the small-angle solution: x/H = n (D - x)/h  ->  x = n D H / (h + n H).
  double x = n * D * H / (h + n * H);
  for (int it = 0; it < 60; ++it) {
    const double a = std::sqrt(x * x + H * H);
    const double w = std::sqrt((D - x) * (D - x) + h * h);
    const double f = x / a - n * (D - x) / w;
    if (f < 0) lo = x; else hi = x;
    const double df = H * H / (a * a * a) + n * h * h / (w * w * w);
    double next = x - f / df;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    const double step = std::abs(next - x);
    x = next;
    if (step <= 1e-15 * D + 1e-300 || hi - lo <= 1e-15 * D) break;
  }
  *entry = foot_cam + (x / D) * horiz;
  return true;
}

bool ProjectThroughSurface(const Camera& camera, const Rigid3d& cam_from_world, const Eigen::Vector3d& point,
                           const Plane& plane, const RefractiveIndices& indices, Eigen::Vector2d* pixel) {
  const Eigen::Vector3d center = CameraCenterInWorld(cam_from_world);
  Eigen::Vector3d entry;
  if (!SurfaceEntryPoint(center, point, plane, indices, &entry)) return false;
  const Eigen::Vector3d entry_in_cam = cam_from_world.Apply(entry);
  if (!(entry_in_cam.z() > 0)) return false;
  *pixel = camera.Project(entry_in_cam);
  return pixel->allFinite();
}

}  // namespace rivermetry
