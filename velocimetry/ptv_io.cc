#include "velocimetry/ptv_io.h"

#include <cmath>
#include <set>

#include "core/config.h"
#include "core/csv.h"
#include "core/error.h"

namespace rivermetry {

Rigid3d ReadPoseJson(const std::string& path) {
  const Json j = LoadJsonFile(path, uint64_t(64) << 20);
  const Json& p = j.contains("cam_from_world") ? j["cam_from_world"] : j;
  if (!p.contains("qvec_wxyz") || !p.contains("tvec"))
    ThrowInput("{}: a pose needs 'qvec_wxyz' [w,x,y,z] and 'tvec' [x,y,z] (cam_from_world)", path);
  const Json& q = p["qvec_wxyz"];
  const Json& t = p["tvec"];
  if (!q.is_array() || q.size() != 4 || !t.is_array() || t.size() != 3)
    ThrowInput("{}: 'qvec_wxyz' must have 4 and 'tvec' 3 numbers", path);
  double v[7];
  for (int i = 0; i < 4; ++i) {
    if (!q[i].is_number()) ThrowInput("{}: qvec_wxyz[{}] is not a number", path, i);
    v[i] = q[i].get<double>();
  }
  for (int i = 0; i < 3; ++i) {
    if (!t[i].is_number()) ThrowInput("{}: tvec[{}] is not a number", path, i);
    v[4 + i] = t[i].get<double>();
  }
  const Eigen::Quaterniond quat(v[0], v[1], v[2], v[3]);
  if (!(std::abs(quat.norm() - 1.0) < 1e-3))
    ThrowInput("{}: qvec_wxyz has norm {} (must be a unit quaternion)", path, quat.norm());
  return Rigid3d(quat, Eigen::Vector3d(v[4], v[5], v[6]));
}

void WritePoseJson(const std::string& path, const Rigid3d& cam_from_world) {
  const Eigen::Quaterniond& q = cam_from_world.rotation;
  const Eigen::Vector3d& t = cam_from_world.translation;
  const Eigen::Vector3d c = CameraCenterInWorld(cam_from_world);
  Json j;
  j["cam_from_world"] = {{"qvec_wxyz", {q.w(), q.x(), q.y(), q.z()}}, {"tvec", {t.x(), t.y(), t.z()}}};
  j["center_in_world"] = {c.x(), c.y(), c.z()};
  WriteJsonFile(path, j);
}

std::map<int64_t, Rigid3d> ReadPosesCsv(const std::string& path) {
  const CsvTable t = CsvTable::Read(path);
  const int cf = t.Column("frame"), cw = t.Column("qw"), cx = t.Column("qx"), cy = t.Column("qy"),
            cz = t.Column("qz"), tx = t.Column("tx"), ty = t.Column("ty"), tz = t.Column("tz");
  std::map<int64_t, Rigid3d> out;
  for (size_t r = 0; r < t.rows(); ++r) {
    const Eigen::Quaterniond q(t.Number(r, cw), t.Number(r, cx), t.Number(r, cy), t.Number(r, cz));
    if (!(std::abs(q.norm() - 1.0) < 1e-3))
      ThrowInput("{}:{}: quaternion norm {} (must be a unit quaternion)", path, t.LineOf(r), q.norm());
    const int64_t f = t.Integer(r, cf);
    if (out.count(f)) ThrowInput("{}:{}: frame {} appears twice", path, t.LineOf(r), f);
    out[f] = Rigid3d(q, Eigen::Vector3d(t.Number(r, tx), t.Number(r, ty), t.Number(r, tz)));
  }
  if (out.empty()) ThrowInput("{}: no poses", path);
  return out;
}

std::vector<GcpPixel> JoinGcpObservations(const std::string& gcp_csv, const std::string& observations_csv,
                                          const std::string& image) {
  const std::vector<Gcp> gcps = ReadGcps(gcp_csv);
  const std::vector<ImageObservation> obs = ReadImageObservations(observations_csv);
  std::map<std::string, Eigen::Vector3d> world;
  for (const auto& g : gcps)
    if (!g.is_check) world[g.id] = g.point_in_world;
  std::vector<GcpPixel> out;
  std::set<std::string> seen;
  for (const auto& o : obs) {
    if (!image.empty() && o.image != image) continue;
    const auto it = world.find(o.id);
    if (it == world.end()) continue;
    if (!seen.insert(o.id).second)
      ThrowInput("{}: GCP '{}' is observed more than once{}; select one image", observations_csv, o.id,
                 image.empty() ? "" : " in image " + image);
    out.push_back({o.id, it->second, o.pixel});
  }
  return out;
}

}  // namespace rivermetry
