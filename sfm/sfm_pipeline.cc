#include "sfm/sfm_pipeline.h"

#include <filesystem>

#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/geodesy.h"
#include "core/log.h"
#include "core/ply.h"
#include "sfm/camera_network.h"
#include "sfm/colmap_model.h"

namespace fs = std::filesystem;

namespace rivermetry {

void SfmOptions::Check() const {
  if (images_dir.empty()) ThrowInput("sfm: option images_dir is required");
  if (out_dir.empty()) ThrowInput("sfm: option out_dir is required");
  if (gcps.empty() != gcp_observations.empty())
    ThrowInput("sfm: GCPs need both a GCP file and an observation file (got gcps '{}', gcp_observations '{}')", gcps,
               gcp_observations);
  if (gcps.empty() && gnss_csv.empty() && !gnss_from_exif)
    ThrowInput("sfm: no reference given: set GCPs (gcps + gcp_observations), a GNSS CSV or gnss_from_exif");
  if (!gnss_csv.empty() && gnss_from_exif) ThrowInput("sfm: give either gnss_csv or gnss_from_exif, not both");
  colmap.Check();
  georef.Check();
  dense_options.Check();
}

Json SfmReport::ToJson() const {
  Json j;
  j["input_images"] = colmap.input_images.size();
  j["rejected_images"] = colmap.rejected_images;
  j["registered_images"] = registered_images;
  j["unregistered_images"] = colmap.unregistered_images;
  j["matcher"] = colmap.matcher;
  j["sparse_points"] = colmap.points3d;
  j["verified_pairs"] = colmap.verified_pairs;
  j["dense_points"] = dense_points;
  j["dense_pairs"] = dense.pairs.size();
  Json pairs = Json::array();
  for (const DensePair& p : dense.pairs)
    pairs.push_back({{"a", p.name_a}, {"b", p.name_b}, {"shared_points", p.shared_points},
                     {"baseline_ratio", p.baseline_ratio}, {"matched_pixels", p.matched_pixels},
                     {"plane_prior", p.plane_prior}});
  j["dense_pair_list"] = pairs;
  j["dense_voxel_m"] = dense.voxel_m;
  j["median_gsd_m"] = dense.median_gsd_m;
  j["seconds"] = {{"extraction", seconds_extraction}, {"matching", seconds_matching}, {"mapping", seconds_mapping},
                  {"adjustment", seconds_georef}, {"dense", seconds_dense}, {"total", seconds_total}};
  j["peak_memory_mib"] = peak_memory_mib;
  j["georeferencing"] = {{"reference", georef.reference},
                         {"control_points_used", georef.control_points_used},
                         {"check_points", georef.check_points},
                         {"check_rmse_xy_m", georef.check_rmse_xy_m},
                         {"check_rmse_z_m", georef.check_rmse_z_m},
                         {"camera_rmse_xy_m", georef.camera_rmse_xy_m},
                         {"camera_rmse_z_m", georef.camera_rmse_z_m}};
  j["outputs"] = {{"model", model_dir}, {"cameras", cameras_json}, {"dense", dense_ply},
                  {"georef_report", georef_json}, {"georef_summary", georef_txt}};
  return j;
}

SfmReport RunSfm(const SfmOptions& o) {
  o.Check();
  Timer total;
  SfmReport rep;
  EnsureDirectory(o.out_dir);
  WriteEffectiveOptions(o.out_dir, "sfm", SfmOptionsToJson(o));

  // ---- inputs that can fail early (before minutes of COLMAP)
  std::vector<Gcp> gcps;
  std::vector<ImageObservation> obs;
  if (!o.gcps.empty()) {
    gcps = ReadGcps(o.gcps);
    obs = ReadImageObservations(o.gcp_observations);
  }
  ColmapOptions colmap = o.colmap;
  if (!o.camera_file.empty()) {
    colmap.known_intrinsics = true;
    colmap.intrinsics = ReadCameraFile(o.camera_file);
  }
  std::vector<ImageObservation> waterline;
  if (!o.waterline_observations.empty()) waterline = ReadImageObservations(o.waterline_observations);
  std::vector<GnssPosition> gnss;
  std::string crs = o.crs;
  if (!o.gnss_csv.empty()) gnss = ReadGnssCsv(o.gnss_csv);

  // ---- reconstruction
  ColmapModel model;
  if (o.input_model.empty()) {
    rep.colmap = RunColmapReconstruction(o.images_dir, JoinPath(o.out_dir, "colmap"), colmap);
    model = ReadColmapModel(rep.colmap.model_dir);
  } else {
    model = ReadColmapModel(o.input_model);
    rep.colmap.model_dir = o.input_model;
    for (const auto& [id, im] : model.images) rep.colmap.input_images.push_back(im.name);
    rep.colmap.points3d = model.points3d.size();
    LogInfo("sfm: using the given model {} ({} images, {} points)", o.input_model, model.images.size(),
            model.points3d.size());
  }
  rep.seconds_extraction = rep.colmap.extraction_s;
  rep.seconds_matching = rep.colmap.matching_s;
  rep.seconds_mapping = rep.colmap.mapping_s;
  rep.registered_images = model.images.size();
  if (!colmap.known_intrinsics) {
    // COLMAP refined the intrinsics; a user-supplied model keeps its own.
  }
  if (o.gnss_from_exif) {
    std::vector<std::string> names;
    for (const auto& [id, im] : model.images) names.push_back(im.name);
    int zone = -1;
    bool northern = true;
    gnss = GnssFromExif(o.images_dir, names, -1, &zone, &northern);
    if (crs.empty()) crs = fmt::format("EPSG:{}", UtmEpsg(zone, northern));
  }

  // ---- georeferencing
  Timer tg;
  rep.georef = Georeference(&model, gcps, obs, gnss, o.georef, o.gcps, o.gcp_observations, waterline);
  rep.seconds_georef = tg.Seconds();
  rep.model_dir = JoinPath(o.out_dir, "model");
  WriteColmapModelText(model, rep.model_dir);
  const CameraNetwork network = CameraNetworkFromModel(model, crs, rep.georef.local_origin);
  rep.cameras_json = JoinPath(o.out_dir, "cameras.json");
  WriteCameraNetwork(rep.cameras_json, network);
  rep.georef_json = JoinPath(o.out_dir, "georef_report.json");
  Json gj = rep.georef.ToJson();
  gj["crs"] = crs;
  WriteJsonFile(rep.georef_json, gj);
  rep.georef_txt = JoinPath(o.out_dir, "georef_report.txt");
  WriteFileAtomic(rep.georef_txt, (crs.empty() ? std::string() : "CRS: " + crs + "\n") + rep.georef.Summary());

  // ---- dense
  if (o.dense) {
    Timer td;
    const PointCloud cloud = DenseReconstruct(network, model, o.images_dir, o.dense_options, &rep.dense);
    rep.dense_points = cloud.size();
    rep.dense_ply = JoinPath(o.out_dir, "dense.ply");
    PlyWriteOptions po;
    po.comment = crs.empty() ? "rivermetry sfm dense cloud" : "crs " + crs;
    WritePlyPointCloud(rep.dense_ply, cloud, po);
    rep.seconds_dense = td.Seconds();
  }
  rep.seconds_total = total.Seconds();
  rep.peak_memory_mib = PeakMemoryMiB();
  WriteJsonFile(JoinPath(o.out_dir, "sfm_report.json"), rep.ToJson());
  LogInfo("sfm: done in {:.1f} s: {} images registered, {} dense points, outputs in {}", rep.seconds_total,
          rep.registered_images, rep.dense_points, o.out_dir);
  return rep;
}

void ApplySfmYaml(const YamlReader& y, SfmOptions* o) {
  y.RejectUnknownKeys({"colmap", "georef", "dense", "run_dense", "gnss_from_exif", "input_model", "crs"});
  o->dense = y.Optional<bool>("run_dense", o->dense);
  o->gnss_from_exif = y.Optional<bool>("gnss_from_exif", o->gnss_from_exif);
  o->input_model = y.Optional<std::string>("input_model", o->input_model);
  o->crs = y.Optional<std::string>("crs", o->crs);
  const YamlReader c = y.Child("colmap");
  c.RejectUnknownKeys({"binary", "camera_model", "single_camera", "max_num_features", "max_image_size", "matcher",
                       "exhaustive_max_images", "sequential_overlap", "spatial_max_neighbors", "num_threads",
                       "nice", "stage_timeout_s", "min_registered_fraction"});
  ColmapOptions& co = o->colmap;
  co.colmap_binary = c.Optional<std::string>("binary", co.colmap_binary);
  co.camera_model = c.Optional<std::string>("camera_model", co.camera_model);
  co.single_camera = c.Optional<bool>("single_camera", co.single_camera);
  co.max_num_features = c.Optional<int>("max_num_features", co.max_num_features);
  co.max_image_size = c.Optional<int>("max_image_size", co.max_image_size);
  co.matcher = c.Optional<std::string>("matcher", co.matcher);
  co.exhaustive_max_images = c.Optional<int>("exhaustive_max_images", co.exhaustive_max_images);
  co.sequential_overlap = c.Optional<int>("sequential_overlap", co.sequential_overlap);
  co.spatial_max_neighbors = c.Optional<int>("spatial_max_neighbors", co.spatial_max_neighbors);
  co.num_threads = c.Optional<int>("num_threads", co.num_threads);
  co.nice_increment = c.Optional<int>("nice", co.nice_increment);
  co.stage_timeout_s = c.Optional<double>("stage_timeout_s", co.stage_timeout_s);
  co.min_registered_fraction = c.Optional<double>("min_registered_fraction", co.min_registered_fraction);
  const YamlReader g = y.Child("georef");
  g.RejectUnknownKeys({"ransac_threshold_m", "gnss_ransac_threshold_m", "bundle_adjust", "use_gnss_priors",
                       "refine_intrinsics", "refine_principal_point", "gcp_sigma_px", "tie_sigma_px",
                       "max_gcp_triangulation_rms_px", "exclude_underwater_tie_points", "water_level_m",
                       "underwater_margin_m"});
  GeorefOptions& go = o->georef;
  go.ransac_threshold_m = g.Optional<double>("ransac_threshold_m", go.ransac_threshold_m);
  go.gnss_ransac_threshold_m = g.Optional<double>("gnss_ransac_threshold_m", go.gnss_ransac_threshold_m);
  go.bundle_adjust = g.Optional<bool>("bundle_adjust", go.bundle_adjust);
  go.use_gnss_priors = g.Optional<bool>("use_gnss_priors", go.use_gnss_priors);
  go.ba.refine_intrinsics = g.Optional<bool>("refine_intrinsics", go.ba.refine_intrinsics);
  go.ba.refine_principal_point = g.Optional<bool>("refine_principal_point", go.ba.refine_principal_point);
  go.ba.gcp_sigma_px = g.Optional<double>("gcp_sigma_px", go.ba.gcp_sigma_px);
  go.ba.tie_sigma_px = g.Optional<double>("tie_sigma_px", go.ba.tie_sigma_px);
  go.max_gcp_triangulation_rms_px = g.Optional<double>("max_gcp_triangulation_rms_px", go.max_gcp_triangulation_rms_px);
  go.exclude_underwater_tie_points =
      g.Optional<bool>("exclude_underwater_tie_points", go.exclude_underwater_tie_points);
  go.water_level_m = g.Optional<double>("water_level_m", go.water_level_m);
  go.underwater_margin_m = g.Optional<double>("underwater_margin_m", go.underwater_margin_m);
  const YamlReader d = y.Child("dense");
  d.RejectUnknownKeys({"downscale", "pairs_per_image", "min_baseline_ratio", "max_baseline_ratio",
                       "same_direction_max_baseline_ratio", "same_direction_max_angle_deg", "plane_prior", "block_size",
                       "uniqueness_ratio", "sample_step_px", "consistency_rel", "min_agreeing_views", "voxel_m"});
  DenseOptions& dn = o->dense_options;
  dn.downscale = d.Optional<double>("downscale", dn.downscale);
  dn.pairs_per_image = d.Optional<int>("pairs_per_image", dn.pairs_per_image);
  dn.min_baseline_ratio = d.Optional<double>("min_baseline_ratio", dn.min_baseline_ratio);
  dn.max_baseline_ratio = d.Optional<double>("max_baseline_ratio", dn.max_baseline_ratio);
  dn.same_direction_max_baseline_ratio =
      d.Optional<double>("same_direction_max_baseline_ratio", dn.same_direction_max_baseline_ratio);
  dn.same_direction_max_angle_deg = d.Optional<double>("same_direction_max_angle_deg", dn.same_direction_max_angle_deg);
  dn.plane_prior = d.Optional<bool>("plane_prior", dn.plane_prior);
  dn.block_size = d.Optional<int>("block_size", dn.block_size);
  dn.uniqueness_ratio = d.Optional<int>("uniqueness_ratio", dn.uniqueness_ratio);
  dn.sample_step_px = d.Optional<int>("sample_step_px", dn.sample_step_px);
  dn.consistency_rel = d.Optional<double>("consistency_rel", dn.consistency_rel);
  dn.min_agreeing_views = d.Optional<int>("min_agreeing_views", dn.min_agreeing_views);
  dn.voxel_m = d.Optional<double>("voxel_m", dn.voxel_m);
}

Json SfmOptionsToJson(const SfmOptions& o) {
  const ColmapOptions& c = o.colmap;
  const GeorefOptions& g = o.georef;
  const DenseOptions& d = o.dense_options;
  return {{"images_dir", o.images_dir}, {"out_dir", o.out_dir}, {"input_model", o.input_model},
          {"camera_file", o.camera_file}, {"gcps", o.gcps}, {"gcp_observations", o.gcp_observations},
          {"waterline_observations", o.waterline_observations},
          {"gnss_csv", o.gnss_csv}, {"gnss_from_exif", o.gnss_from_exif}, {"crs", o.crs}, {"run_dense", o.dense},
          {"colmap",
           {{"binary", c.colmap_binary}, {"camera_model", c.camera_model}, {"single_camera", c.single_camera},
            {"max_num_features", c.max_num_features}, {"max_image_size", c.max_image_size}, {"matcher", c.matcher},
            {"exhaustive_max_images", c.exhaustive_max_images}, {"sequential_overlap", c.sequential_overlap},
            {"spatial_max_neighbors", c.spatial_max_neighbors}, {"num_threads", c.num_threads},
            {"nice", c.nice_increment}, {"stage_timeout_s", c.stage_timeout_s},
            {"min_registered_fraction", c.min_registered_fraction}}},
          {"georef",
           {{"ransac_threshold_m", g.ransac_threshold_m}, {"gnss_ransac_threshold_m", g.gnss_ransac_threshold_m},
            {"bundle_adjust", g.bundle_adjust}, {"use_gnss_priors", g.use_gnss_priors},
            {"refine_intrinsics", g.ba.refine_intrinsics}, {"refine_principal_point", g.ba.refine_principal_point},
            {"gcp_sigma_px", g.ba.gcp_sigma_px}, {"tie_sigma_px", g.ba.tie_sigma_px},
            {"max_gcp_triangulation_rms_px", g.max_gcp_triangulation_rms_px},
            {"exclude_underwater_tie_points", g.exclude_underwater_tie_points},
            {"water_level_m", std::isfinite(g.water_level_m) ? Json(g.water_level_m) : Json(nullptr)},
            {"underwater_margin_m", g.underwater_margin_m}}},
          {"dense",
           {{"downscale", d.downscale}, {"pairs_per_image", d.pairs_per_image},
            {"min_baseline_ratio", d.min_baseline_ratio}, {"max_baseline_ratio", d.max_baseline_ratio},
            {"same_direction_max_baseline_ratio", d.same_direction_max_baseline_ratio},
            {"same_direction_max_angle_deg", d.same_direction_max_angle_deg}, {"plane_prior", d.plane_prior},
            {"block_size", d.block_size}, {"uniqueness_ratio", d.uniqueness_ratio},
            {"sample_step_px", d.sample_step_px}, {"consistency_rel", d.consistency_rel},
            {"min_agreeing_views", d.min_agreeing_views}, {"voxel_m", d.voxel_m}}}};
}

SurveyTruthEvaluation EvaluateSfmOnVirtualRiver(const SfmReport& r, const SfmOptions& o, const std::string& survey,
                                                const std::string& coverage_png) {
  SurveyTruthEvaluation e;
  const Json truth = LoadJsonFile(JoinPath(survey, "truth/truth.json"));
  const double water = truth.at("water_level_m").get<double>();
  e.gsd_m = r.dense.median_gsd_m;
  e.check_points = r.georef.check_points;
  e.check_rmse_xy_m = r.georef.check_rmse_xy_m;
  e.check_rmse_z_m = r.georef.check_rmse_z_m;
  if (r.dense_points == 0) return e;
  const PointCloud cloud = ReadPlyPointCloud(r.dense_ply);
  const AsciiGrid dem = ReadAsciiGrid(JoinPath(survey, "truth/dem.asc"));
  DenseEvaluationOptions eo;
  eo.dry_above_m = water + 0.05;
  eo.coverage_cell_m = 2 * o.dense_options.sample_step_px / o.dense_options.downscale * e.gsd_m;
  eo.coverage_png = coverage_png;
  e.coverage_cell_m = eo.coverage_cell_m;
  e.dense = EvaluateDenseAgainstGrid(cloud, dem, ReadCameraNetwork(r.cameras_json), eo);
  return e;
}

}  // namespace rivermetry
