// The SfM stage as one call: photos + GCPs (and/or GNSS) -> georeferenced camera network and dense cloud.
//
//   RunSfm(options) writes into options.out_dir:
//     colmap/                 COLMAP work folder (database.db, sparse/<k> raw models, logs/<stage>.log)
//     model/                  georeferenced model, COLMAP text (cameras.txt, images.txt, points3D.txt), world CRS
//     cameras.json            camera network ("rivermetry.cameras/1", sfm/camera_network.h) for later stages
//     dense.ply               dense cloud (double x,y,z in the project CRS, rgb, observation element)
//     dense.las               the same points as LAS 1.4 (point format 7, CRS as WKT; core/las.h)
//     georef_report.json      georeferencing report (GCP / check point / camera residuals, adjustment)
//     georef_report.txt       the same, human-readable
//     sfm_report.json         counts and seconds per stage, peak memory
//     options.json            effective options
#pragma once

#include <string>

#include "core/config.h"
#include "sfm/colmap_runner.h"
#include "sfm/dense.h"
#include "sfm/evaluate.h"
#include "sfm/georef.h"
#include "core/options.h"

namespace rivermetry {

struct SfmOptions {
  std::string images_dir;          // survey photos (required)
  std::string out_dir;             // output folder (required)
  std::string input_model;         // a COLMAP model folder to use instead of running COLMAP ("" = run COLMAP)
  std::string camera_file;         // known intrinsics (OpenCV YAML / interior orientation / COLMAP line); "" = estimate
  std::string gcps;                // GCP CSV id,X,Y,Z[,sigma_xy,sigma_z,check]
  std::string gcp_observations;    // image,id,x,y
  std::string waterline_observations;  // image,id,x,y water-line clicks: the level that keeps underwater tie
                                      // points out of the adjustment (GeorefOptions::exclude_underwater_tie_points)
  std::string gnss_csv;            // camera positions CSV (image + X,Y,Z or lat,lon,alt)
  bool gnss_from_exif = false;     // camera positions from the photos' EXIF GPS (WGS84 -> UTM)
  std::string crs;                 // project CRS label (e.g. EPSG:32633); set from EXIF when empty
  bool dense = true;               // run dense matching
  ColmapOptions colmap;
  GeorefOptions georef;
  DenseOptions dense_options;
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (sfm/options.cc).
void DescribeOptions(OptionGroup g, SfmOptions& o);

struct SfmReport {
  ColmapRunReport colmap;
  GeorefReport georef;
  DenseReport dense;
  size_t registered_images = 0;
  size_t dense_points = 0;
  double seconds_extraction = 0, seconds_matching = 0, seconds_mapping = 0, seconds_georef = 0, seconds_dense = 0;
  double seconds_total = 0;
  // Peak resident memory: each COLMAP step's own process, and this process after georeferencing and after
  // dense matching (its running peak); peak_memory_mib is the largest of them.
  double memory_extraction_mib = 0, memory_matching_mib = 0, memory_mapping_mib = 0, memory_georef_mib = 0,
         memory_dense_mib = 0;
  double peak_memory_mib = 0;
  std::string model_dir, cameras_json, dense_ply, dense_las, georef_json, georef_txt;
  Json ToJson() const;
};

SfmReport RunSfm(const SfmOptions& options);
// `--threads N` / `threads=N`: COLMAP's, the adjustment's and dense matching's thread count (N > 0; 0 keeps them).
void SetSfmThreads(SfmOptions* options, int threads);

// Options from a YAML mapping (the project's `sfm:` section); unknown keys are errors. Paths are not read
// here (the caller sets images_dir, out_dir, gcps, ...).
void ApplySfmYaml(const YamlReader& yaml, SfmOptions* options);
Json SfmOptionsToJson(const SfmOptions& options);

// The accuracy figures of an SfM run on a virtual river survey (`rivermetry simulate --out DIR`):
// GSD (median sparse depth / focal length), check-point RMSE, dense dry-ground |dz| against truth/dem.asc and
// the coverage of the dry area seen by two or more images, in cells of twice the nominal point spacing (so
// that empty cells are gaps, not sampling aliasing). `coverage_png` as in DenseEvaluationOptions.
struct SurveyTruthEvaluation {
  double gsd_m = 0;
  size_t check_points = 0;
  double check_rmse_xy_m = 0, check_rmse_z_m = 0;
  double coverage_cell_m = 0;
  DenseEvaluation dense;  // zero when the run made no dense cloud
};
SurveyTruthEvaluation EvaluateSfmOnVirtualRiver(const SfmReport& report, const SfmOptions& options,
                                                const std::string& survey_dir, const std::string& coverage_png = "");

}  // namespace rivermetry
