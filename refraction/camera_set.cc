#include "refraction/camera_set.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/error.h"

namespace rivermetry {

namespace {
constexpr int kMaxDenseId = 1 << 22;

double Number(const Json& j, const char* key, const std::string& what, bool required, double fallback = 0.0) {
  if (!j.contains(key)) {
    if (required) ThrowInput("{}: missing key '{}'", what, key);
    return fallback;
  }
  const Json& v = j.at(key);
  if (!v.is_number()) ThrowInput("{}: key '{}' must be a number (got {})", what, key, v.dump());
  const double x = v.get<double>();
  if (!std::isfinite(x)) ThrowInput("{}: key '{}' = {} is not finite", what, key, x);
  return x;
}

Eigen::VectorXd NumberArray(const Json& j, const char* key, int n, const std::string& what) {
  if (!j.contains(key)) ThrowInput("{}: missing key '{}'", what, key);
  const Json& a = j.at(key);
  if (!a.is_array() || static_cast<int>(a.size()) != n)
    ThrowInput("{}: key '{}' must be an array of {} numbers (got {})", what, key, n, a.dump());
  Eigen::VectorXd v(n);
  for (int k = 0; k < n; ++k) {
    if (!a[k].is_number()) ThrowInput("{}: {}[{}] must be a number (got {})", what, key, k, a[k].dump());
    v[k] = a[k].get<double>();
    if (!std::isfinite(v[k])) ThrowInput("{}: {}[{}] = {} is not finite", what, key, k, v[k]);
  }
  return v;
}

Camera CameraFromJsonObject(const Json& c, const std::string& what) {
  if (!c.is_object()) ThrowInput("{}: camera must be an object", what);
  Camera cam;
  const double w = Number(c, "width", what, true), h = Number(c, "height", what, true);
  if (w != std::floor(w) || h != std::floor(h) || w <= 0 || h <= 0 || w > 1e6 || h > 1e6)
    ThrowInput("{}: image size {} x {} is not a positive integer size", what, w, h);
  cam.width = static_cast<int>(w);
  cam.height = static_cast<int>(h);
  cam.fx = Number(c, "fx", what, true);
  cam.fy = Number(c, "fy", what, true);
  cam.cx = Number(c, "cx", what, true);
  cam.cy = Number(c, "cy", what, true);
  cam.skew = Number(c, "skew", what, false);
  cam.k1 = Number(c, "k1", what, false);
  cam.k2 = Number(c, "k2", what, false);
  cam.k3 = Number(c, "k3", what, false);
  cam.p1 = Number(c, "p1", what, false);
  cam.p2 = Number(c, "p2", what, false);
  try {
    cam.Check();
  } catch (const InputError& e) {
    ThrowInput("{}: {}", what, e.what());
  }
  return cam;
}

Json CameraToJsonObject(const Camera& c) {
  return Json{{"width", c.width}, {"height", c.height}, {"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy},
              {"skew", c.skew}, {"k1", c.k1}, {"k2", c.k2}, {"k3", c.k3}, {"p1", c.p1}, {"p2", c.p2}};
}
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

CameraSet CameraSetFromJson(const Json& j, const std::string& what) {
  if (!j.is_object()) ThrowInput("{}: the document must be a JSON object", what);
  std::map<std::string, Camera> shared;
  if (j.contains("cameras")) {
    const Json& cams = j.at("cameras");
    if (!cams.is_object()) ThrowInput("{}: 'cameras' must be an object keyed by camera id", what);
    for (auto it = cams.begin(); it != cams.end(); ++it)
      shared[it.key()] = CameraFromJsonObject(it.value(), what + ": cameras." + it.key());
  }
  if (!j.contains("images") || !j.at("images").is_array()) ThrowInput("{}: missing array 'images'", what);
  std::vector<RegisteredImage> images;
  const Json& arr = j.at("images");
  for (size_t k = 0; k < arr.size(); ++k) {
    const Json& e = arr[k];
    const std::string w = fmt::format("{}: images[{}]", what, k);
    if (!e.is_object()) ThrowInput("{} must be an object", w);
    RegisteredImage im;
    const double id = e.contains("image_id") || !e.contains("id") ? Number(e, "image_id", w, true) : Number(e, "id", w, true);
    if (id != std::floor(id) || id < 0 || id > 2147483647.0) ThrowInput("{}: image_id {} is not a non-negative integer", w, id);
    im.image_id = static_cast<int>(id);
    if (e.contains("name")) {
      if (!e.at("name").is_string()) ThrowInput("{}: 'name' must be a string", w);
      im.name = e.at("name").get<std::string>();
    }
    if (e.contains("camera")) {
      im.camera = CameraFromJsonObject(e.at("camera"), w + ".camera");
    } else if (e.contains("camera_id")) {
      const Json& cid = e.at("camera_id");
      const std::string key = cid.is_string() ? cid.get<std::string>() : cid.dump();
      auto it = shared.find(key);
      if (it == shared.end()) ThrowInput("{}: camera_id {} is not in 'cameras'", w, key);
      im.camera = it->second;
    } else {
      ThrowInput("{}: needs a 'camera' object or a 'camera_id'", w);
    }
    if (!e.contains("cam_from_world") || !e.at("cam_from_world").is_object())
      ThrowInput("{}: missing object 'cam_from_world'", w);
    const Json& p = e.at("cam_from_world");
    const std::string wp = w + ".cam_from_world";
    Eigen::Quaterniond q;
    Eigen::Vector3d t;
    if (p.contains("rotation_wxyz")) {  // sfm/camera_network.h layout
      const Eigen::VectorXd r = NumberArray(p, "rotation_wxyz", 4, wp), tr = NumberArray(p, "translation", 3, wp);
      q = Eigen::Quaterniond(r[0], r[1], r[2], r[3]);
      t = Eigen::Vector3d(tr[0], tr[1], tr[2]);
    } else {
      q = Eigen::Quaterniond(Number(p, "qw", wp, true), Number(p, "qx", wp, true), Number(p, "qy", wp, true),
                             Number(p, "qz", wp, true));
      t = Eigen::Vector3d(Number(p, "tx", wp, true), Number(p, "ty", wp, true), Number(p, "tz", wp, true));
    }
    const double qn = q.norm();
    if (!(qn > 1e-6)) ThrowInput("{}: quaternion has zero length", wp);
    if (std::abs(qn - 1.0) > 1e-3) ThrowInput("{}: quaternion is not unit length (norm {})", wp, qn);
    im.cam_from_world = Rigid3d(q.normalized(), t);
    images.push_back(std::move(im));
  }
  if (images.empty()) ThrowInput("{}: 'images' is empty", what);
  try {
    return CameraSet(std::move(images));
  } catch (const InputError& e) {
    ThrowInput("{}: {}", what, e.what());
  }
}

CameraSet ReadCameraSetJson(const std::string& path) { return CameraSetFromJson(LoadJsonFile(path), path); }

Json CameraSetToJson(const CameraSet& set) {
  Json images = Json::array();
  for (const RegisteredImage& im : set.images()) {
    const Eigen::Quaterniond& q = im.cam_from_world.rotation;
    const Eigen::Vector3d& t = im.cam_from_world.translation;
    const Eigen::Vector3d c = CameraCenterInWorld(im.cam_from_world);
    images.push_back(Json{{"id", im.image_id},
                          {"name", im.name},
                          {"camera", CameraToJsonObject(im.camera)},
                          {"cam_from_world",
                           {{"rotation_wxyz", {q.w(), q.x(), q.y(), q.z()}}, {"translation", {t.x(), t.y(), t.z()}}}},
                          {"center", {c.x(), c.y(), c.z()}}});
  }
  return Json{{"format", "rivermetry.cameras/1"}, {"images", images}};
}

void WriteCameraSetJson(const std::string& path, const CameraSet& set) { WriteJsonFile(path, CameraSetToJson(set)); }

}  // namespace rivermetry
