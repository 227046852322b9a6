#include "refraction/camera_set.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace rivermetry {

namespace {
constexpr int kMaxDenseId = 1 << 22;
}  // namespace

CameraSet::CameraSet(std::vector<RegisteredImage> images) : images_(std::move(images)) {
  centers_in_world_.reserve(images_.size());
  world_from_cam_rotations_.reserve(images_.size());
  int max_dense = -1;
  for (size_t i = 0; i < images_.size(); ++i) {
    const RegisteredImage& im = images_[i];
    if (im.image_id < 0) ThrowInput("camera set: image '{}' has a negative image_id {}", im.name, im.image_id);
    im.camera.Check();
    if (!im.cam_from_world.translation.allFinite() || !im.cam_from_world.rotation.coeffs().allFinite() ||
        std::abs(im.cam_from_world.rotation.norm() - 1.0) > 1e-6)
      ThrowInput("camera set: image {} ('{}') has a non-finite or non-unit pose", im.image_id, im.name);
    centers_in_world_.push_back(CameraCenterInWorld(im.cam_from_world));
    world_from_cam_rotations_.push_back(im.cam_from_world.R().transpose());
    if (im.image_id < kMaxDenseId) max_dense = std::max(max_dense, im.image_id);
  }
  dense_index_.assign(static_cast<size_t>(max_dense + 1), -1);
  for (size_t i = 0; i < images_.size(); ++i) {
    const int id = images_[i].image_id;
    if (id < kMaxDenseId) {
      if (dense_index_[id] >= 0) ThrowInput("camera set: duplicate image_id {}", id);
      dense_index_[id] = static_cast<int>(i);
    } else {
      sparse_index_.emplace_back(id, static_cast<int>(i));
    }
  }
  std::sort(sparse_index_.begin(), sparse_index_.end());
  for (size_t i = 1; i < sparse_index_.size(); ++i)
    if (sparse_index_[i].first == sparse_index_[i - 1].first)
      ThrowInput("camera set: duplicate image_id {}", sparse_index_[i].first);
}

int CameraSet::IndexOf(int image_id) const {
  if (image_id < 0) return -1;
  if (static_cast<size_t>(image_id) < dense_index_.size()) return dense_index_[image_id];
  if (sparse_index_.empty()) return -1;
  auto it = std::lower_bound(sparse_index_.begin(), sparse_index_.end(), std::make_pair(image_id, -1));
  return (it != sparse_index_.end() && it->first == image_id) ? it->second : -1;
}

namespace {
// Undistortion by plain Newton from the distorted point (a few iterations for realistic lenses), the hot
// path of the triangulation; false when it has not converged to 1e-13 (the caller then uses
// Camera::Undistort, which is damped and slower).
bool FastUndistort(const Camera& c, const Eigen::Vector2d& d, Eigen::Vector2d* out) {
  double x = d.x(), y = d.y();
  for (int it = 0; it < 10; ++it) {
    const double r2 = x * x + y * y;
    const double rad = 1.0 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
    const double drad = c.k1 + 2.0 * c.k2 * r2 + 3.0 * c.k3 * r2 * r2;
    const double fx = x * rad + 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x) - d.x();
    const double fy = y * rad + c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y - d.y();
    if (fx * fx + fy * fy < 1e-26) {
      *out = Eigen::Vector2d(x, y);
      return true;
    }
    const double j00 = rad + 2.0 * x * x * drad + 2.0 * c.p1 * y + 6.0 * c.p2 * x;
    const double j01 = 2.0 * x * y * drad + 2.0 * c.p1 * x + 2.0 * c.p2 * y;
    const double j11 = rad + 2.0 * y * y * drad + 6.0 * c.p1 * y + 2.0 * c.p2 * x;
    const double det = j00 * j11 - j01 * j01;
    if (!(std::abs(det) > 1e-12)) return false;
    x -= (j11 * fx - j01 * fy) / det;
    y -= (j00 * fy - j01 * fx) / det;
  }
  return false;
}
}  // namespace

Ray CameraSet::PixelRay(size_t index, const Eigen::Vector2d& pixel) const {
  const Camera& c = images_[index].camera;
  const double yd = (pixel.y() - c.cy) / c.fy;
  const double xd = (pixel.x() - c.cx - c.skew * yd) / c.fx;
  Eigen::Vector2d n(xd, yd);
  if (c.HasDistortion() && !FastUndistort(c, Eigen::Vector2d(xd, yd), &n)) n = c.Undistort(Eigen::Vector2d(xd, yd));
  Ray r;
  r.origin = centers_in_world_[index];
  r.direction = (world_from_cam_rotations_[index] * Eigen::Vector3d(n.x(), n.y(), 1.0)).normalized();
  return r;
}

bool CameraSeesPoint(const Camera& c, const Eigen::Vector3d& p, double margin_px, Eigen::Vector2d* pixel) {
  if (!(p.z() > 0)) return false;
  const double x = p.x() / p.z(), y = p.y() / p.z();
  const double r2 = x * x + y * y;
  if (c.HasDistortion() && !(1.0 + r2 * (3.0 * c.k1 + r2 * (5.0 * c.k2 + r2 * 7.0 * c.k3)) > 0)) return false;
  *pixel = c.Project(p);
  return c.IsInImage(*pixel, margin_px);
}

CameraSet CameraSetFromNetwork(const CameraNetwork& network, const std::string& what) {
  try {
    return CameraSet(network.images);
  } catch (const InputError& e) {
    ThrowInput("{}: {}", what, e.what());
  }
}

CameraNetwork CameraSetToNetwork(const CameraSet& set) {
  CameraNetwork n;
  n.images = set.images();
  return n;
}

CameraSet CameraSetFromJson(const Json& j, const std::string& what) {
  return CameraSetFromNetwork(CameraNetworkFromJson(j, what), what);
}

CameraSet ReadCameraSetJson(const std::string& path) { return CameraSetFromNetwork(ReadCameraNetwork(path), path); }

Json CameraSetToJson(const CameraSet& set) { return CameraNetworkToJson(CameraSetToNetwork(set)); }

void WriteCameraSetJson(const std::string& path, const CameraSet& set) { WriteCameraNetwork(path, CameraSetToNetwork(set)); }

}  // namespace rivermetry
