// Input helpers for the PTV stage: poses and GCP observations from files.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/geometry.h"
#include "velocimetry/resection.h"

namespace rivermetry {

// A pose JSON: {"qvec_wxyz": [w,x,y,z], "tvec": [x,y,z]} (cam_from_world, COLMAP convention), either at the
// top level or under "cam_from_world" (the layout resection.json is written in).
Rigid3d ReadPoseJson(const std::string& path);
// Writes what ReadPoseJson reads (atomically): {"cam_from_world": {"qvec_wxyz", "tvec"}, "center_in_world"}.
void WritePoseJson(const std::string& path, const Rigid3d& cam_from_world);

// Per-frame poses CSV with columns frame, qw, qx, qy, qz, tx, ty, tz (cam_from_world), e.g. the virtual
// river's truth/video_<view>_poses.csv.
std::map<int64_t, Rigid3d> ReadPosesCsv(const std::string& path);

// GCPs (id,X,Y,Z CSV, core ReadGcps) joined by id with their pixels (image,id,x,y CSV). `image` selects the
// rows of one image ("" = all rows, which must then name each id once). Check points are left out.
std::vector<GcpPixel> JoinGcpObservations(const std::string& gcp_csv, const std::string& observations_csv,
                                          const std::string& image = "");

}  // namespace rivermetry
