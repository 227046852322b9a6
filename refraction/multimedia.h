// Multimedia (two-media) triangulation: the rigorous refraction correction for points whose image
// observations are known (rivermetry's own dense clouds and SfM tracks).
//
// Every observation (image_id, pixel) gives an air ray from its camera centre (PixelRayInWorld: the lens
// distortion is removed first). The ray is refracted at the water plane by Snell's law
// (RefractRayAtSurface), which gives an underwater ray starting at its surface entry point. The point is the
// least-squares intersection of those underwater rays (the point minimising the sum of squared
// perpendicular distances, closed form as core TriangulateRays). For a flat surface this is exact: with
// noise-free observations all refracted rays meet in the true point. Optionally the point is refined by
// Ceres, minimising the image reprojection error through the interface (ProjectThroughSurface), which is the
// maximum-likelihood estimate for Gaussian pixel noise.
//
// Points above the water are not handled here: they keep their ordinary triangulation (the stage decides
// by the apparent elevation, see refraction_stage.h).
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/geometry.h"
#include "core/point_cloud.h"
#include "refraction/camera_set.h"
#include "refraction/snell.h"

namespace rivermetry {

struct MultimediaOptions {
  // Air rays whose incidence angle at the water surface (from the vertical) exceeds this are rejected as
  // grazing (refraction and surface waves make them unreliable).
  double max_incidence_deg = 70.0;
  // When at least min_rays rays have an incidence at or below this, only those are used (degrees; 0 = off).
  // Oblique rays refract most and, in a fused dense cloud, their observations are projections of an apparent
  // (view-dependent) point rather than matches: on the virtual river, letting the oblique photos' rays in
  // put the bed 4 cm too deep where they saw it (docs/refraction.md). Points seen only obliquely keep them.
  double preferred_max_incidence_deg = 40.0;
  // A point needs at least this many usable rays.
  int min_rays = 2;
  // Largest angle between the first usable underwater ray and any other must reach this (degrees).
  double min_triangulation_angle_deg = 1.0;
  // Points whose RMS ray distance exceeds this are left uncorrected (metres, 0 = no limit).
  double max_ray_distance_m = 0.0;
  // Refine each point by minimising the reprojection error through the interface (Ceres, ~170x slower).
  bool refine_reprojection = false;
  // Compute the RMS reprojection error in pixels for every corrected point (slower; always on when refining).
  bool compute_reprojection_error = false;
  void Check() const;
};

enum class MultimediaStatus : uint8_t {
  kCorrected = 0,
  kNoObservations,   // the point carries no observation at all
  kTooFewRays,       // fewer than min_rays usable rays (unknown images, grazing rays, ...)
  kDegenerate,       // rays (nearly) parallel: triangulation angle below the minimum
  kAboveSurface,     // the refracted rays meet above the water surface (the observations are not of a bed point)
  kLargeResidual,    // RMS ray distance above max_ray_distance_m
};
const char* ToString(MultimediaStatus s);

struct MultimediaPoint {
  MultimediaStatus status = MultimediaStatus::kNoObservations;
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  int ray_count = 0;                 // usable (refracted) rays
  int rejected_unknown_image = 0;    // observations whose image_id is not in the camera set
  int rejected_grazing = 0;          // observations rejected past max_incidence_deg
  int dropped_oblique = 0;           // usable rays left out in favour of rays within preferred_max_incidence_deg
  int rejected_other = 0;            // camera below the surface, ray not reaching the surface, bad pixel
  double rms_ray_distance_m = 0.0;   // RMS perpendicular distance of the point to its underwater rays
  double reprojection_rms_px = std::numeric_limits<double>::quiet_NaN();  // when computed
  bool ok() const { return status == MultimediaStatus::kCorrected; }
};

// Reusable per-thread buffers (avoids allocations in the hot loop).
struct MultimediaScratch {
  std::vector<Ray> rays;
  std::vector<double> incidence_rad;
  std::vector<int> image_indices;
  std::vector<Eigen::Vector2d> pixels;
};

// Triangulates one point from `count` observations through the water plane.
MultimediaPoint TriangulateMultimediaPoint(const Observation* observations, size_t count, const CameraSet& cameras,
                                           const Plane& water_plane_in_world, const RefractiveIndices& indices,
                                           const MultimediaOptions& options, MultimediaScratch* scratch);

// Least-squares intersection of already refracted rays (or any rays). Returns false when fewer than two
// rays are given or they are parallel; `rms_distance_m` as in core TriangulateRays.
bool IntersectRaysLeastSquares(const std::vector<Ray>& rays, Eigen::Vector3d* point_in_world, double* rms_distance_m);

// Ordinary triangulation of an observation set without refraction (what a refraction-unaware SfM gives:
// the apparent point). Returns false with fewer than two known images or parallel rays.
bool TriangulateApparentPoint(const Observation* observations, size_t count, const CameraSet& cameras,
                              Eigen::Vector3d* point_in_world, double* rms_distance_m = nullptr);

// RMS reprojection error (pixels) of an underwater point through the surface over its observations; NaN when
// no observation projects.
double ReprojectionRmsThroughSurface(const Eigen::Vector3d& point_in_world, const Observation* observations,
                                     size_t count, const CameraSet& cameras, const Plane& water_plane_in_world,
                                     const RefractiveIndices& indices);

}  // namespace rivermetry
