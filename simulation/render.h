// Ray-traced rendering of the virtual river: procedural ground/bed texture (rich enough for SIFT), GCP
// targets, clear water with depth attenuation and Snell refraction at the surface.
//
// Every pixel sample is a world ray (core/camera.h convention: centre of the top-left pixel is (0, 0))
// traced by VirtualRiver::IntersectRay, so the bed appears shallower exactly as in real photos.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/csv.h"
#include "core/geometry.h"
#include "simulation/scene.h"

namespace cv {
class Mat;
}

namespace rivermetry {

struct AppearanceOptions {
  uint64_t seed = 1;                       // texture seed
  double target_half_size_m = 0.30;        // GCP target: black square of this half size ...
  double target_disc_radius_m = 0.16;      // ... with a white disc of this radius centred on the GCP
  Eigen::Vector3d water_attenuation_per_m{0.60, 0.28, 0.22};  // R, G, B diffuse attenuation (clear water)
  Eigen::Vector3d water_colour{0.05, 0.14, 0.15};  // RGB colour of deep water (scattering)
  Eigen::Vector3d sky_colour{0.78, 0.83, 0.88};    // RGB, reflected by the surface (Fresnel) and seen above
  double sun_azimuth_deg = 135.0;          // counter-clockwise from east
  double sun_elevation_deg = 50.0;
  void Check() const;
};

// Procedural appearance of the scene (colours in linear-ish RGB, 0..1).
class Appearance {
 public:
  Appearance(const VirtualRiver& river, const AppearanceOptions& options);
  // Colour of the bed/bank surface at world (E, N), shaded by the sun. `footprint_m` is the size of the
  // pixel sample on the ground; texture detail finer than it is faded out (anti-aliasing).
  Eigen::Vector3d SurfaceColour(double easting, double northing, double footprint_m) const;
  // Unshaded colour of the surface point (E, N, z) and the sun shading factor for a unit surface normal.
  Eigen::Vector3d Albedo(double easting, double northing, double z, double footprint_m) const;
  double Shade(const Eigen::Vector3d& normal) const;
  // Upward unit normal of the bed/bank surface at (E, N) whose height is z (forward differences).
  Eigen::Vector3d SurfaceNormal(double easting, double northing, double z) const;
  // Colour of a hit given the unshaded colour at the hit point and the shading.
  Eigen::Vector3d HitColour(const Ray& ray_in_world, const TerrainHit& hit, const Eigen::Vector3d& albedo,
                            double shade) const;
  // Colour seen along a traced ray (water attenuation, surface reflection, sky for misses).
  Eigen::Vector3d RayColour(const Ray& ray_in_world, const TerrainHit& hit, double footprint_per_m) const;
  const AppearanceOptions& options() const { return options_; }

 private:
  double Fbm(double x, double y, double footprint_m, uint32_t salt, double finest_m, int octaves) const;
  double Dots(double x, double y, double cell_m, double prob, double r_min, double r_max, uint32_t salt,
              double footprint_m, double* tone) const;
  const VirtualRiver& river_;
  AppearanceOptions options_;
  std::vector<Eigen::Vector3d> targets_;  // GCP positions (world)
  Eigen::Vector3d sun_dir_;
};

struct RenderOptions {
  int supersampling = 2;       // n x n ray samples per pixel (anti-aliasing)
  bool refract = true;         // Snell refraction at the water surface (false: what a naive model sees)
  int threads = 2;             // worker threads (rows are interleaved; the result does not depend on it)
  void Check() const;
};

// Renders a view into `bgr` (CV_8UC3, camera.height x camera.width). When `first_surface_z` is given, it
// receives (CV_64FC1) the height of the first surface each pixel centre sees: the bank/bed for dry
// pixels, the water level for pixels looking into the water, NaN for the sky (used to reproject the
// view for small pose changes, see video.h).
void RenderView(const VirtualRiver& river, const Appearance& appearance, const Camera& camera,
                const Rigid3d& cam_from_world, const RenderOptions& options, cv::Mat* bgr,
                cv::Mat* first_surface_z = nullptr);

// Camera pose looking from `center` at `target` with the image "up" as close to `up` as possible.
Rigid3d LookAt(const Eigen::Vector3d& center_in_world, const Eigen::Vector3d& target_in_world,
               const Eigen::Vector3d& up_in_world = Eigen::Vector3d::UnitZ());

// Projects point_in_cam to a pixel inside the image (with margin); false when it is behind the camera,
// outside the image, or only lands in the image because the distortion polynomial folds back far outside
// the lens's field of view (checked by undistorting the pixel again).
bool ProjectIntoImage(const Camera& camera, const Eigen::Vector3d& point_in_cam, double margin_px,
                      Eigen::Vector2d* pixel);

// Whether the world point is seen by the camera: in the image (with margin), in front, and the traced
// ray of its (ideal) pixel reaches it without being blocked (within tolerance_m).
bool PointVisible(const VirtualRiver& river, const Camera& camera, const Rigid3d& cam_from_world,
                  const Eigen::Vector3d& point_in_world, double margin_px, double tolerance_m,
                  Eigen::Vector2d* pixel = nullptr);

}  // namespace rivermetry
