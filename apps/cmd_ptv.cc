// `rivermetry ptv` — particle tracking velocimetry on a river video (the FlowVelo workflow): pose by
// resection from GCPs (or a given pose), search mask (surface mesh/cloud clipped at the water level, a
// water polygon or a mask image), detection + NCC tracking in the original frames, filters, georeferencing
// on the water plane. Writes tracks (CSV, GeoJSON), velocities, pictures, summary.json, resection.json and
// options.json into --out.
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "apps/option_flags.h"
#include "velocimetry/ptv_stage.h"

namespace rivermetry {
namespace {

void SetupPtv(CLI::App* sub) {
  struct Args {
    PtvStageInputs in;
    PtvStageOptions options;
    OptionTable table;
    std::string out;
  };
  auto a = std::make_shared<Args>();
  PtvStageInputs& in = a->in;
  sub->add_option("--video", in.video, "river video (or a folder of frames)")->required();
  sub->add_option("--out", a->out, "output directory")->required();
  sub->add_option("--camera", in.camera_file, "camera file (OpenCV YAML, interior orientation YAML, COLMAP line)");
  sub->add_option("--pyorc-config", in.pyorc_config, "pyorc camera configuration JSON (camera, GCPs, z_0, bbox, crs)");
  sub->add_option("--gcps", in.gcps_csv, "GCP CSV id,X,Y,Z (with --gcp-pixels)");
  sub->add_option("--gcp-pixels", in.gcp_pixels_csv, "GCP pixels CSV image,id,x,y in the first used frame");
  sub->add_option("--gcp-image", in.gcp_image, "image name selecting rows of --gcp-pixels (default: all)");
  sub->add_option("--pose", in.pose_json, "given pose JSON (qvec_wxyz, tvec: cam_from_world) instead of resection");
  sub->add_option("--poses-csv", in.poses_csv, "per-frame poses CSV frame,qw,qx,qy,qz,tx,ty,tz (moving camera)");
  sub->add_option("--water-level", in.water_level_m, "water surface height in m (default: pyorc z_0)");
  sub->add_option("--water-level-json", in.water_level_json, "water-level JSON {water_level_m, ...} (water-level stage)");
  sub->add_option("--crs", in.crs, "CRS of the world coordinates for the GeoJSON, e.g. EPSG:28992");
  sub->add_option("--mask", in.mask_image, "search mask image (non-zero = water)");
  sub->add_option("--mesh", in.mesh_ply, "surface mesh PLY (world) clipped below the water level for the mask");
  sub->add_option("--cloud", in.cloud_ply, "surface point cloud PLY (world) clipped below the water level");
  sub->add_option("--water-polygon", in.water_polygon_csv, "water outline CSV X,Y (world) for the mask");
  DescribeOptions(a->table.Root(), a->options);
  OptionFlags flags(sub, a->table);
  sub->callback([a]() {
    const PtvStageResult r = RunPtvStage(a->in, a->options, a->out);
    std::cout << fmt::format("ptv: {} frames, {} tracks, {} kept; speed median {:.3f} m/s (p10 {:.3f}, p90 {:.3f}); "
                             "wrote {}\n",
                             r.report.frames.frames_delivered, r.report.tracks_total, r.report.tracks_kept,
                             r.report.speed_median_m_s, r.report.speed_p10_m_s, r.report.speed_p90_m_s, a->out);
  });
}

const bool kPtv = RegisterCommand({"ptv", "Particle tracking velocimetry on a river video (tracks, velocities)", SetupPtv});

}  // namespace
}  // namespace rivermetry
