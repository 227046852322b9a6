// `rivermetry sfm` - survey photos + GCPs (and/or GNSS) -> georeferenced COLMAP model, cameras.json, dense
// cloud with observations and a georeferencing report. Maps flags onto SfmOptions and calls RunSfm
// (sfm/sfm_pipeline.h); the option flags come from sfm/options.cc. A --config YAML (keys as the project's
// `sfm:` section) is applied first, the flags given over it.
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "apps/option_flags.h"
#include "core/config.h"
#include "core/error.h"
#include "sfm/sfm_pipeline.h"

namespace rivermetry {
namespace {

void SetupSfm(CLI::App* sub) {
  struct Args {
    SfmOptions o;
    OptionTable table;
    std::string config;
    int threads = 0;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("--images", a->o.images_dir, "folder of survey photos")->required();
  sub->add_option("--out", a->o.out_dir, "output folder (the project's sfm/ folder)")->required();
  sub->add_option("--gcps", a->o.gcps, "GCP CSV id,X,Y,Z[,sigma_xy,sigma_z,check]");
  sub->add_option("--gcp-observations", a->o.gcp_observations, "GCP pixel observations CSV image,id,x,y");
  sub->add_option("--waterline-observations", a->o.waterline_observations,
                  "water-line clicks image,id,x,y: their level keeps underwater tie points out of the adjustment");
  sub->add_option("--gnss", a->o.gnss_csv, "camera positions CSV (image + X,Y,Z or lat,lon,alt)");
  sub->add_option("--camera", a->o.camera_file, "known intrinsics (kept fixed in COLMAP)");
  sub->add_option("--config", a->config,
                  "YAML file with sfm options (keys as the project's sfm: block; the flags given override it)");
  sub->add_option("--threads", a->threads, "threads for COLMAP, the adjustment and dense matching (sets "
                                           "colmap.num_threads, georef.num_threads and dense.num_threads)");
  DescribeOptions(a->table.Root(), a->o);
  auto flags = std::make_shared<OptionFlags>(sub, a->table);
  sub->callback([a, flags]() {
    SfmOptions o = a->o;
    if (!a->config.empty()) {
      ApplySfmYaml(YamlReader(LoadYamlFile(a->config), a->config), &o);
      OptionTable t;
      DescribeOptions(t.Root(), o);
      flags->ApplyGiven(t);
    }
    SetSfmThreads(&o, a->threads);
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
