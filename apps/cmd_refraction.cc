// `rivermetry refraction` - corrects the underwater part of a cloud for refraction at the water surface
// (multimedia triangulation from the points' observations, Dietrich's multi-view angle correction, or the
// constant correction), filters the corrected bed (PCL SOR + MLS) and writes the classified cloud, a report
// and the effective options. Maps flags onto RefractionOptions and calls RunRefraction (refraction_stage.h).
#include <cmath>
#include <functional>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "core/config.h"
#include "core/error.h"
#include "refraction/refraction_stage.h"

namespace rivermetry {
namespace {

struct RefractionArgs {
  std::string cloud, cameras, out, config;
  std::string method = "multimedia", near_surface = "keep", aggregation = "mean";
  RefractionOptions o;  // flag targets (defaults), applied over --config only when given
  bool refine = false, reprojection = false, fallback = false, no_filter = false, no_sor = false, no_mls = false,
       mls_drop_unfitted = false, drop_observations = false;
};

void SetupRefraction(CLI::App* sub) {
  auto a = std::make_shared<RefractionArgs>();
  RefractionOptions& o = a->o;
  std::vector<std::pair<CLI::Option*, std::function<void(RefractionOptions*)>>> overrides;
  auto num = [&](const std::string& name, double* target, const std::string& help,
                 std::function<void(RefractionOptions*, double)> apply) {
    CLI::Option* opt = sub->add_option(name, *target, help)->capture_default_str();
    overrides.emplace_back(opt, [target, apply](RefractionOptions* r) { apply(r, *target); });
  };
  auto integer = [&](const std::string& name, int* target, const std::string& help,
                     std::function<void(RefractionOptions*, int)> apply) {
    CLI::Option* opt = sub->add_option(name, *target, help)->capture_default_str();
    overrides.emplace_back(opt, [target, apply](RefractionOptions* r) { apply(r, *target); });
  };
  auto flag = [&](const std::string& name, bool* target, const std::string& help,
                  std::function<void(RefractionOptions*)> apply) {
    CLI::Option* opt = sub->add_flag(name, *target, help);
    overrides.emplace_back(opt, [apply](RefractionOptions* r) { apply(r); });
  };
  auto text = [&](const std::string& name, std::string* target, const std::string& help,
                  std::function<void(RefractionOptions*, const std::string&)> apply) {
    CLI::Option* opt = sub->add_option(name, *target, help)->capture_default_str();
    overrides.emplace_back(opt, [target, apply](RefractionOptions* r) { apply(r, *target); });
  };

  sub->add_option("--cloud", a->cloud, "input cloud PLY (with an observation element for multimedia)")->required();
  sub->add_option("--cameras", a->cameras, "camera set JSON (cameras.json of the sfm stage); not needed for constant");
  sub->add_option("--out", a->out, "output directory")->required();
  sub->add_option("--config", a->config, "YAML file with refraction options (keys as in options.json); flags override it");
  text("--method", &a->method, "multimedia, angle, constant or none (classification only)",
       [](RefractionOptions* r, const std::string& v) { r->method = ParseRefractionMethod(v); });
  num("--water-level-m", &o.water_level_m, "water surface elevation (same datum as the cloud)",
      [](RefractionOptions* r, double v) { r->water_level_m = v; });
  num("--n-water", &o.indices.water, "refractive index of the water", [](RefractionOptions* r, double v) { r->indices.water = v; });
  num("--n-air", &o.indices.air, "refractive index of the air", [](RefractionOptions* r, double v) { r->indices.air = v; });
  num("--near-surface-band-m", &o.near_surface_band_m, "half-width of the band around the water level",
      [](RefractionOptions* r, double v) { r->near_surface_band_m = v; });
  text("--near-surface", &a->near_surface, "treatment of the near-surface band: keep, correct or drop",
       [](RefractionOptions* r, const std::string& v) { r->near_surface = ParseNearSurfaceTreatment(v); });
  num("--max-incidence-deg", &o.multimedia.max_incidence_deg, "reject air rays steeper off-vertical than this",
      [](RefractionOptions* r, double v) { r->multimedia.max_incidence_deg = v; });
  num("--preferred-max-incidence-deg", &o.multimedia.preferred_max_incidence_deg,
      "use only rays within this incidence when at least --min-rays are (0: off)",
      [](RefractionOptions* r, double v) { r->multimedia.preferred_max_incidence_deg = v; });
  integer("--min-rays", &o.multimedia.min_rays, "minimum usable rays per point",
          [](RefractionOptions* r, int v) { r->multimedia.min_rays = v; });
  num("--min-triangulation-angle-deg", &o.multimedia.min_triangulation_angle_deg, "minimum ray intersection angle",
      [](RefractionOptions* r, double v) { r->multimedia.min_triangulation_angle_deg = v; });
  num("--max-ray-distance-m", &o.multimedia.max_ray_distance_m, "flag points whose RMS ray distance exceeds this (0: off)",
      [](RefractionOptions* r, double v) { r->multimedia.max_ray_distance_m = v; });
  flag("--refine", &a->refine, "refine each point by minimising the reprojection error through the surface (Ceres)",
       [](RefractionOptions* r) { r->multimedia.refine_reprojection = true; });
  flag("--reprojection-error", &a->reprojection, "report the reprojection error through the surface",
       [](RefractionOptions* r) { r->multimedia.compute_reprojection_error = true; });
  num("--max-view-angle-deg", &o.angle.max_view_angle_deg, "angle method: skip cameras viewing further off nadir",
      [](RefractionOptions* r, double v) { r->angle.max_view_angle_deg = v; });
  num("--max-distance-m", &o.angle.max_distance_m, "angle method: skip cameras horizontally further (0: off)",
      [](RefractionOptions* r, double v) { r->angle.max_distance_m = v; });
  text("--aggregation", &a->aggregation, "angle method: mean or median of the per-camera depths",
       [](RefractionOptions* r, const std::string& v) { r->angle.aggregation = ParseDepthAggregation(v); });
  flag("--fallback-to-angle", &a->fallback, "multimedia: angle-correct points without enough observations",
       [](RefractionOptions* r) { r->fallback_to_angle = true; });
  flag("--no-filter", &a->no_filter, "skip the bed filters", [](RefractionOptions* r) { r->filter = false; });
  flag("--no-sor", &a->no_sor, "skip the statistical outlier removal", [](RefractionOptions* r) { r->filters.sor = false; });
  integer("--sor-k", &o.filters.sor_mean_k, "SOR neighbours", [](RefractionOptions* r, int v) { r->filters.sor_mean_k = v; });
  num("--sor-std", &o.filters.sor_std_mul, "SOR standard-deviation multiplier",
      [](RefractionOptions* r, double v) { r->filters.sor_std_mul = v; });
  flag("--no-mls", &a->no_mls, "skip the moving-least-squares smoothing", [](RefractionOptions* r) { r->filters.mls = false; });
  num("--mls-radius-m", &o.filters.mls_radius_m, "MLS search radius",
      [](RefractionOptions* r, double v) { r->filters.mls_radius_m = v; });
  integer("--mls-order", &o.filters.mls_polynomial_order, "MLS polynomial order",
          [](RefractionOptions* r, int v) { r->filters.mls_polynomial_order = v; });
  flag("--mls-drop-unfitted", &a->mls_drop_unfitted, "remove points MLS cannot fit (default: keep them unsmoothed)",
       [](RefractionOptions* r) { r->filters.mls_keep_unfitted = false; });
  num("--dedup-cell-m", &o.filters.dedup_cell_m, "merge underwater points closer than this grid cell before filtering",
      [](RefractionOptions* r, double v) { r->filters.dedup_cell_m = v; });
  flag("--drop-observations", &a->drop_observations, "do not write per-point observations to the output cloud",
       [](RefractionOptions* r) { r->keep_observations = false; });
  integer("--threads", &o.num_threads, "worker threads (0: all cores)", [](RefractionOptions* r, int v) {
    r->num_threads = v;
    r->filters.num_threads = v;
  });

  sub->callback([a, overrides]() {
    RefractionOptions opt;
    if (!a->config.empty()) {
      const YamlReader reader(LoadYamlFile(a->config), a->config);
      opt = RefractionOptionsFromYaml(reader.Has("refraction") ? reader.Child("refraction") : reader, false);
    }
    for (const auto& [cli_opt, apply] : overrides)
      if (cli_opt->count() > 0) apply(&opt);
    if (!std::isfinite(opt.water_level_m))
      ThrowInput("the water level is required: give --water-level-m or water_level_m in --config");
    if (a->cameras.empty() && (opt.method == RefractionMethod::kMultimedia || opt.method == RefractionMethod::kAngle))
      ThrowInput("--cameras is required for method {}", ToString(opt.method));
    const RefractionReport rep = RunRefraction(a->cloud, a->cameras, a->out, opt);
    std::cout << rep.Summary();
  });
}

const bool kRegistered = RegisterCommand(
    {"refraction", "Correct underwater points for refraction (multimedia / angle / constant) and filter the bed",
     SetupRefraction});

}  // namespace
}  // namespace rivermetry
