#include "apps/video_input_flags.h"

#include <CLI/CLI.hpp>

#include "velocimetry/ptv_stage.h"

namespace rivermetry {

void AddVideoInputFlags(CLI::App* sub, PtvStageInputs* in, std::string* out_dir) {
  sub->add_option("--video", in->video, "river video (or a folder of frames)")->required();
  sub->add_option("--out", *out_dir, "output directory")->required();
  sub->add_option("--camera", in->camera_file, "camera file (OpenCV YAML, interior orientation YAML, COLMAP line)");
  sub->add_option("--intrinsics", in->intrinsics,
                  "given: the camera's; estimate: focal and pose from >= 4 GCPs on the water surface (planar pose, "
                  "--camera optional)");
  sub->add_option("--pyorc-config", in->pyorc_config, "pyorc camera configuration JSON (camera, GCPs, z_0, bbox, crs)");
  sub->add_option("--gcps", in->gcps_csv, "GCP CSV id,X,Y,Z (with --gcp-pixels)");
  sub->add_option("--gcp-pixels", in->gcp_pixels_csv, "GCP pixels CSV image,id,x,y in the first used frame");
  sub->add_option("--gcp-image", in->gcp_image, "image name selecting rows of --gcp-pixels (default: all)");
  sub->add_option("--pose", in->pose_json, "given pose JSON (qvec_wxyz, tvec: cam_from_world) instead of resection");
  sub->add_option("--poses-csv", in->poses_csv, "per-frame poses CSV frame,qw,qx,qy,qz,tx,ty,tz (moving camera)");
  sub->add_option("--water-level", in->water_level_m, "water surface height in m (default: pyorc z_0)");
  sub->add_option("--water-level-json", in->water_level_json,
                  "water-level JSON {water_level_m, ...} (water-level stage)");
  sub->add_option("--crs", in->crs, "CRS of the world coordinates for the GeoJSON/GeoTIFF, e.g. EPSG:28992");
  sub->add_option("--mask", in->mask_image, "search mask image (non-zero = water)");
  sub->add_option("--mesh", in->mesh_ply, "surface mesh PLY (world) clipped below the water level for the mask");
  sub->add_option("--cloud", in->cloud_ply, "surface point cloud PLY (world) clipped below the water level");
  sub->add_option("--water-polygon", in->water_polygon_csv, "water outline CSV X,Y (world) for the mask");
}

}  // namespace rivermetry
