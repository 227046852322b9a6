#include "testing/refraction_synthetic.h"
#include "core/constants.h"

#include <cmath>

namespace rivermetry {

std::vector<RegisteredImage> MakeSurveyGrid(const SurveyGridOptions& o) {
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> tilt(-o.max_tilt_deg * kPi / 180.0, o.max_tilt_deg * kPi / 180.0);
  Camera cam;
  cam.width = o.width;
  cam.height = o.height;
  cam.fx = cam.fy = o.focal_px;
  cam.cx = (o.width - 1) / 2.0;
  cam.cy = (o.height - 1) / 2.0;
  cam.k1 = o.k1;
  cam.k2 = o.k2;
  // Nadir: camera x -> world +x, camera y -> world -y, camera z (viewing) -> world -z.
  Eigen::Matrix3d world_from_cam_nadir;
  world_from_cam_nadir << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  std::vector<RegisteredImage> images;
  int id = 1;
  for (int s = 0; s < o.strips; ++s) {
    for (int k = 0; k < o.images_per_strip; ++k) {
      const double x = o.center_xy.x() + (k - 0.5 * (o.images_per_strip - 1)) * o.along_spacing_m;
      const double y = o.center_xy.y() + (s - 0.5 * (o.strips - 1)) * o.strip_spacing_m;
      const Eigen::Vector3d center(x, y, o.ground_z_m + o.flying_height_m);
      const Eigen::Matrix3d tilt_rot =
          (Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitY()))
              .toRotationMatrix();
      const Eigen::Matrix3d world_from_cam = tilt_rot * world_from_cam_nadir;
      const Eigen::Matrix3d cam_from_world = world_from_cam.transpose();
      RegisteredImage im;
      im.image_id = id++;
      im.name = "synthetic_" + std::to_string(im.image_id);
      im.camera = cam;
      im.cam_from_world = Rigid3d::FromMatrix(cam_from_world, -cam_from_world * center);
      images.push_back(im);
    }
  }
  return images;
}

std::vector<Observation> ObservePoint(const Eigen::Vector3d& p, const CameraSet& cameras, const Plane& plane,
                                      const RefractiveIndices& indices, double noise_px, std::mt19937* rng,
                                      double margin_px) {
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<Observation> out;
  const bool under = plane.SignedDistance(p) < 0;
  for (size_t k = 0; k < cameras.size(); ++k) {
    const RegisteredImage& im = cameras.image(k);
    Eigen::Vector2d px;
    if (under) {
      Eigen::Vector3d entry;
      if (!SurfaceEntryPoint(cameras.center_in_world(k), p, plane, indices, &entry)) continue;
      if (!CameraSeesPoint(im.camera, im.cam_from_world.Apply(entry), margin_px, &px)) continue;
    } else {
      if (!CameraSeesPoint(im.camera, im.cam_from_world.Apply(p), margin_px, &px)) continue;
    }
    if (noise_px > 0) px += noise_px * Eigen::Vector2d(noise(*rng), noise(*rng));
    out.push_back({im.image_id, static_cast<float>(px.x()), static_cast<float>(px.y())});
  }
  return out;
}

}  // namespace rivermetry
