#include "apps/run_project.h"

#include <filesystem>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "apps/report.h"
#include "bathymetry/stages.h"
#include "core/camera.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/ply.h"
#include "discharge/discharge_stage.h"
#include "refraction/refraction_stage.h"
#include "sfm/sfm_pipeline.h"
#include "velocimetry/ptv.h"
#include "velocimetry/ptv_io.h"
#include "velocimetry/resection.h"
#include "velocimetry/search_mask.h"

namespace fs = std::filesystem;

namespace rivermetry {
namespace {

YamlReader Block(const Project& p, const YAML::Node& n, const std::string& name) { return YamlReader(n, p.file, name); }

double ReadLevel(const std::string& water_level_json, double* std_m) {
  const Json j = LoadJsonFile(water_level_json);
  if (!j.contains("water_level_m") || !j["water_level_m"].is_number())
    ThrowProcessing("{}: no water_level_m", water_level_json);
  if (std_m) *std_m = j.value("standard_uncertainty_m", 0.0);
  return j["water_level_m"].get<double>();
}

int EpsgOf(const std::string& crs) {
  std::string s = crs;
  if (s.rfind("EPSG:", 0) == 0) s = s.substr(5);
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  return (end && *end == '\0' && v > 0) ? static_cast<int>(v) : 0;
}

// ---- ptv: one video -------------------------------------------------------------------------------------
Json RunVideo(const Project& p, const ProjectVideo& v, const std::string& dir, const std::string& mesh_ply,
              double level, PtvOptions o) {
  EnsureDirectory(dir);
  o.frames.path = v.file;
  o.coregister = o.coregister || v.moving;
  o.Check();
  PtvInputs in;
  in.camera = ReadCameraFile(v.camera);
  in.water_plane_in_world = Plane::Horizontal(level);
  Json extra;
  extra["water_level_m"] = level;
  if (!v.pose.empty()) {
    in.cam_from_world = ReadPoseJson(v.pose);
    extra["pose"] = "given: " + v.pose;
  } else {
    if (p.gcps.empty()) ThrowInput("{}: video '{}' needs inputs.gcps for its resection", p.file, v.name);
    const std::vector<GcpPixel> gcps = JoinGcpObservations(p.gcps, v.gcp_observations, "");
    const ResectionReport r = ResectCamera(in.camera, gcps, ResectionOptions{});
    in.cam_from_world = r.cam_from_world;
    WriteJsonFile(JoinPath(dir, "resection.json"), ToJson(r));
    extra["resection"] = ToJson(r);
    LogInfo("ptv[{}]: resection from {} GCPs ({} inliers), RMS {:.2f} px", v.name, r.num_gcps, r.num_inliers, r.rms_px);
  }
  SearchMaskOptions mo;
  mo.water_level_m = level;
  SearchMaskReport mr;
  in.search_mask = MaskFromMesh(in.camera, in.cam_from_world, ReadPlyMesh(mesh_ply), mo, &mr);
  RequireNonEmptyMask(in.search_mask, "ptv " + v.name);
  extra["search_mask"] = {{"source", mr.source}, {"pixels", mr.mask_pixels}, {"fraction", mr.mask_fraction}};
  o.fail_when_no_track = false;
  const PtvResult result = RunPtv(in, o);
  WritePtvOutputs(dir, o, result, p.crs, extra);
  RequireTracks(result.report);
  Json s = result.report.ToJson();
  s["extra"] = extra;
  return s;
}

// Concatenates the videos' velocities.csv (same header) into one file for the discharge stage.
void MergeVelocities(const std::vector<std::string>& files, const std::string& out) {
  std::string merged;
  std::string header;
  for (const auto& f : files) {
    std::ifstream in(f);
    std::string line;
    bool first = true;
    while (std::getline(in, line)) {
      if (first) {
        first = false;
        if (header.empty()) {
          header = line;
          merged += line + "\n";
        } else if (line != header) {
          ThrowProcessing("{}: header differs from the other videos' velocities.csv", f);
        }
        continue;
      }
      if (!line.empty()) merged += line + "\n";
    }
  }
  WriteFileAtomic(out, merged);
}

// The project's `ptv:` block: the PTV parameters of Eltner et al. (2020), by the option structs' field names.
PtvOptions PtvOptionsOf(const Project& p) {
  const YamlReader y = Block(p, p.ptv, "ptv");
  y.RejectUnknownKeys({"frames", "detection", "tracker", "filters", "coregistration", "max_incidence_deg",
                       "velocity_method", "min_registered_fraction"});
  PtvOptions o;
  const YamlReader f = y.Child("frames");
  f.RejectUnknownKeys({"frame_rate_override_hz", "first_frame", "max_frames", "skip_duplicates"});
  o.frames.frame_rate_override_hz = f.Optional("frame_rate_override_hz", o.frames.frame_rate_override_hz);
  o.frames.first_frame = f.Optional("first_frame", o.frames.first_frame);
  o.frames.max_frames = f.Optional("max_frames", o.frames.max_frames);
  o.frames.skip_duplicates = f.Optional("skip_duplicates", o.frames.skip_duplicates);
  const YamlReader d = y.Child("detection");
  d.RejectUnknownKeys({"detect_every_n_frames", "max_features", "quality_level", "min_distance_px", "min_brightness",
                       "cluster_radius_px", "cluster_max_neighbours"});
  o.detection.detect_every_n_frames = d.Optional("detect_every_n_frames", o.detection.detect_every_n_frames);
  o.detection.max_features = d.Optional("max_features", o.detection.max_features);
  o.detection.quality_level = d.Optional("quality_level", o.detection.quality_level);
  o.detection.min_distance_px = d.Optional("min_distance_px", o.detection.min_distance_px);
  o.detection.min_brightness = d.Optional("min_brightness", o.detection.min_brightness);
  o.detection.cluster_radius_px = d.Optional("cluster_radius_px", o.detection.cluster_radius_px);
  o.detection.cluster_max_neighbours = d.Optional("cluster_max_neighbours", o.detection.cluster_max_neighbours);
  const YamlReader t = y.Child("tracker");
  t.RejectUnknownKeys({"method", "track_length_frames", "template_size_px", "search_margin_px", "subpixel", "min_score",
                       "forward_backward"});
  o.tracker.method = t.Optional("method", o.tracker.method);
  o.tracker.track_length_frames = t.Optional("track_length_frames", o.tracker.track_length_frames);
  o.tracker.template_size_px = t.Optional("template_size_px", o.tracker.template_size_px);
  o.tracker.search_margin_px = t.Optional("search_margin_px", o.tracker.search_margin_px);
  o.tracker.subpixel = t.Optional("subpixel", o.tracker.subpixel);
  o.tracker.min_score = t.Optional("min_score", o.tracker.min_score);
  o.tracker.forward_backward = t.Optional("forward_backward", o.tracker.forward_backward);
  const YamlReader fl = y.Child("filters");
  fl.RejectUnknownKeys({"min_tracked_fraction", "min_step_px", "max_step_px", "max_direction_std_deg",
                        "max_direction_range_deg", "max_main_direction_deviation_deg", "statistical_k", "local_filter"});
  o.filters.min_tracked_fraction = fl.Optional("min_tracked_fraction", o.filters.min_tracked_fraction);
  o.filters.min_step_px = fl.Optional("min_step_px", o.filters.min_step_px);
  o.filters.max_step_px = fl.Optional("max_step_px", o.filters.max_step_px);
  o.filters.max_direction_std_deg = fl.Optional("max_direction_std_deg", o.filters.max_direction_std_deg);
  o.filters.max_direction_range_deg = fl.Optional("max_direction_range_deg", o.filters.max_direction_range_deg);
  o.filters.max_main_direction_deviation_deg =
      fl.Optional("max_main_direction_deviation_deg", o.filters.max_main_direction_deviation_deg);
  o.filters.statistical_k = fl.Optional("statistical_k", o.filters.statistical_k);
  o.filters.local_filter = fl.Optional("local_filter", o.filters.local_filter);
  const YamlReader c = y.Child("coregistration");
  c.RejectUnknownKeys({"detector", "max_keypoints", "ratio_test", "back_and_forth", "frame_to_frame", "min_good_matches",
                       "lk_max_fb_error_px"});
  o.coregistration.detector = c.Optional("detector", o.coregistration.detector);
  o.coregistration.max_keypoints = c.Optional("max_keypoints", o.coregistration.max_keypoints);
  o.coregistration.ratio_test = c.Optional("ratio_test", o.coregistration.ratio_test);
  o.coregistration.back_and_forth = c.Optional("back_and_forth", o.coregistration.back_and_forth);
  o.coregistration.frame_to_frame = c.Optional("frame_to_frame", o.coregistration.frame_to_frame);
  o.coregistration.min_good_matches = c.Optional("min_good_matches", o.coregistration.min_good_matches);
  o.coregistration.lk_max_fb_error_px = c.Optional("lk_max_fb_error_px", o.coregistration.lk_max_fb_error_px);
  o.max_incidence_deg = y.Optional("max_incidence_deg", o.max_incidence_deg);
  o.velocity_method = y.Optional("velocity_method", o.velocity_method);
  o.min_registered_fraction = y.Optional("min_registered_fraction", o.min_registered_fraction);
  return o;  // checked per video, once frames.path is set
}

SurfaceStageOptions SurfaceOptionsOf(const Project& p) {
  const YamlReader y = Block(p, p.surface, "surface");
  y.RejectUnknownKeys({"dem", "tin", "mesh_from"});
  SurfaceStageOptions o;
  o.dem = DemOptionsFromYaml(y.Child("dem"));
  o.tin = TinOptionsFromYaml(y.Child("tin"));
  o.mesh_from = y.Optional<std::string>("mesh_from", o.mesh_from);
  if (o.dem.epsg == 0) o.dem.epsg = EpsgOf(p.crs);
  o.Check();
  return o;
}

}  // namespace

void ValidateProjectOptions(const Project& p) {
  SfmOptions sfm;
  ApplySfmYaml(Block(p, p.sfm, "sfm"), &sfm);
  sfm.colmap.Check();
  sfm.georef.Check();
  sfm.dense_options.Check();
  WaterLevelOptionsFromYaml(Block(p, p.water_level, "water_level"));
  RefractionOptionsFromYaml(Block(p, p.refraction, "refraction"), false);
  SurfaceOptionsOf(p);
  Block(p, p.sections_options, "sections").RejectUnknownKeys({});
  for (const auto& v : p.videos) {
    PtvOptions o = PtvOptionsOf(p);
    o.frames.path = v.file;
    o.Check();
  }
  discharge::DischargeOptionsFromYaml(Block(p, p.discharge, "discharge"));
}

RunResult RunProject(const Project& p, const PipelineRunOptions& run_options) {
  ValidateProjectOptions(p);
  EnsureDirectory(p.output_dir);
  Pipeline pipe(p.output_dir);
  const std::string sfm_dir = pipe.StageDir("sfm"), wl_dir = pipe.StageDir("water_level"),
                    refr_dir = pipe.StageDir("refraction"), surf_dir = pipe.StageDir("surface"),
                    sec_dir = pipe.StageDir("sections"), ptv_dir = pipe.StageDir("ptv"),
                    dis_dir = pipe.StageDir("discharge");
  const std::vector<ProfileLine> lines = ReadSectionLines(p.sections);
  if (lines.empty()) ThrowInput("{}: no section lines", p.sections);

  // ---- sfm
  {
    std::vector<std::string> inputs;
    for (const auto* f : {&p.photos, &p.camera, &p.gcps, &p.gcp_observations, &p.gnss})
      if (!f->empty()) inputs.push_back(*f);
    // The water level keeps the tie points seen through the water out of the adjustment (sfm/georef.h).
    Json sfm_key = YamlToJson(p.sfm);
    if (p.water_level_m)
      sfm_key["given_water_level_m"] = *p.water_level_m;
    else if (!p.waterline_observations.empty())
      inputs.push_back(p.waterline_observations);
    pipe.AddStage({"sfm", {}, inputs, sfm_key, [&p](StageContext& ctx) {
                     SfmOptions o;
                     ApplySfmYaml(Block(p, p.sfm, "sfm"), &o);
                     o.images_dir = p.photos;
                     o.out_dir = ctx.dir;
                     o.camera_file = p.camera;
                     o.gcps = p.gcps;
                     o.gcp_observations = p.gcp_observations;
                     o.gnss_csv = p.gnss;
                     o.crs = p.crs;
                     if (p.water_level_m && !std::isfinite(o.georef.water_level_m))
                       o.georef.water_level_m = *p.water_level_m;
                     else if (!p.water_level_m)
                       o.waterline_observations = p.waterline_observations;
                     const SfmReport r = RunSfm(o);
                     ctx.summary = r.ToJson();
                   }});
  }
  // ---- water level
  {
    Json opts = YamlToJson(p.water_level);
    std::vector<std::string> inputs;
    if (p.water_level_m) {
      opts["given_water_level_m"] = *p.water_level_m;
      opts["given_std_m"] = p.water_level_std_m;
    } else {
      inputs.push_back(p.waterline_observations);
    }
    pipe.AddStage({"water_level", {"sfm"}, inputs, opts, [&p, sfm_dir](StageContext& ctx) {
                     if (p.water_level_m) {
                       Json j;
                       j["water_level_m"] = *p.water_level_m;
                       j["standard_uncertainty_m"] = p.water_level_std_m;
                       j["source"] = "given in the project file";
                       WriteJsonFile(JoinPath(ctx.dir, "water_level.json"), j);
                       ctx.summary = j;
                       return;
                     }
                     WaterLevelStageInputs in;
                     in.observations_csv = p.waterline_observations;
                     in.cameras_json = JoinPath(sfm_dir, "cameras.json");
                     // Single-image clicks are intersected with the dry banks of the SfM cloud (gridded).
                     in.surface_cloud_ply = JoinPath(sfm_dir, "dense.ply");
                     const WaterLevelStageReport r = RunWaterLevelStage(
                         in, WaterLevelOptionsFromYaml(Block(p, p.water_level, "water_level")), CloudLevelOptions{}, ctx.dir);
                     ctx.summary = LoadJsonFile(JoinPath(ctx.dir, "water_level.json"));
                   }});
  }
  // ---- refraction
  pipe.AddStage({"refraction", {"sfm", "water_level"}, {}, YamlToJson(p.refraction),
                 [&p, sfm_dir, wl_dir](StageContext& ctx) {
                   RefractionOptions o = RefractionOptionsFromYaml(Block(p, p.refraction, "refraction"), false);
                   o.water_level_m = ReadLevel(JoinPath(wl_dir, "water_level.json"), nullptr);
                   const RefractionReport r =
                       RunRefraction(JoinPath(sfm_dir, "dense.ply"), JoinPath(sfm_dir, "cameras.json"), ctx.dir, o);
                   ctx.summary = r.ToJson();
                 }});
  // ---- surface
  pipe.AddStage({"surface", {"refraction"}, {}, YamlToJson(p.surface), [&p, refr_dir](StageContext& ctx) {
                   RunSurfaceStage(JoinPath(refr_dir, "refraction_cloud.ply"), SurfaceOptionsOf(p), ctx.dir);
                   ctx.summary = LoadJsonFile(JoinPath(ctx.dir, "surface.json"));
                 }});
  // ---- sections
  pipe.AddStage({"sections", {"surface", "water_level"}, {p.sections}, YamlToJson(p.sections_options),
                 [&lines, surf_dir, wl_dir](StageContext& ctx) {
                   SectionStageInputs in;
                   in.mesh_ply = JoinPath(surf_dir, "mesh.ply");
                   in.lines = lines;
                   in.water_level_json = JoinPath(wl_dir, "water_level.json");
                   RunSectionStage(in, SectionStageOptions{}, ctx.dir);
                   ctx.summary = LoadJsonFile(JoinPath(ctx.dir, "sections.json"));
                 }});
  // ---- ptv
  {
    std::vector<std::string> inputs;
    for (const auto& v : p.videos)
      for (const auto* f : {&v.file, &v.camera, &v.gcp_observations, &v.pose})
        if (!f->empty()) inputs.push_back(*f);
    if (!p.gcps.empty()) inputs.push_back(p.gcps);
    pipe.AddStage({"ptv", {"surface", "water_level"}, inputs, YamlToJson(p.ptv),
                   [&p, surf_dir, wl_dir](StageContext& ctx) {
                     const double level = ReadLevel(JoinPath(wl_dir, "water_level.json"), nullptr);
                     std::vector<std::string> velocity_files;
                     for (const auto& v : p.videos) {
                       LogInfo("ptv: video '{}' ({})", v.name, v.file);
                       const std::string d = JoinPath(ctx.dir, v.name);
                       ctx.summary["videos"][v.name] = RunVideo(p, v, d, JoinPath(surf_dir, "mesh.ply"), level, PtvOptionsOf(p));
                       velocity_files.push_back(JoinPath(d, "velocities.csv"));
                     }
                     MergeVelocities(velocity_files, JoinPath(ctx.dir, "velocities_all.csv"));
                   }});
  }
  // ---- discharge
  {
    pipe.AddStage({"discharge", {"sections", "ptv", "water_level"}, {}, YamlToJson(p.discharge),
                   [&p, &lines, sec_dir, ptv_dir, wl_dir](StageContext& ctx) {
                     const auto o = discharge::DischargeOptionsFromYaml(Block(p, p.discharge, "discharge"));
                     const Json sections = LoadJsonFile(JoinPath(sec_dir, "sections.json"));
                     int done = 0;
                     for (const auto& l : lines) {
                       std::string profile_csv;
                       for (const auto& js : sections.value("sections", Json::array()))
                         if (js.value("name", "") == l.name && js.contains("profile_csv"))
                           profile_csv = JoinPath(sec_dir, js["profile_csv"].get<std::string>());
                       if (profile_csv.empty()) {
                         LogWarning("discharge[{}]: the sections stage produced no profile (see sections/sections.json); "
                                    "no discharge for this section", l.name);
                         ctx.summary["sections"][l.name] = {{"error", "no profile"}};
                         continue;
                       }
                       discharge::DischargeStageInputs in;
                       in.profile_csv = profile_csv;
                       in.tracks_csv = JoinPath(ptv_dir, "velocities_all.csv");
                       in.water_level_json = JoinPath(wl_dir, "water_level.json");
                       discharge::DischargeReport r;
                       try {
                         r = discharge::RunDischargeStage(in, o, JoinPath(ctx.dir, l.name));
                       } catch (const InputError& e) {
                         // e.g. no track near this section: reported for it, the other sections go on
                         LogWarning("discharge[{}]: no discharge: {}", l.name, e.what());
                         ctx.summary["sections"][l.name] = {{"error", e.what()}};
                         continue;
                       }
                       ctx.summary["sections"][l.name] = r.ToJson();
                       LogInfo("discharge[{}]: Q = {:.3f} m3/s, u(Q) = {:.3f}, 95 % [{:.3f}, {:.3f}]", l.name,
                               r.discharge_m3s, r.uncertainty.std_m3s, r.uncertainty.p025_m3s, r.uncertainty.p975_m3s);
                       ++done;
                     }
                     if (done == 0)
                       ThrowProcessing("discharge: no section gave a discharge (see the warnings above and discharge/stage.json)");
                   }});
  }
  RunResult result;
  result.stages = pipe.Run(run_options);
  // ---- summary + report (always rebuilt: cheap, and it reflects every stage)
  result.summary = BuildRunSummary(p, result.stages);
  const std::string report_dir = JoinPath(p.output_dir, "report");
  EnsureDirectory(report_dir);
  result.summary_json = JoinPath(report_dir, "summary.json");
  WriteJsonFile(result.summary_json, result.summary);
  result.report_html = JoinPath(report_dir, "report.html");
  BuildRunReport(p, result.summary, p.output_dir).Write(result.report_html);
  return result;
}

}  // namespace rivermetry
