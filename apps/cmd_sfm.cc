// `rivermetry sfm` - survey photos + GCPs (and/or GNSS) -> georeferenced COLMAP model, cameras.json, dense
// cloud with observations and a georeferencing report. Maps flags onto SfmOptions and calls RunSfm
// (sfm/sfm_pipeline.h). A --config YAML (keys as the project's `sfm:` section) is applied first, flags over it.
#include <cmath>
#include <iostream>
#include <limits>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "core/config.h"
#include "core/error.h"
#include "sfm/sfm_pipeline.h"

namespace rivermetry {
namespace {

struct SfmArgs {
  SfmOptions o;
  std::string config;
  bool no_dense = false, refine_intrinsics = false;
  int max_features = 0, threads = 0;
  double downscale = 0;
  double water_level = std::numeric_limits<double>::quiet_NaN();
  std::string matcher;
};

void SetupSfm(CLI::App* sub) {
  auto a = std::make_shared<SfmArgs>();
  sub->add_option("--images", a->o.images_dir, "folder of survey photos")->required();
  sub->add_option("--out", a->o.out_dir, "output folder (the project's sfm/ folder)")->required();
  sub->add_option("--gcps", a->o.gcps, "GCP CSV id,X,Y,Z[,sigma_xy,sigma_z,check]");
  sub->add_option("--gcp-observations", a->o.gcp_observations, "GCP pixel observations CSV image,id,x,y");
  sub->add_option("--waterline-observations", a->o.waterline_observations,
                  "water-line clicks image,id,x,y: their level keeps underwater tie points out of the adjustment");
  sub->add_option("--water-level", a->water_level, "known water level (m, CRS Z), instead of water-line clicks");
  sub->add_option("--gnss", a->o.gnss_csv, "camera positions CSV (image + X,Y,Z or lat,lon,alt)");
  sub->add_flag("--gnss-from-exif", a->o.gnss_from_exif, "camera positions from the photos' EXIF GPS");
  sub->add_option("--camera", a->o.camera_file, "known intrinsics (kept fixed in COLMAP)");
  sub->add_option("--model", a->o.input_model, "use this COLMAP model folder instead of running COLMAP");
  sub->add_option("--crs", a->o.crs, "CRS label of the GCP / GNSS coordinates, e.g. EPSG:32633");
  sub->add_option("--config", a->config, "YAML file with sfm options (colmap:, georef:, dense: sections)");
  sub->add_option("--matcher", a->matcher, "auto, exhaustive, sequential or spatial");
  sub->add_option("--max-features", a->max_features, "SIFT features per image");
  sub->add_option("--threads", a->threads, "threads for COLMAP and OpenCV");
  sub->add_option("--dense-downscale", a->downscale, "image scale for dense matching (0..1]");
  sub->add_flag("--no-dense", a->no_dense, "skip dense matching");
  sub->add_flag("--refine-intrinsics", a->refine_intrinsics, "refine intrinsics in the GCP adjustment");
  sub->callback([a]() {
    SfmOptions o = a->o;
    if (!a->config.empty()) {
      const std::string images = o.images_dir, out = o.out_dir;
      ApplySfmYaml(YamlReader(LoadYamlFile(a->config), a->config), &o);
    }
    if (!a->matcher.empty()) o.colmap.matcher = a->matcher;
    if (a->max_features > 0) o.colmap.max_num_features = a->max_features;
    if (a->threads > 0) {
      o.colmap.num_threads = a->threads;
      o.dense_options.num_threads = a->threads;
      o.georef.ba.num_threads = a->threads;
    }
    if (a->downscale > 0) o.dense_options.downscale = a->downscale;
    if (a->no_dense) o.dense = false;
    if (a->refine_intrinsics) o.georef.ba.refine_intrinsics = true;
    if (std::isfinite(a->water_level)) o.georef.water_level_m = a->water_level;
    const SfmReport r = RunSfm(o);
    std::cout << fmt::format("sfm: {} of {} images registered, {} sparse points, {} dense points\n",
                             r.registered_images, r.colmap.input_images.size(), r.colmap.points3d, r.dense_points);
    std::cout << r.georef.Summary();
    std::cout << fmt::format("outputs in {}\n", o.out_dir);
  });
}

const bool kSfm = RegisterCommand({"sfm", "Reconstruct and georeference the survey photos (COLMAP + GCPs), dense cloud",
                                   SetupSfm});

}  // namespace
}  // namespace rivermetry
