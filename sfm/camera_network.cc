#include "sfm/camera_network.h"

#include <algorithm>
#include <cmath>
#include <set>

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

CameraNetwork CameraNetworkFromModel(const ColmapModel& model, const std::string& crs,
                                     const Eigen::Vector3d& local_origin) {
  CameraNetwork n;
  n.crs = crs;
  n.local_origin = local_origin;
  for (const auto& [id, im] : model.images) {
    NetworkImage ni;
    ni.image_id = static_cast<int32_t>(id);
    ni.name = im.name;
    ni.camera = model.cameras.at(im.camera_id).ToCamera();
    ni.cam_from_world = im.CamFromWorld();
    n.images.push_back(ni);
  }
  return n;
}

namespace {
Json Vec(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

double Field(const Json& o, const char* key, const std::string& where) {
  if (!o.is_object() || !o.contains(key)) ThrowInput("{}: missing field '{}'", where, key);
  const Json& v = o.at(key);
  if (!v.is_number()) ThrowInput("{}: field '{}' is not a number", where, key);
  const double d = v.get<double>();
  if (!std::isfinite(d)) ThrowInput("{}: field '{}' is not finite", where, key);
  return d;
}

Eigen::Vector3d Vec3(const Json& o, const char* key, const std::string& where) {
  if (!o.contains(key) || !o.at(key).is_array() || o.at(key).size() != 3)
    ThrowInput("{}: field '{}' must be an array of 3 numbers", where, key);
  Eigen::Vector3d v;
  for (int k = 0; k < 3; ++k) {
    const Json& e = o.at(key)[k];
    if (!e.is_number() || !std::isfinite(e.get<double>()))
      ThrowInput("{}: field '{}'[{}] is not a finite number", where, key, k);
    v[k] = e.get<double>();
  }
  return v;
}
}  // namespace

Json CameraNetworkToJson(const CameraNetwork& n) {
  Json j;
  j["format"] = "rivermetry.cameras/1";
  j["crs"] = n.crs;
  j["local_origin"] = Vec(n.local_origin);
  Json arr = Json::array();
  for (const auto& im : n.images) {
    const Camera& c = im.camera;
    const Eigen::Quaterniond q = im.cam_from_world.rotation;
    arr.push_back({{"id", im.image_id},
                   {"name", im.name},
                   {"camera",
                    {{"width", c.width}, {"height", c.height}, {"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx},
                     {"cy", c.cy}, {"skew", c.skew}, {"k1", c.k1}, {"k2", c.k2}, {"k3", c.k3}, {"p1", c.p1},
                     {"p2", c.p2}}},
                   {"cam_from_world",
                    {{"rotation_wxyz", {q.w(), q.x(), q.y(), q.z()}}, {"translation", Vec(im.cam_from_world.translation)}}},
                   {"center", Vec(CameraCenterInWorld(im.cam_from_world))}});
  }
  j["images"] = arr;
  return j;
}

CameraNetwork CameraNetworkFromJson(const Json& j, const std::string& name) {
  if (!j.is_object() || j.value("format", std::string()) != "rivermetry.cameras/1")
    ThrowInput("{}: not a rivermetry camera network (field 'format' must be 'rivermetry.cameras/1')", name);
  CameraNetwork n;
  if (j.contains("crs") && j["crs"].is_string()) n.crs = j["crs"].get<std::string>();
  if (j.contains("local_origin")) n.local_origin = Vec3(j, "local_origin", name);
  if (!j.contains("images") || !j["images"].is_array()) ThrowInput("{}: missing array 'images'", name);
  std::set<int32_t> ids;
  for (size_t i = 0; i < j["images"].size(); ++i) {
    const Json& e = j["images"][i];
    const std::string where = fmt::format("{}: images[{}]", name, i);
    NetworkImage im;
    const double id = Field(e, "id", where);
    if (id < 0 || id > 2147483647.0 || id != std::floor(id)) ThrowInput("{}: invalid id {}", where, id);
    im.image_id = static_cast<int32_t>(id);
    if (!ids.insert(im.image_id).second) ThrowInput("{}: duplicate id {}", where, im.image_id);
    if (!e.contains("name") || !e["name"].is_string()) ThrowInput("{}: missing string field 'name'", where);
    im.name = e["name"].get<std::string>();
    if (!e.contains("camera")) ThrowInput("{}: missing object 'camera'", where);
    const Json& c = e["camera"];
    const std::string cw = where + ".camera";
    im.camera.width = static_cast<int>(Field(c, "width", cw));
    im.camera.height = static_cast<int>(Field(c, "height", cw));
    im.camera.fx = Field(c, "fx", cw);
    im.camera.fy = Field(c, "fy", cw);
    im.camera.cx = Field(c, "cx", cw);
    im.camera.cy = Field(c, "cy", cw);
    for (auto [key, dst] : {std::pair<const char*, double*>{"skew", &im.camera.skew}, {"k1", &im.camera.k1},
                            {"k2", &im.camera.k2}, {"k3", &im.camera.k3}, {"p1", &im.camera.p1}, {"p2", &im.camera.p2}})
      if (c.contains(key)) *dst = Field(c, key, cw);
    try {
      im.camera.Check();
    } catch (const InputError& err) {
      ThrowInput("{}: {}", cw, err.what());
    }
    if (!e.contains("cam_from_world")) ThrowInput("{}: missing object 'cam_from_world'", where);
    const Json& p = e["cam_from_world"];
    const std::string pw = where + ".cam_from_world";
    if (!p.contains("rotation_wxyz") || !p["rotation_wxyz"].is_array() || p["rotation_wxyz"].size() != 4)
      ThrowInput("{}: 'rotation_wxyz' must be an array of 4 numbers", pw);
    double q[4];
    for (int k = 0; k < 4; ++k) {
      const Json& v = p["rotation_wxyz"][k];
      if (!v.is_number() || !std::isfinite(v.get<double>())) ThrowInput("{}: rotation_wxyz[{}] is not finite", pw, k);
      q[k] = v.get<double>();
    }
    const Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
    if (quat.norm() < 1e-9) ThrowInput("{}: rotation_wxyz has zero norm", pw);
    im.cam_from_world = Rigid3d(quat, Vec3(p, "translation", pw));
    n.images.push_back(im);
  }
  std::sort(n.images.begin(), n.images.end(),
            [](const NetworkImage& a, const NetworkImage& b) { return a.image_id < b.image_id; });
  return n;
}

void WriteCameraNetwork(const std::string& path, const CameraNetwork& n) { WriteJsonFile(path, CameraNetworkToJson(n)); }

CameraNetwork ReadCameraNetwork(const std::string& path) { return CameraNetworkFromJson(LoadJsonFile(path), path); }

}  // namespace rivermetry
