// `rivermetry water-level` — the water level from water-line pixels marked in posed images (multi-ray
// triangulation, or single rays on the dry-bank DEM/mesh), robust with outliers reported, plus an
// optional cross-check from a classified cloud. Library: bathymetry/stages.h (RunWaterLevelStage).
// Outputs in --out: water_level.json, waterline_points.csv, options.json.
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "apps/option_flags.h"
#include "bathymetry/stages.h"
#include "core/config.h"

namespace rivermetry {
namespace {

void SetupWaterLevel(CLI::App* sub) {
  struct Args {
    WaterLevelStageInputs in;
    WaterLevelStageOptions options;
    OptionTable table;
    std::string out, config;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("--observations", a->in.observations_csv, "water-line pixels CSV: image,id,x,y")->required();
  sub->add_option("--cameras", a->in.cameras_json, "camera network JSON (rivermetry.cameras/1, the SfM output)")->required();
  sub->add_option("--dem", a->in.dem_tif, "dry-bank DEM GeoTIFF for single rays");
  sub->add_option("--mesh", a->in.mesh_ply, "dry-bank mesh PLY for single rays (preferred over --dem)");
  sub->add_option("--surface-cloud", a->in.surface_cloud_ply,
                  "cloud PLY gridded into a median DEM for single rays (e.g. the SfM dense cloud)");
  sub->add_option("--cloud", a->in.cloud_ply, "classified cloud PLY for the dry/underwater boundary cross-check");
  sub->add_option("--out", a->out, "output directory")->required();
  sub->add_option("--config", a->config,
                  "YAML with water-level options (keys as in options.json; the flags given override it)");
  DescribeOptions(a->table.Root(), a->options);
  auto flags = std::make_shared<OptionFlags>(sub, a->table);
  sub->callback([a, flags]() {
    const WaterLevelStageOptions o = WithConfigFile(a->options, *flags, a->config, "water_level");
    const WaterLevelStageReport r = RunWaterLevelStage(a->in, o, a->out);
    std::cout << fmt::format("water level {:.4f} m, standard uncertainty {:.4f} m ({} points used: {} triangulated, "
                             "{} single-ray; {} rejected)",
                             r.level.water_level_m, r.level.uncertainty_m, r.level.used, r.level.triangulated,
                             r.level.single_ray, r.level.rejected);
    if (r.has_cloud_check)
      std::cout << fmt::format("; cloud boundary {:.4f} m ({:+.4f})", r.cloud.water_level_m, r.cloud_difference_m);
    std::cout << "; wrote " << a->out << "\n";
  });
}

const bool kWaterLevel = RegisterCommand(
    {"water-level", "Water level from water-line pixels in posed images (+ cloud cross-check)", SetupWaterLevel});

}  // namespace
}  // namespace rivermetry
