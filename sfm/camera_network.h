// The camera network later stages read: per image its name, id, intrinsics and cam_from_world pose in
// world (project CRS) coordinates, stored as `cameras.json` (layout in docs/sfm.md):
//
//   { "format": "rivermetry.cameras/1", "crs": "...", "local_origin": [x, y, z],
//     "images": [ { "id": 1, "name": "img_0001.jpg",
//                   "camera": { "width":..., "height":..., "fx":..., "fy":..., "cx":..., "cy":..., "skew": 0,
//                               "k1":..., "k2":..., "k3":..., "p1":..., "p2":... },
//                   "cam_from_world": { "rotation_wxyz": [w, x, y, z], "translation": [tx, ty, tz] },
//                   "center": [X, Y, Z] }, ... ] }
//
// Intrinsics use rivermetry's pixel convention (centre of the top-left pixel at (0, 0)).
#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/config.h"
#include "core/geometry.h"
#include "sfm/colmap_model.h"

namespace rivermetry {

struct NetworkImage {
  int32_t image_id = -1;
  std::string name;
  Camera camera;
  Rigid3d cam_from_world;   // world = project CRS
};

struct CameraNetwork {
  std::string crs;                                       // e.g. "EPSG:32633" ("" if unknown)
  Eigen::Vector3d local_origin = Eigen::Vector3d::Zero();  // suggested local origin for float APIs
  std::vector<NetworkImage> images;                      // sorted by image id
  const NetworkImage* Find(int32_t image_id) const;
  const NetworkImage* FindByName(const std::string& name) const;
};

// From a (georeferenced) COLMAP model; poses are copied unchanged.
CameraNetwork CameraNetworkFromModel(const ColmapModel& model, const std::string& crs,
                                     const Eigen::Vector3d& local_origin);
Json CameraNetworkToJson(const CameraNetwork& network);
CameraNetwork CameraNetworkFromJson(const Json& j, const std::string& name);
void WriteCameraNetwork(const std::string& path, const CameraNetwork& network);
// Throws InputError naming the file and the image/field on any missing or invalid value.
CameraNetwork ReadCameraNetwork(const std::string& path);

}  // namespace rivermetry
