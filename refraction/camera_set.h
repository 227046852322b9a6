// The camera network a cloud was triangulated from: one entry per registered image with its interior
// orientation and pose. Input of the refraction stage (the SfM stage's output, or hand-made for clouds
// from other software).
//
// The file is the camera network `cameras.json` ("rivermetry.cameras/1"), read and written by
// core/camera_network.h (its layout and the accepted hand-made variants are documented there and in
// docs/refraction.md); this header only adds the lookup structure the triangulation needs.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/camera_network.h"
#include "core/config.h"
#include "core/geometry.h"

namespace rivermetry {

// A registered image (id as in Observation::image_id, name, interior orientation, pose): the camera network's
// image type.
using RegisteredImage = NetworkImage;

// Registered images with a fast id lookup and precomputed centres / rotations.
class CameraSet {
 public:
  CameraSet() = default;
  // Throws InputError on duplicate ids, negative ids, invalid cameras or non-finite poses.
  explicit CameraSet(std::vector<RegisteredImage> images);

  size_t size() const { return images_.size(); }
  bool empty() const { return images_.empty(); }
  const std::vector<RegisteredImage>& images() const { return images_; }
  const RegisteredImage& image(size_t index) const { return images_[index]; }
  // Index into images() of an image id, or -1 when the id is unknown.
  int IndexOf(int image_id) const;
  const Eigen::Vector3d& center_in_world(size_t index) const { return centers_in_world_[index]; }
  const Eigen::Matrix3d& world_from_cam_rotation(size_t index) const { return world_from_cam_rotations_[index]; }
  // The world ray of a pixel of image `index` (as PixelRayInWorld).
  Ray PixelRay(size_t index, const Eigen::Vector2d& pixel) const;

 private:
  std::vector<RegisteredImage> images_;
  std::vector<Eigen::Vector3d> centers_in_world_;
  std::vector<Eigen::Matrix3d> world_from_cam_rotations_;
  std::vector<int> dense_index_;  // image_id -> index for ids below dense_index_.size()
  std::vector<std::pair<int, int>> sparse_index_;  // sorted (id, index) for larger ids
};

// Projects point_in_cam into the image when it lies in front of the camera, inside the lens model's valid
// domain (the radial distortion r·(1 + k1 r² + k2 r⁴ + k3 r⁶) still increasing, so a point far outside the
// field of view cannot fold back into the image) and inside the image with `margin_px`.
bool CameraSeesPoint(const Camera& camera, const Eigen::Vector3d& point_in_cam, double margin_px,
                     Eigen::Vector2d* pixel);

// From / to the camera network file's type (crs and local_origin are not kept). Throws InputError naming
// `what` as the CameraSet constructor does.
CameraSet CameraSetFromNetwork(const CameraNetwork& network, const std::string& what);
CameraNetwork CameraSetToNetwork(const CameraSet& set);
// The camera network file (core ReadCameraNetwork / CameraNetworkFromJson) as a CameraSet.
CameraSet CameraSetFromJson(const Json& j, const std::string& what);
CameraSet ReadCameraSetJson(const std::string& path);
Json CameraSetToJson(const CameraSet& set);
void WriteCameraSetJson(const std::string& path, const CameraSet& set);

}  // namespace rivermetry
