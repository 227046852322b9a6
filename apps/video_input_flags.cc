#include "apps/video_input_flags.h"

#include <CLI/CLI.hpp>

#include "velocimetry/ptv_stage.h"

namespace rivermetry {

const std::vector<VideoInputSpec>& VideoInputSpecs() {
  using In = PtvStageInputs;
  static const std::vector<VideoInputSpec> specs = {
      {"video", "river video (or a folder of frames)", &In::video, nullptr, true},
      {"camera", "camera file (OpenCV YAML, interior orientation YAML, COLMAP line)", &In::camera_file},
      {"intrinsics",
       "given: the camera's; estimate: focal and pose from >= 4 GCPs on the water surface (planar pose, --camera "
       "optional)",
       &In::intrinsics},
      {"pyorc-config", "pyorc camera configuration JSON (camera, GCPs, z_0, bbox, crs)", &In::pyorc_config},
      {"gcps", "GCP CSV id,X,Y,Z (with --gcp-pixels)", &In::gcps_csv},
      {"gcp-pixels", "GCP pixels CSV image,id,x,y in the first used frame", &In::gcp_pixels_csv},
      {"gcp-image", "image name selecting rows of --gcp-pixels (default: all)", &In::gcp_image},
      {"pose", "given pose JSON (qvec_wxyz, tvec: cam_from_world) instead of resection", &In::pose_json},
      {"poses-csv", "per-frame poses CSV frame,qw,qx,qy,qz,tx,ty,tz (moving camera)", &In::poses_csv},
      {"water-level", "water surface height in m (default: pyorc z_0)", nullptr, &In::water_level_m},
      {"water-level-json", "water-level JSON {water_level_m, ...} (water-level stage)", &In::water_level_json},
      {"crs", "CRS of the world coordinates for the GeoJSON/GeoTIFF, e.g. EPSG:28992", &In::crs},
      {"mask", "search mask image (non-zero = water)", &In::mask_image},
      {"mesh", "surface mesh PLY (world) clipped below the water level for the mask", &In::mesh_ply},
      {"cloud", "surface point cloud PLY (world) clipped below the water level", &In::cloud_ply},
      {"water-polygon", "water outline CSV X,Y (world) for the mask", &In::water_polygon_csv},
  };
  return specs;
}

void AddVideoInputFlags(CLI::App* sub, PtvStageInputs* in, std::string* out_dir) {
  for (const VideoInputSpec& s : VideoInputSpecs()) {
    CLI::Option* o = s.text ? sub->add_option("--" + s.flag, in->*s.text, s.help)
                            : sub->add_option("--" + s.flag, in->*s.number, s.help);
    if (s.required) o->required();
    if (s.flag == "video") sub->add_option("--out", *out_dir, "output directory")->required();
  }
}

}  // namespace rivermetry
