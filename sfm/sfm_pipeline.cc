#include "sfm/sfm_pipeline.h"

#include <algorithm>
#include <filesystem>

#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/geodesy.h"
#include "core/las.h"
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
  j["memory_mib"] = {{"extraction", memory_extraction_mib}, {"matching", memory_matching_mib},
                     {"mapping", memory_mapping_mib}, {"adjustment", memory_georef_mib}, {"dense", memory_dense_mib}};
  j["georeferencing"] = {{"reference", georef.reference},
                         {"control_points_used", georef.control_points_used},
                         {"check_points", georef.check_points},
                         {"check_rmse_xy_m", georef.check_rmse_xy_m},
                         {"check_rmse_z_m", georef.check_rmse_z_m},
                         {"camera_rmse_xy_m", georef.camera_rmse_xy_m},
                         {"camera_rmse_z_m", georef.camera_rmse_z_m}};
  j["outputs"] = {{"model", model_dir}, {"cameras", cameras_json}, {"dense", dense_ply}, {"dense_las", dense_las},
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
    std::map<std::string, Eigen::Vector3d> priors;
    for (const GnssPosition& g : gnss) priors[g.image] = g.center_in_world;
    rep.colmap = RunColmapReconstruction(o.images_dir, JoinPath(o.out_dir, "colmap"), colmap, priors);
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
  rep.memory_extraction_mib = rep.colmap.extraction_mib;
  rep.memory_matching_mib = rep.colmap.matching_mib;
  rep.memory_mapping_mib = rep.colmap.mapping_mib;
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
  rep.memory_georef_mib = PeakMemoryMiB();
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
    // The same cloud as LAS 1.4 for GIS / point-cloud tools (core/las.h; no observations, no normals).
    rep.dense_las = JoinPath(o.out_dir, "dense.las");
    LasWriteOptions lo;
    lo.crs_wkt = UtmCrsWkt(crs);
    if (lo.crs_wkt.empty())
      LogWarning("sfm: dense.las has no CRS record ({})", crs.empty() ? "the CRS is unknown"
                                                                     : "only WGS 84 / UTM and ETRS89 / UTM CRSs are written as WKT, not " + crs);
    for (const auto& w : WriteLas(rep.dense_las, cloud, lo)) LogWarning("sfm: {}", w);
    rep.seconds_dense = td.Seconds();
    rep.memory_dense_mib = PeakMemoryMiB();
  }
  rep.seconds_total = total.Seconds();
  rep.peak_memory_mib = std::max({PeakMemoryMiB(), rep.memory_extraction_mib, rep.memory_matching_mib,
                                  rep.memory_mapping_mib});
  WriteJsonFile(JoinPath(o.out_dir, "sfm_report.json"), rep.ToJson());
  LogInfo("sfm: done in {:.1f} s: {} images registered, {} dense points, outputs in {}", rep.seconds_total,
          rep.registered_images, rep.dense_points, o.out_dir);
  return rep;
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

void SetSfmThreads(SfmOptions* options, int threads) {
  if (threads <= 0) return;
  options->colmap.num_threads = threads;
  options->dense_options.num_threads = threads;
  options->georef.ba.num_threads = threads;
}

}  // namespace rivermetry
