// The camera network file `cameras.json` ("rivermetry.cameras/1"): per registered image its id, name,
// intrinsics and cam_from_world pose in world (project CRS) coordinates. Written by the SfM stage
// (sfm/camera_network.h builds it from the COLMAP model), read by refraction, water-level and ptv. This is the
// only reader and writer of the format (layout in docs/sfm.md):
//
//   { "format": "rivermetry.cameras/1", "crs": "...", "local_origin": [x, y, z],
//     "images": [ { "id": 1, "name": "img_0001.jpg",
//                   "camera": { "width":..., "height":..., "fx":..., "fy":..., "cx":..., "cy":..., "skew": 0,
//                               "k1":..., "k2":..., "k3":..., "p1":..., "p2":... },
//                   "cam_from_world": { "rotation_wxyz": [w, x, y, z], "translation": [tx, ty, tz] },
//                   "center": [X, Y, Z] }, ... ] }
//
// Also read (hand-made files, docs/refraction.md): no "format" key (if present it must be the one above);
// "image_id" for "id"; a pose {"qw","qx","qy","qz","tx","ty","tz"}; intrinsics shared through a top-level
// "cameras": {"1": {...}} object referenced by "camera_id". skew and k1..p2 may be omitted (0), "name" may be
// omitted (""), "crs" ("") and "local_origin" (0) too; "center" is ignored (recomputed from the pose).
// Intrinsics use rivermetry's pixel convention (centre of the top-left pixel at (0, 0)); cam_from_world maps
// world points into the camera frame (x right, y down, z forward); quaternions must be unit length (1e-3).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/config.h"
#include "core/geometry.h"

namespace rivermetry {

inline constexpr const char* kCameraNetworkFormat = "rivermetry.cameras/1";

struct NetworkImage {
  int32_t image_id = -1;    // the id used by the dense cloud's observations (non-negative, unique)
  std::string name;         // image file name ("" when the file has none)
  Camera camera;            // interior orientation
  Rigid3d cam_from_world;   // world = project CRS
};

struct CameraNetwork {
  std::string crs;                                         // e.g. "EPSG:32633" ("" if unknown)
  Eigen::Vector3d local_origin = Eigen::Vector3d::Zero();  // suggested local origin for float APIs
  std::vector<NetworkImage> images;                        // file order (the SfM stage writes them by id)
  const NetworkImage* Find(int32_t image_id) const;
  const NetworkImage* FindByName(const std::string& name) const;
};

Json CameraNetworkToJson(const CameraNetwork& network);
void WriteCameraNetwork(const std::string& path, const CameraNetwork& network);

// Throws InputError naming `name` (the file), the image index and the field on any missing or invalid value:
// a "format" other than rivermetry.cameras/1, no or an empty "images" array, a missing/negative/non-integer or
// duplicate id, an invalid camera (Camera::Check), a non-finite or non-unit pose.
CameraNetwork CameraNetworkFromJson(const Json& j, const std::string& name);
// The file is read with LoadJsonFile's size bound.
CameraNetwork ReadCameraNetwork(const std::string& path);

}  // namespace rivermetry
