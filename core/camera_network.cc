#include "core/camera_network.h"

#include <cmath>
#include <map>
#include <set>

#include <fmt/format.h>

#include "core/error.h"

namespace rivermetry {

const NetworkImage* CameraNetwork::Find(int32_t image_id) const {
  for (const auto& im : images)
    if (im.image_id == image_id) return &im;
  return nullptr;
}

const NetworkImage* CameraNetwork::FindByName(const std::string& name) const {
  for (const auto& im : images)
    if (im.name == name) return &im;
  return nullptr;
}

namespace {

Json Vec(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

double Number(const Json& j, const char* key, const std::string& what, bool required, double fallback = 0.0) {
  if (!j.is_object() || !j.contains(key)) {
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

Rigid3d PoseFromJsonObject(const Json& p, const std::string& wp) {
  Eigen::Quaterniond q;
  Eigen::Vector3d t;
  if (p.contains("rotation_wxyz")) {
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
  return Rigid3d(q.normalized(), t);
}

}  // namespace

Json CameraNetworkToJson(const CameraNetwork& n) {
  Json j;
  j["format"] = kCameraNetworkFormat;
  j["crs"] = n.crs;
  j["local_origin"] = Vec(n.local_origin);
  Json arr = Json::array();
  for (const auto& im : n.images) {
    const Eigen::Quaterniond& q = im.cam_from_world.rotation;
    arr.push_back({{"id", im.image_id},
                   {"name", im.name},
                   {"camera", CameraToJsonObject(im.camera)},
                   {"cam_from_world",
                    {{"rotation_wxyz", {q.w(), q.x(), q.y(), q.z()}}, {"translation", Vec(im.cam_from_world.translation)}}},
                   {"center", Vec(CameraCenterInWorld(im.cam_from_world))}});
  }
  j["images"] = arr;
  return j;
}

void WriteCameraNetwork(const std::string& path, const CameraNetwork& n) { WriteJsonFile(path, CameraNetworkToJson(n)); }

CameraNetwork CameraNetworkFromJson(const Json& j, const std::string& what) {
  if (!j.is_object()) ThrowInput("{}: the document must be a JSON object", what);
  if (j.contains("format") && !(j.at("format").is_string() && j.at("format").get<std::string>() == kCameraNetworkFormat))
    ThrowInput("{}: not a rivermetry camera network (field 'format' is {}, must be '{}')", what, j.at("format").dump(),
               kCameraNetworkFormat);
  CameraNetwork n;
  if (j.contains("crs")) {
    if (!j.at("crs").is_string()) ThrowInput("{}: 'crs' must be a string", what);
    n.crs = j.at("crs").get<std::string>();
  }
  if (j.contains("local_origin")) {
    const Eigen::VectorXd o = NumberArray(j, "local_origin", 3, what);
    n.local_origin = Eigen::Vector3d(o[0], o[1], o[2]);
  }
  std::map<std::string, Camera> shared;
  if (j.contains("cameras")) {
    const Json& cams = j.at("cameras");
    if (!cams.is_object()) ThrowInput("{}: 'cameras' must be an object keyed by camera id", what);
    for (auto it = cams.begin(); it != cams.end(); ++it)
      shared[it.key()] = CameraFromJsonObject(it.value(), what + ": cameras." + it.key());
  }
  if (!j.contains("images") || !j.at("images").is_array()) ThrowInput("{}: missing array 'images'", what);
  const Json& arr = j.at("images");
  if (arr.empty()) ThrowInput("{}: 'images' is empty", what);
  std::set<int32_t> ids;
  for (size_t k = 0; k < arr.size(); ++k) {
    const Json& e = arr[k];
    const std::string w = fmt::format("{}: images[{}]", what, k);
    if (!e.is_object()) ThrowInput("{} must be an object", w);
    NetworkImage im;
    const double id = e.contains("image_id") || !e.contains("id") ? Number(e, "image_id", w, true) : Number(e, "id", w, true);
    if (id != std::floor(id) || id < 0 || id > 2147483647.0) ThrowInput("{}: image_id {} is not a non-negative integer", w, id);
    im.image_id = static_cast<int32_t>(id);
    if (!ids.insert(im.image_id).second) ThrowInput("{}: duplicate image_id {}", w, im.image_id);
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
    im.cam_from_world = PoseFromJsonObject(e.at("cam_from_world"), w + ".cam_from_world");
    n.images.push_back(std::move(im));
  }
  return n;
}

CameraNetwork ReadCameraNetwork(const std::string& path) { return CameraNetworkFromJson(LoadJsonFile(path), path); }

}  // namespace rivermetry
