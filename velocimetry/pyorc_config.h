// Reader for pyorc's camera configuration JSON (OpenRiverCam): camera_matrix, dist_coeffs, height, width,
// gcps {src: pixels, dst: X,Y,Z, z_0: water level}, bbox (WKT POLYGON on the water), crs (WKT).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "velocimetry/resection.h"

namespace rivermetry {

struct PyorcCameraConfig {
  Camera camera;
  std::vector<GcpPixel> gcps;                 // ids "gcp1".. in file order
  double water_level_m = 0;                   // gcps.z_0
  bool has_water_level = false;
  std::vector<Eigen::Vector2d> bbox_polygon;  // closing vertex removed; empty when absent
  std::string crs;                            // "EPSG:<code>" when the WKT names one, else ""
};

// Throws InputError naming the file and key for missing or malformed fields.
PyorcCameraConfig ReadPyorcCameraConfig(const std::string& path);

// Parses "POLYGON ((x y, x y, ...))" (outer ring only); throws InputError naming `what`.
std::vector<Eigen::Vector2d> ParseWktPolygon(const std::string& wkt, const std::string& what);

}  // namespace rivermetry
