// `rivermetry ptv` — particle tracking velocimetry on a river video (the FlowVelo workflow): pose by
// resection from GCPs (or a given pose), search mask (surface mesh/cloud clipped at the water level, a
// water polygon or a mask image), detection + NCC tracking in the original frames, filters, georeferencing
// on the water plane. Writes tracks (CSV, GeoJSON), velocities, pictures, summary.json, resection.json and
// options.json into --out.
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "core/camera.h"
#include "core/config.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/ply.h"
#include "velocimetry/ptv.h"
#include "velocimetry/ptv_io.h"
#include "velocimetry/pyorc_config.h"
#include "velocimetry/resection.h"
#include "velocimetry/search_mask.h"

namespace rivermetry {
namespace {

struct PtvArgs {
  std::string video, out, camera, pyorc, gcps, gcp_pixels, gcp_image, pose, poses_csv, crs;
  std::string mask_image, mesh, cloud, polygon;
  double water_level = std::nan("");
  PtvOptions ptv;
  SearchMaskOptions mask;
  ResectionOptions resection;
  double search_offset_x = 0, search_offset_y = 0;
};

void SetupPtv(CLI::App* sub) {
  auto a = std::make_shared<PtvArgs>();
  PtvOptions& o = a->ptv;
  sub->add_option("--video", a->video, "river video (or a folder of frames)")->required();
  sub->add_option("--out", a->out, "output directory")->required();
  sub->add_option("--camera", a->camera, "camera file (OpenCV YAML, interior orientation YAML, COLMAP line)");
  sub->add_option("--pyorc-config", a->pyorc, "pyorc camera configuration JSON (camera, GCPs, z_0, bbox, crs)");
  sub->add_option("--gcps", a->gcps, "GCP CSV id,X,Y,Z (with --gcp-pixels)");
  sub->add_option("--gcp-pixels", a->gcp_pixels, "GCP pixels CSV image,id,x,y in the first used frame");
  sub->add_option("--gcp-image", a->gcp_image, "image name selecting rows of --gcp-pixels (default: all)");
  sub->add_option("--pose", a->pose, "given pose JSON (qvec_wxyz, tvec: cam_from_world) instead of resection");
  sub->add_option("--poses-csv", a->poses_csv, "per-frame poses CSV frame,qw,qx,qy,qz,tx,ty,tz (moving camera)");
  sub->add_option("--water-level", a->water_level, "water surface height in m (default: pyorc z_0)");
  sub->add_option("--crs", a->crs, "CRS of the world coordinates for the GeoJSON, e.g. EPSG:28992");
  sub->add_option("--mask", a->mask_image, "search mask image (non-zero = water)");
  sub->add_option("--mesh", a->mesh, "surface mesh PLY (world) clipped below the water level for the mask");
  sub->add_option("--cloud", a->cloud, "surface point cloud PLY (world) clipped below the water level");
  sub->add_option("--water-polygon", a->polygon, "water outline CSV X,Y (world) for the mask");
  sub->add_option("--mask-buffer-m", a->mask.buffer_m, "model parts below level - buffer are water")->capture_default_str();
  sub->add_option("--mask-closing-px", a->mask.closing_px, "morphological closing of the mask")->capture_default_str();
  sub->add_option("--mask-erode-px", a->mask.erode_px, "shrink the mask")->capture_default_str();
  sub->add_option("--fps", o.frames.frame_rate_override_hz, "frame-rate override (Hz; 0 = container timestamps)");
  sub->add_option("--folder-fps", o.frames.folder_frame_rate_hz, "frame rate of a folder of frames");
  sub->add_option("--first-frame", o.frames.first_frame, "first frame used")->capture_default_str();
  sub->add_option("--max-frames", o.frames.max_frames, "frames used at most (-1: all)")->capture_default_str();
  sub->add_flag("--coregister", o.coregister, "co-register frames to the first one (moving camera)");
  sub->add_option("--coreg-detector", o.coregistration.detector, "lk (default), orb, sift, akaze, harris")->capture_default_str();
  sub->add_option("--coreg-max-keypoints", o.coregistration.max_keypoints, "")->capture_default_str();
  sub->add_option("--coreg-min-matches", o.coregistration.min_good_matches, "")->capture_default_str();
  sub->add_flag("--coreg-back-and-forth", o.coregistration.back_and_forth, "cross-check matches");
  sub->add_flag("--coreg-frame-to-frame", o.coregistration.frame_to_frame, "chain frame-to-frame homographies");
  sub->add_option("--tracker", o.tracker.method, "ncc or lk")->capture_default_str();
  sub->add_option("--template-px", o.tracker.template_size_px, "NCC template size (odd)")->capture_default_str();
  sub->add_option("--search-margin-px", o.tracker.search_margin_px, "search +- margin")->capture_default_str();
  sub->add_option("--search-offset-x", a->search_offset_x, "constant search offset x (px)");
  sub->add_option("--search-offset-y", a->search_offset_y, "constant search offset y (px)");
  sub->add_option("--background", o.background, "static background removal: auto (fixed camera), on, off")->capture_default_str();
  sub->add_option("--template-update", o.tracker.template_update, "first (detection template) or previous (paper)")->capture_default_str();
  sub->add_option("--subpixel", o.tracker.subpixel, "parabola, gaussian, centroid")->capture_default_str();
  sub->add_option("--track-length", o.tracker.track_length_frames, "frames per track")->capture_default_str();
  sub->add_option("--min-score", o.tracker.min_score, "minimum NCC score")->capture_default_str();
  sub->add_option("--detect-every", o.detection.detect_every_n_frames, "new features every N frames")->capture_default_str();
  sub->add_option("--max-features", o.detection.max_features, "features per detection")->capture_default_str();
  sub->add_option("--min-brightness", o.detection.min_brightness, "drop darker features")->capture_default_str();
  sub->add_option("--min-fraction", o.filters.min_tracked_fraction, "filter: tracked fraction")->capture_default_str();
  sub->add_option("--min-step-px", o.filters.min_step_px, "filter: minimum step")->capture_default_str();
  sub->add_option("--max-step-px", o.filters.max_step_px, "filter: maximum step")->capture_default_str();
  sub->add_option("--max-direction-std-deg", o.filters.max_direction_std_deg, "filter: steadiness")->capture_default_str();
  sub->add_option("--max-direction-range-deg", o.filters.max_direction_range_deg, "filter: range")->capture_default_str();
  sub->add_option("--max-main-deviation-deg", o.filters.max_main_direction_deviation_deg, "filter: main direction")->capture_default_str();
  sub->add_option("--stat-k", o.filters.statistical_k, "filter: mean +- k sigma (0: off)")->capture_default_str();
  sub->add_flag("--local-filter", o.filters.local_filter, "filter: compare with neighbours");
  sub->add_option("--velocity-method", o.velocity_method, "fit or endpoints")->capture_default_str();
  sub->add_option("--max-incidence-deg", o.max_incidence_deg, "drop flatter rays")->capture_default_str();
  sub->add_option("--min-pose-gcps", a->resection.min_gcps, "resection: minimum GCPs")->capture_default_str();
  sub->add_option("--max-pose-rms-px", a->resection.max_rms_px, "resection: RMS gate")->capture_default_str();
  sub->add_option("--gcp-outlier-px", a->resection.outlier_threshold_px, "resection: reject GCPs above")->capture_default_str();
  sub->add_flag("!--keep-all-gcps", a->resection.reject_outliers, "resection: no robust rejection of GCPs");
  sub->callback([a]() {
    PtvOptions o = a->ptv;
    o.frames.path = a->video;
    o.tracker.search_offset_px = Eigen::Vector2d(a->search_offset_x, a->search_offset_y);
    o.Check();
    PtvInputs in;
    PyorcCameraConfig pyorc;
    const bool has_pyorc = !a->pyorc.empty();
    if (has_pyorc) pyorc = ReadPyorcCameraConfig(a->pyorc);
    if (!a->camera.empty()) in.camera = ReadCameraFile(a->camera);
    else if (has_pyorc) in.camera = pyorc.camera;
    else ThrowInput("ptv: give --camera or --pyorc-config");
    double level = a->water_level;
    if (std::isnan(level) && has_pyorc && pyorc.has_water_level) level = pyorc.water_level_m;
    if (!std::isfinite(level)) ThrowInput("ptv: no water level (give --water-level or a pyorc config with z_0)");
    in.water_plane_in_world = Plane::Horizontal(level);
    std::string crs = a->crs.empty() ? pyorc.crs : a->crs;
    Json extra;
    extra["water_level_m"] = level;
    EnsureDirectory(a->out);
    // Pose.
    if (!a->pose.empty()) {
      in.cam_from_world = ReadPoseJson(a->pose);
      extra["pose"] = "given: " + a->pose;
    } else {
      std::vector<GcpPixel> gcps;
      if (!a->gcps.empty() || !a->gcp_pixels.empty()) {
        if (a->gcps.empty() || a->gcp_pixels.empty()) ThrowInput("ptv: --gcps and --gcp-pixels go together");
        gcps = JoinGcpObservations(a->gcps, a->gcp_pixels, a->gcp_image);
      } else if (has_pyorc) {
        gcps = pyorc.gcps;
      } else if (!a->poses_csv.empty()) {
        gcps.clear();
      } else {
        ThrowInput("ptv: no pose: give --pose, --gcps with --gcp-pixels, a pyorc config with GCPs, or --poses-csv");
      }
      if (!gcps.empty()) {
        const ResectionReport r = ResectCamera(in.camera, gcps, a->resection);
        in.cam_from_world = r.cam_from_world;
        WriteJsonFile(JoinPath(a->out, "resection.json"), ToJson(r));
        extra["resection"] = ToJson(r);
        LogInfo("ptv: resection from {} GCPs ({} inliers): RMS {:.2f} px, centre ({:.3f}, {:.3f}, {:.3f}) +- ({:.3f}, "
                "{:.3f}, {:.3f}) m",
                r.num_gcps, r.num_inliers, r.rms_px, r.center_in_world.x(), r.center_in_world.y(),
                r.center_in_world.z(), r.center_std_m.x(), r.center_std_m.y(), r.center_std_m.z());
      }
    }
    if (!a->poses_csv.empty()) {
      in.cam_from_world_per_frame = ReadPosesCsv(a->poses_csv);
      if (a->pose.empty() && in.cam_from_world_per_frame.count(o.frames.first_frame) &&
          !extra.contains("resection"))
        in.cam_from_world = in.cam_from_world_per_frame.at(o.frames.first_frame);
    }
    // Search mask.
    SearchMaskOptions mo = a->mask;
    mo.water_level_m = level;
    SearchMaskReport mr;
    if (!a->mask_image.empty()) in.search_mask = ReadMaskImage(a->mask_image, in.camera.width, in.camera.height, &mr);
    else if (!a->mesh.empty()) in.search_mask = MaskFromMesh(in.camera, in.cam_from_world, ReadPlyMesh(a->mesh), mo, &mr);
    else if (!a->cloud.empty())
      in.search_mask = MaskFromCloud(in.camera, in.cam_from_world, ReadPlyPointCloud(a->cloud), mo, &mr);
    else if (!a->polygon.empty())
      in.search_mask = MaskFromWaterPolygon(in.camera, in.cam_from_world, ReadPolygonCsv(a->polygon), mo, &mr);
    else if (has_pyorc && !pyorc.bbox_polygon.empty())
      in.search_mask = MaskFromWaterPolygon(in.camera, in.cam_from_world, pyorc.bbox_polygon, mo, &mr);
    else ThrowInput("ptv: no search mask: give --mask, --mesh, --cloud or --water-polygon");
    RequireNonEmptyMask(in.search_mask, "ptv");
    extra["search_mask"] = {{"source", mr.source}, {"pixels", mr.mask_pixels}, {"fraction", mr.mask_fraction},
                            {"elements_used", mr.elements_used}, {"elements_behind", mr.elements_behind}};
    o.fail_when_no_track = false;
    const PtvResult result = RunPtv(in, o);
    WritePtvOutputs(a->out, o, result, crs, extra);
    RequireTracks(result.report);
    std::cout << fmt::format("ptv: {} frames, {} tracks, {} kept; speed median {:.3f} m/s (p10 {:.3f}, p90 {:.3f}); "
                             "wrote {}\n",
                             result.report.frames.frames_delivered, result.report.tracks_total,
                             result.report.tracks_kept, result.report.speed_median_m_s, result.report.speed_p10_m_s,
                             result.report.speed_p90_m_s, a->out);
  });
}

const bool kPtv = RegisterCommand({"ptv", "Particle tracking velocimetry on a river video (tracks, velocities)", SetupPtv});

}  // namespace
}  // namespace rivermetry
