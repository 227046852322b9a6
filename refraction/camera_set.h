// The camera network a cloud was triangulated from: one entry per registered image with its interior
// orientation and pose. Input of the refraction stage (the SfM stage's output, or hand-made for clouds
// from other software).
//
// JSON layouts read by ReadCameraSetJson (documented in docs/refraction.md). The SfM stage's cameras.json
// (sfm/camera_network.h, "rivermetry.cameras/1"; also what WriteCameraSetJson writes):
//   { "format": "rivermetry.cameras/1",
//     "images": [ { "id": 1, "name": "img_0001.jpg",
//                   "camera": {"width": 4000, "height": 3000, "fx": 3000, "fy": 3000, "cx": 1999.5, "cy": 1499.5,
//                              "skew": 0, "k1": 0, "k2": 0, "k3": 0, "p1": 0, "p2": 0},
//                   "cam_from_world": {"rotation_wxyz": [w, x, y, z], "translation": [tx, ty, tz]} } ] }
// and, equivalently, "image_id" for "id", a pose as {"qw","qx","qy","qz","tx","ty","tz"}, and intrinsics
// shared through a top-level "cameras": {"1": {...}} object referenced by "camera_id".
// Pixels follow rivermetry's convention (centre of the top-left pixel at (0, 0)); cam_from_world maps
// world points into the camera frame (x right, y down, z forward). skew and k1..p2 may be omitted (0).
// Other keys ("center", "crs", "local_origin") are ignored.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/config.h"
#include "core/geometry.h"

namespace rivermetry {

struct RegisteredImage {
  int image_id = -1;       // the id used by Observation::image_id
  std::string name;        // image file name (informative)
  Camera camera;           // interior orientation
  Rigid3d cam_from_world;  // pose
};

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

CameraSet CameraSetFromJson(const Json& j, const std::string& what);
CameraSet ReadCameraSetJson(const std::string& path);
Json CameraSetToJson(const CameraSet& set);
void WriteCameraSetJson(const std::string& path, const CameraSet& set);

}  // namespace rivermetry
