// The camera network later stages read, built from the SfM stage's georeferenced COLMAP model. The type and
// its file format (`cameras.json`, "rivermetry.cameras/1": per image id, name, intrinsics and cam_from_world in
// world = project CRS coordinates) live in core/camera_network.h, the format's only reader and writer.
#pragma once

#include <string>

#include <Eigen/Core>

#include "core/camera_network.h"
#include "sfm/colmap_model.h"

namespace rivermetry {

// From a (georeferenced) COLMAP model; poses are copied unchanged, images sorted by id.
CameraNetwork CameraNetworkFromModel(const ColmapModel& model, const std::string& crs,
                                     const Eigen::Vector3d& local_origin);

}  // namespace rivermetry
