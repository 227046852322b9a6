// Synthetic camera networks and observations with exact refraction, for the tests and benchmarks of refraction/
// (the full virtual river with rendered images lives in simulation/). Test support (testing/): no library includes it.
//
// Observations of an underwater point are made with the exact forward model (ProjectThroughSurface: the
// pixel whose refracted ray hits the point), of a dry point with the ordinary projection; Gaussian pixel
// noise is added.
#pragma once

#include <random>
#include <vector>

#include <Eigen/Core>

#include "core/point_cloud.h"
#include "refraction/camera_set.h"
#include "refraction/snell.h"

namespace rivermetry {

struct SurveyGridOptions {
  Eigen::Vector2d center_xy = Eigen::Vector2d::Zero();  // centre of the survey block
  double ground_z_m = 0.0;            // reference elevation (the water level)
  double flying_height_m = 25.0;      // above ground_z_m
  int strips = 3;                     // flight lines along x
  int images_per_strip = 6;
  double along_spacing_m = 5.0;       // between exposures along a strip (x)
  double strip_spacing_m = 10.0;      // between strips (y)
  double max_tilt_deg = 3.0;          // random roll/pitch deviation from nadir (uniform in +-)
  int width = 4000, height = 3000;    // image size
  double focal_px = 3000.0;
  double k1 = 0.0, k2 = 0.0;          // lens distortion
  unsigned seed = 1;
};

// Nadir-looking UAV block: strips along x, image x axis along +x, image y axis along -y (north up).
std::vector<RegisteredImage> MakeSurveyGrid(const SurveyGridOptions& options);

// Observations (noise-free plus N(0, noise_px) per coordinate) of a point in every image that sees it inside
// the image with `margin_px`; refracted when the point lies below `water_plane_in_world`.
std::vector<Observation> ObservePoint(const Eigen::Vector3d& point_in_world, const CameraSet& cameras,
                                      const Plane& water_plane_in_world, const RefractiveIndices& indices,
                                      double noise_px, std::mt19937* rng, double margin_px = 0.0);

}  // namespace rivermetry
