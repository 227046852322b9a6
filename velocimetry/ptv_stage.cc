#include "velocimetry/ptv_stage.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <algorithm>

#include "core/camera.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/ply.h"
#include "core/water_level_file.h"
#include "velocimetry/frame_source.h"
#include "velocimetry/ptv_io.h"
#include "velocimetry/pyorc_config.h"

namespace rivermetry {
namespace {

// Every given file is there and readable: checked before any work, so that a typo in the last argument
// does not cost a resection and leave half an output folder.
void RequireInputFiles(const std::string& stage, const PtvStageInputs& in) {
  if (in.video.empty()) ThrowInput("{}: no video given", stage);
  if (!std::filesystem::is_directory(in.video)) RequireReadableFile(in.video);
  for (const std::string* f : {&in.camera_file, &in.pyorc_config, &in.pose_json, &in.gcps_csv, &in.gcp_pixels_csv,
                               &in.poses_csv, &in.mask_image, &in.mesh_ply, &in.cloud_ply, &in.water_polygon_csv,
                               &in.water_level_json})
    if (!f->empty()) RequireReadableFile(*f);
  if (in.gcps_csv.empty() != in.gcp_pixels_csv.empty())
    ThrowInput("{}: GCPs and their pixels go together (given: {})", stage,
               in.gcps_csv.empty() ? "pixels only" : "GCPs only");
}

Json MaskJson(const SearchMaskReport& r) {
  return {{"source", r.source},
          {"pixels", r.mask_pixels},
          {"fraction", r.mask_fraction},
          {"elements_used", r.elements_used},
          {"elements_behind", r.elements_behind}};
}

}  // namespace

void PtvStageOptions::Check() const {
  ptv.Check();
  mask.Check();
  resection.Check();
}

ResolvedVideoInputs ResolveVideoInputs(const std::string& stage, const PtvStageInputs& in, int first_frame,
                                       const SearchMaskOptions& mask_options,
                                       const ResectionOptions& resection_options) {
  const std::string label = in.label.empty() ? in.video : in.label;
  const std::string who = stage + "[" + label + "]";
  RequireInputFiles(stage, in);
  ResolvedVideoInputs r;
  PtvInputs& pin = r.inputs;

  PyorcCameraConfig pyorc;
  const bool has_pyorc = !in.pyorc_config.empty();
  if (has_pyorc) pyorc = ReadPyorcCameraConfig(in.pyorc_config);
  r.crs = in.crs.empty() ? pyorc.crs : in.crs;
  if (in.intrinsics != "given" && in.intrinsics != "estimate")
    ThrowInput("{}: intrinsics = '{}' (one of: given, estimate)", who, in.intrinsics);
  const bool estimate_intrinsics = in.intrinsics == "estimate";
  PlanarCameraPrior prior;
  if (!in.camera_file.empty()) pin.camera = ReadCameraFile(in.camera_file);
  else if (has_pyorc) pin.camera = pyorc.camera;
  else if (!estimate_intrinsics)
    ThrowInput("{}: no camera: give a camera file or a pyorc configuration (or intrinsics = estimate with GCPs on "
               "the water surface)",
               who);
  if (estimate_intrinsics) {
    if (!in.camera_file.empty()) prior = PlanarCameraPrior::FromCamera(pin.camera, in.camera_file);
    else if (has_pyorc) prior = PlanarCameraPrior::FromCamera(pin.camera, in.pyorc_config);
    else {  // the frame size is all that is known
      FrameSourceOptions fo;
      fo.path = in.video;
      fo.frame_rate_override_hz = 1;  // the size only: no frame rate needed
      fo.max_frames = 2;  // (the least the options allow)
      fo.queue_frames = 1;
      fo.keep_first_color = false;
      const FrameSource probe(fo);
      prior = PlanarCameraPrior::ImageSizeOnly(probe.width(), probe.height());
    }
  }

  double level = in.water_level_m;
  std::string level_source = "given";
  if (!std::isfinite(level) && !in.water_level_json.empty()) {
    level = ReadWaterLevelFile(in.water_level_json).water_level_m;
    level_source = in.water_level_json;
  }
  if (!std::isfinite(level) && has_pyorc && pyorc.has_water_level) {
    level = pyorc.water_level_m;
    level_source = in.pyorc_config + " (z_0)";
  }
  if (!std::isfinite(level))
    ThrowInput("{}: no water level (give a level, a water-level JSON or a pyorc config with z_0)", who);
  r.water_level_m = level;
  pin.water_plane_in_world = Plane::Horizontal(level);

  std::vector<GcpPixel> gcps;
  std::string pose_source;
  if (!in.pose_json.empty()) {
    pin.cam_from_world = ReadPoseJson(in.pose_json);
    pose_source = "given: " + in.pose_json;
  } else if (!in.gcps_csv.empty()) {
    gcps = JoinGcpObservations(in.gcps_csv, in.gcp_pixels_csv, in.gcp_image);
    pose_source = "resection";
  } else if (has_pyorc && !pyorc.gcps.empty()) {
    gcps = pyorc.gcps;
    pose_source = "resection (pyorc GCPs)";
  } else if (in.poses_csv.empty()) {
    ThrowInput("{}: no pose: give a pose JSON, GCPs with their pixels, a pyorc config with GCPs, or per-frame poses",
               who);
  }
  if (estimate_intrinsics && gcps.empty())
    ThrowInput("{}: intrinsics = estimate needs GCPs on the water surface with their pixels (--gcps, --gcp-pixels{})",
               who, in.pose_json.empty() ? "" : "), not a given pose (" + in.pose_json);
  if (!in.poses_csv.empty()) pin.cam_from_world_per_frame = ReadPosesCsv(in.poses_csv);
  if (pose_source.empty()) {
    if (!pin.cam_from_world_per_frame.count(first_frame))
      ThrowInput("{}: no pose for the first used frame {} (and no other pose source given)", in.poses_csv,
                 first_frame);
    pin.cam_from_world = pin.cam_from_world_per_frame.at(first_frame);
    pose_source = "per-frame poses: " + in.poses_csv;
  }

  enum class MaskFrom { kImage, kMesh, kCloud, kPolygon, kPyorcBox } mask_from;
  if (!in.mask_image.empty()) mask_from = MaskFrom::kImage;
  else if (!in.mesh_ply.empty()) mask_from = MaskFrom::kMesh;
  else if (!in.cloud_ply.empty()) mask_from = MaskFrom::kCloud;
  else if (!in.water_polygon_csv.empty()) mask_from = MaskFrom::kPolygon;
  else if (has_pyorc && !pyorc.bbox_polygon.empty()) mask_from = MaskFrom::kPyorcBox;
  else ThrowInput("{}: no search mask: give a mask image, a surface mesh or cloud, or a water polygon", who);

  // ---- pose (the first computed result)
  Json& extra = r.summary_extra;
  extra["water_level_m"] = level;
  extra["water_level_source"] = level_source;
  extra["pose"] = pose_source;
  if (estimate_intrinsics) {
    r.planar_pose = EstimatePlanarPose(prior, gcps, resection_options);
    r.planar = true;
    const PlanarPoseReport& pp = r.planar_pose;
    pin.camera = pp.camera;
    pin.cam_from_world = pp.cam_from_world;
    extra["pose"] = "planar pose (" + pose_source + " on one plane, intrinsics estimated)";
    extra["planar_pose"] = ToJson(pp);
    const double gap_m = level - pp.plane_height_m;
    extra["planar_pose"]["water_level_minus_plane_m"] = gap_m;
    LogInfo("{}: planar pose from {} GCPs ({} inliers): focal {:.1f} +- {:.1f} px ({}), RMS {:.2f} px; {}", who,
            pp.num_gcps, pp.num_inliers, pp.focal_px, pp.focal_std_px,
            pp.focal_determined ? "estimated" : "camera file's", pp.rms_px, pp.validity);
    if (std::abs(gap_m) > resection_options.planar.max_off_plane_m)
      LogWarning("{}: the water level {:.3f} m is {:+.3f} m from the GCPs' plane (Z = {:.3f} m): the planar pose is "
                 "exact at the plane only, its accuracy at the water level depends on the focal's ({:.1f} +- {:.1f} "
                 "px)",
                 who, level, gap_m, pp.plane_height_m, pp.focal_px, pp.focal_std_px);
  } else if (!gcps.empty()) {
    r.resection = ResectCamera(pin.camera, gcps, resection_options);
    r.resected = true;
    pin.cam_from_world = r.resection.cam_from_world;
    extra["resection"] = ToJson(r.resection);
    const ResectionReport& rs = r.resection;
    LogInfo("{}: resection from {} GCPs ({} inliers): RMS {:.2f} px, centre ({:.3f}, {:.3f}, {:.3f}) +- ({:.3f}, "
            "{:.3f}, {:.3f}) m",
            who, rs.num_gcps, rs.num_inliers, rs.rms_px, rs.center_in_world.x(), rs.center_in_world.y(),
            rs.center_in_world.z(), rs.center_std_m.x(), rs.center_std_m.y(), rs.center_std_m.z());
  }
  const Eigen::Vector3d centre = CameraCenterInWorld(pin.cam_from_world);
  if (centre.z() <= level)
    ThrowInput("{}: the water level {:.3f} m is at or above the camera (centre at Z = {:.3f} m): check the "
               "level's datum against the pose's",
               who, level, centre.z());

  // ---- search mask
  SearchMaskOptions mo = mask_options;
  mo.water_level_m = level;
  SearchMaskReport mr;
  switch (mask_from) {
    case MaskFrom::kImage:
      pin.search_mask = ReadMaskImage(in.mask_image, pin.camera.width, pin.camera.height, &mr);
      break;
    case MaskFrom::kMesh:
      pin.search_mask = MaskFromMesh(pin.camera, pin.cam_from_world, ReadPlyMesh(in.mesh_ply), mo, &mr);
      break;
    case MaskFrom::kCloud:
      pin.search_mask = MaskFromCloud(pin.camera, pin.cam_from_world, ReadPlyPointCloud(in.cloud_ply), mo, &mr);
      break;
    case MaskFrom::kPolygon:
      pin.search_mask =
          MaskFromWaterPolygon(pin.camera, pin.cam_from_world, ReadPolygonCsv(in.water_polygon_csv), mo, &mr);
      break;
    case MaskFrom::kPyorcBox:
      pin.search_mask = MaskFromWaterPolygon(pin.camera, pin.cam_from_world, pyorc.bbox_polygon, mo, &mr);
      break;
  }
  RequireNonEmptyMask(pin.search_mask, who);
  extra["search_mask"] = MaskJson(mr);
  return r;
}

void WriteResolvedInputs(const std::string& out_dir, const ResolvedVideoInputs& resolved) {
  EnsureDirectory(out_dir);
  if (resolved.resected) WriteJsonFile(JoinPath(out_dir, "resection.json"), ToJson(resolved.resection));
  if (resolved.planar) {
    Json j = ToJson(resolved.planar_pose);
    if (resolved.summary_extra.contains("planar_pose"))
      j["water_level_minus_plane_m"] = resolved.summary_extra["planar_pose"]["water_level_minus_plane_m"];
    WriteJsonFile(JoinPath(out_dir, "planar_pose.json"), j);
  }
}

PtvStageResult RunPtvStage(const PtvStageInputs& in, const PtvStageOptions& options, const std::string& out_dir) {
  PtvStageOptions effective = options;  // every option of the stage as it runs (options.json)
  effective.ptv.frames.path = in.video;
  effective.ptv.coregister = effective.ptv.coregister || in.moving_camera;
  effective.Check();
  const ResolvedVideoInputs resolved =
      ResolveVideoInputs("ptv", in, effective.ptv.frames.first_frame, effective.mask, effective.resection);

  const PtvResult result = RunPtv(resolved.inputs, effective.ptv);
  WriteResolvedInputs(out_dir, resolved);
  WritePtvOutputs(out_dir, OptionsToJson(effective), result, resolved.crs, resolved.summary_extra);
  RequireTracks(result.report);

  PtvStageResult r;
  r.report = result.report;
  r.summary = result.report.ToJson();
  r.summary["extra"] = resolved.summary_extra;
  return r;
}

void MergeVelocityFiles(const std::vector<std::string>& files, const std::string& out) {
  // The columns every file has, in the first file's order (videos measured by different methods share the
  // contract's columns: X, Y, Z, vx_m_s, vy_m_s, speed_m_s, direction_deg, status).
  std::vector<CsvTable> tables;
  for (const auto& f : files) tables.push_back(CsvTable::Read(f));
  if (tables.empty()) ThrowProcessing("{}: no velocity file to merge", out);
  std::vector<std::string> columns;
  for (const std::string& c : tables.front().header()) {
    bool everywhere = true;
    for (const CsvTable& t : tables) everywhere = everywhere && t.Find(c) >= 0;
    if (everywhere) columns.push_back(c);
  }
  for (const char* c : {"X", "Y", "vx_m_s", "vy_m_s", "status"})
    if (std::find(columns.begin(), columns.end(), c) == columns.end())
      ThrowProcessing("{}: the velocity files do not all have the column '{}'", out, c);
  std::vector<std::vector<std::string>> rows;
  for (const CsvTable& t : tables) {
    std::vector<int> idx;
    for (const auto& c : columns) idx.push_back(t.Find(c));
    for (size_t r = 0; r < t.rows(); ++r) {
      std::vector<std::string> row;
      for (int i : idx) row.push_back(t.Cell(r, i));
      rows.push_back(std::move(row));
    }
  }
  WriteCsv(out, columns, rows);
}

}  // namespace rivermetry
