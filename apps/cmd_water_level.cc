// `rivermetry water-level` — the water level from water-line pixels marked in posed images (multi-ray
// triangulation, or single rays on the dry-bank DEM/mesh), robust with outliers reported, plus an
// optional cross-check from a classified cloud. Library: bathymetry/stages.h (RunWaterLevelStage).
// Outputs in --out: water_level.json, waterline_points.csv, options.json.
#include <cmath>
#include <iostream>
#include <limits>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "bathymetry/stages.h"
#include "core/config.h"

namespace rivermetry {
namespace {

// Flags left at these values were not given (every value a user types is passed on and checked).
constexpr double kUnset = std::numeric_limits<double>::quiet_NaN();
constexpr int kUnsetInt = std::numeric_limits<int>::min();

void SetupWaterLevel(CLI::App* sub) {
  struct Args {
    WaterLevelStageInputs in;
    std::string out, config;
    double pixel_sigma = kUnset, surface_sigma = kUnset, mad_factor = kUnset, min_angle = kUnset, max_rms = kUnset, cloud_cell = kUnset;
    int min_obs = kUnsetInt;
    bool strict_pose = false;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("--observations", a->in.observations_csv, "water-line pixels CSV: image,id,x,y")->required();
  sub->add_option("--cameras", a->in.cameras_json, "camera network JSON (rivermetry.cameras/1, the SfM output)")->required();
  sub->add_option("--dem", a->in.dem_tif, "dry-bank DEM GeoTIFF for single rays");
  sub->add_option("--mesh", a->in.mesh_ply, "dry-bank mesh PLY for single rays (preferred over --dem)");
  sub->add_option("--surface-cloud", a->in.surface_cloud_ply,
                  "cloud PLY gridded into a median DEM for single rays (e.g. the SfM dense cloud)");
  sub->add_option("--surface-cell", a->in.surface_cell_size_m, "cell of that DEM, m")->capture_default_str();
  sub->add_option("--cloud", a->in.cloud_ply, "classified cloud PLY for the dry/underwater boundary cross-check");
  sub->add_option("--out", a->out, "output directory")->required();
  sub->add_option("--config", a->config, "YAML with water-level options (keys as in options.json)");
  sub->add_option("--pixel-sigma", a->pixel_sigma, "standard uncertainty of a marked pixel (default 1 px)");
  sub->add_option("--surface-sigma", a->surface_sigma, "elevation uncertainty of the DEM/mesh, m (default 0.005)");
  sub->add_option("--mad-factor", a->mad_factor, "outlier threshold in robust sigmas (default 3.5)");
  sub->add_option("--min-angle", a->min_angle, "minimum triangulation angle, deg (default 2)");
  sub->add_option("--max-ray-rms", a->max_rms, "maximum RMS miss distance of triangulated rays, m (default 0.05)");
  sub->add_option("--min-observations", a->min_obs, "minimum usable water-line points (default 3)");
  sub->add_option("--cloud-cell", a->cloud_cell, "grid cell of the cloud cross-check, m (default 0.1)");
  sub->add_flag("--error-on-missing-pose", a->strict_pose, "fail when an observation's image has no pose");
  sub->callback([a]() {
    WaterLevelOptions o;
    if (!a->config.empty()) {
      YamlReader y(LoadYamlFile(a->config), a->config);
      o = WaterLevelOptionsFromYaml(y.Has("water_level") ? y.Child("water_level") : y);
    }
    if (!std::isnan(a->pixel_sigma)) o.pixel_sigma_px = a->pixel_sigma;
    if (!std::isnan(a->surface_sigma)) o.surface_sigma_m = a->surface_sigma;
    if (!std::isnan(a->mad_factor)) o.outlier_mad_factor = a->mad_factor;
    if (!std::isnan(a->min_angle)) o.min_triangulation_angle_deg = a->min_angle;
    if (!std::isnan(a->max_rms)) o.max_ray_rms_m = a->max_rms;
    if (a->min_obs != kUnsetInt) o.min_observations = a->min_obs;
    if (a->strict_pose) o.error_on_missing_pose = true;
    CloudLevelOptions co;
    if (!std::isnan(a->cloud_cell)) co.cell_size_m = a->cloud_cell;
    const WaterLevelStageReport r = RunWaterLevelStage(a->in, o, co, a->out);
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
