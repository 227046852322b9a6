#include "velocimetry/pyorc_config.h"

#include <cmath>
#include <sstream>

#include "core/config.h"
#include "core/error.h"

namespace rivermetry {

std::vector<Eigen::Vector2d> ParseWktPolygon(const std::string& wkt, const std::string& what) {
  const size_t a = wkt.find("((");
  const size_t b = wkt.find(')', a == std::string::npos ? 0 : a);
  if (wkt.find("POLYGON") == std::string::npos || a == std::string::npos || b == std::string::npos)
    ThrowInput("{}: not a WKT POLYGON ((x y, ...)): '{}'", what, wkt.substr(0, 80));
  std::vector<Eigen::Vector2d> pts;
  std::stringstream ss(wkt.substr(a + 2, b - a - 2));
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::stringstream is(item);
    std::string xs, ys;
    is >> xs >> ys;
    pts.emplace_back(ParseDouble(xs, what + " x"), ParseDouble(ys, what + " y"));
  }
  if (pts.size() >= 2 && (pts.front() - pts.back()).norm() < 1e-9) pts.pop_back();
  if (pts.size() < 3) ThrowInput("{}: polygon with {} distinct vertices (need >= 3)", what, pts.size());
  return pts;
}

PyorcCameraConfig ReadPyorcCameraConfig(const std::string& path) {
  const Json j = LoadJsonFile(path, uint64_t(16) << 20);
  PyorcCameraConfig c;
  auto need = [&](const Json& node, const char* key) -> const Json& {
    if (!node.is_object() || !node.contains(key)) ThrowInput("{}: missing key '{}'", path, key);
    return node.at(key);
  };
  auto num = [&](const Json& v, const std::string& what) {
    if (!v.is_number()) ThrowInput("{}: '{}' is not a number", path, what);
    const double d = v.get<double>();
    if (!std::isfinite(d)) ThrowInput("{}: '{}' is not finite", path, what);
    return d;
  };
  try {
    const Json& K = need(j, "camera_matrix");
    if (!K.is_array() || K.size() != 3) ThrowInput("{}: 'camera_matrix' must be 3x3", path);
    Eigen::Matrix3d Km;
    for (int r = 0; r < 3; ++r) {
      if (!K[r].is_array() || K[r].size() != 3) ThrowInput("{}: 'camera_matrix' must be 3x3", path);
      for (int col = 0; col < 3; ++col) Km(r, col) = num(K[r][col], fmt::format("camera_matrix[{}][{}]", r, col));
    }
    std::vector<double> dist;
    if (j.contains("dist_coeffs")) {
      for (const auto& d : j["dist_coeffs"]) dist.push_back(num(d.is_array() && !d.empty() ? d[0] : d, "dist_coeffs"));
    }
    while (dist.size() < 5) dist.push_back(0.0);
    const int w = int(num(need(j, "width"), "width")), h = int(num(need(j, "height"), "height"));
    c.camera = Camera::FromK(Km, dist, w, h);
    c.camera.Check();
    const Json& g = need(j, "gcps");
    const Json& src = need(g, "src");
    const Json& dst = need(g, "dst");
    if (!src.is_array() || !dst.is_array() || src.size() != dst.size())
      ThrowInput("{}: 'gcps.src' and 'gcps.dst' must be lists of equal length", path);
    for (size_t i = 0; i < src.size(); ++i) {
      GcpPixel p;
      p.id = fmt::format("gcp{}", i + 1);
      if (src[i].size() != 2 || dst[i].size() != 3)
        ThrowInput("{}: gcps entry {} must have 2 pixel and 3 world coordinates", path, i);
      p.pixel = Eigen::Vector2d(num(src[i][0], "gcps.src"), num(src[i][1], "gcps.src"));
      p.point_in_world =
          Eigen::Vector3d(num(dst[i][0], "gcps.dst"), num(dst[i][1], "gcps.dst"), num(dst[i][2], "gcps.dst"));
      c.gcps.push_back(p);
    }
    if (g.contains("z_0") && !g["z_0"].is_null()) {
      c.water_level_m = num(g["z_0"], "gcps.z_0");
      c.has_water_level = true;
    }
    if (j.contains("bbox") && j["bbox"].is_string()) c.bbox_polygon = ParseWktPolygon(j["bbox"].get<std::string>(), path + ": bbox");
    if (j.contains("crs") && j["crs"].is_string()) {
      const std::string crs = j["crs"].get<std::string>();
      const size_t k = crs.rfind("ID[\"EPSG\",");
      if (k != std::string::npos) {
        const size_t s = k + 10, e = crs.find(']', s);
        c.crs = "EPSG:" + crs.substr(s, e - s);
      }
    }
  } catch (const nlohmann::json::exception& e) {
    ThrowInput("{}: unexpected JSON structure ({})", path, e.what());
  }
  return c;
}

}  // namespace rivermetry
