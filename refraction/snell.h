// Snell refraction at a planar air-water interface, and the forward projection of an underwater point
// through that interface into a camera.
//
// Frames: every vector here is in the world frame. The water surface is a Plane whose unit normal points
// UP, out of the water into the air (for a horizontal surface at level h: Plane::Horizontal(h)). A camera
// is in the air (above the plane); an underwater point is below it.
//
// Vector form of Snell's law (n1 sin(i) = n2 sin(t)): for a unit incident direction d travelling from
// medium 1 into medium 2 and the unit surface normal m pointing back into medium 1 (cos_i = -m.d > 0),
//   eta = n1 / n2,  sin2_t = eta^2 (1 - cos_i^2),
//   t = eta d + (eta cos_i - sqrt(1 - sin2_t)) m.
// From air into water eta < 1, so sin2_t < 1 always: total internal reflection is impossible from air
// (it only happens from water into air past the critical angle asin(n_air / n_water) = 48.6 deg).
#pragma once

#include <Eigen/Core>

#include "core/camera.h"
#include "core/geometry.h"

namespace rivermetry {

// Refractive indices of the two media (fresh water 1.329-1.340 with temperature; 1.333 is the default).
struct RefractiveIndices {
  double air = 1.0;      // index of the medium the cameras are in
  double water = 1.333;  // index of the water
  double Ratio() const { return water / air; }
  // Throws InputError naming the field when an index is not finite or < 1, or water <= air.
  void Check() const;
};

// Refracts a unit direction `incident` that crosses an interface with unit normal `normal_toward_incident`
// (pointing back into the medium the ray comes from) from index n_from into index n_to. Returns false on
// total internal reflection (only possible when n_from > n_to) or when the ray does not cross the surface
// (incident.normal >= 0); `refracted` is then unchanged. The refracted direction is unit length.
bool SnellRefract(const Eigen::Vector3d& incident, const Eigen::Vector3d& normal_toward_incident, double n_from,
                      double n_to, Eigen::Vector3d* refracted);

// Why an air ray did or did not give an underwater ray.
enum class SurfaceRayStatus {
  kOk,
  kOriginBelowSurface,  // the camera centre is not above the water plane
  kMissesSurface,       // the ray points upward / away from the plane
  kGrazing,             // the incidence angle exceeds the allowed maximum
};
const char* ToString(SurfaceRayStatus s);

// An air ray from a camera, refracted at the water surface.
struct UnderwaterRay {
  SurfaceRayStatus status = SurfaceRayStatus::kMissesSurface;
  Ray ray_in_world;                  // origin: the surface entry point, direction: refracted (unit)
  double incidence_angle_rad = 0.0;  // angle of the air ray to the surface normal
  double refraction_angle_rad = 0.0; // angle of the underwater ray to the (downward) normal
  bool ok() const { return status == SurfaceRayStatus::kOk; }
};

// Refracts `ray_in_world` (in air, origin above the plane) at `water_plane_in_world`. Rays with an
// incidence angle above `max_incidence_rad` are rejected as grazing.
UnderwaterRay RefractRayAtSurface(const Ray& ray_in_world, const Plane& water_plane_in_world,
                                  const RefractiveIndices& indices, double max_incidence_rad);

// The point where the light path from an underwater point to a camera centre in the air crosses the water
// plane (Fermat / Snell). Solved in the vertical plane through both points: with camera height H above
// the plane, point depth h below it and horizontal distance D, the entry point lies at horizontal
// distance x from the camera's foot point where  x / sqrt(x^2 + H^2) = n (D - x) / sqrt((D - x)^2 + h^2)
// (n = water / air), a monotonic equation solved by safeguarded Newton to ~1e-13 m.
// Returns false when the camera is not above or the point not below the plane.
bool SurfaceEntryPoint(const Eigen::Vector3d& camera_center_in_world, const Eigen::Vector3d& point_in_world,
                       const Plane& water_plane_in_world, const RefractiveIndices& indices,
                       Eigen::Vector3d* entry_point_in_world);

// Pixel at which a camera sees an underwater point through the flat water surface (the inverse of
// PixelRayInWorld + RefractRayAtSurface). Returns false when the point is not below / the camera not
// above the plane, or the point is behind the camera. The pixel may lie outside the image (check with
// Camera::IsInImage).
bool ProjectThroughSurface(const Camera& camera, const Rigid3d& cam_from_world, const Eigen::Vector3d& point_in_world,
                           const Plane& water_plane_in_world, const RefractiveIndices& indices,
                           Eigen::Vector2d* pixel);

}  // namespace rivermetry
