// The documented example project (examples/project.yaml) copied into a temporary folder with empty
// placeholders for its input files: what the project-file tests parse and edit.
#pragma once

#include <filesystem>
#include <string>

#include "core/file_util.h"
#include "tests/test_util.h"

namespace rivermetry::testing {

inline std::string ExampleProject(const std::string& name) {
  namespace fs = std::filesystem;
  const std::string dir = TempDir(name);
  fs::copy_file(std::string(RIVERMETRY_SOURCE_DIR) + "/examples/project.yaml", dir + "/project.yaml",
                fs::copy_options::overwrite_existing);
  fs::create_directories(dir + "/photos");
  fs::create_directories(dir + "/cameras");
  for (const char* f : {"cameras/survey_camera.yaml", "gcps.csv", "gcp_observations.csv", "waterline_observations.csv",
                        "sections.geojson", "video_bridge.mp4", "cameras/bridge_camera.yaml", "bridge_gcps.csv",
                        "video_uav.mp4", "cameras/uav_camera.yaml", "uav_gcps.csv"})
    WriteFileAtomic(dir + "/" + f, "");
  return dir;
}

}  // namespace rivermetry::testing
