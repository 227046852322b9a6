// The option registrations of the refraction library (core/options.h): the single source of the CLI flags
// of `rivermetry refraction`, the project file's `refraction:` keys (a flat mapping), options.json and the
// Python keywords.
#include "core/options.h"
#include "refraction/refraction_stage.h"

namespace rivermetry {

void DescribeOptions(OptionGroup g, RefractionOptions& o) {
  g.AddChoice("method", &o.method,
              {{"multimedia", RefractionMethod::kMultimedia}, {"angle", RefractionMethod::kAngle},
               {"constant", RefractionMethod::kConstant}, {"none", RefractionMethod::kNone}},
              "correction: multimedia triangulation, angle, constant factor or none (classification only)");
  g.Add("water_level_m", &o.water_level_m, "water surface elevation, same datum as the cloud, m").Flag("water-level-m");
  g.Add("refractive_index_air", &o.indices.air, "refractive index of the air").Flag("n-air");
  g.Add("refractive_index_water", &o.indices.water, "refractive index of the water").Flag("n-water");
  g.Add("near_surface_band_m", &o.near_surface_band_m, "half-width of the band around the water level, m");
  g.AddChoice("near_surface", &o.near_surface,
              {{"keep", NearSurfaceTreatment::kKeep}, {"correct", NearSurfaceTreatment::kCorrect},
               {"drop", NearSurfaceTreatment::kDrop}},
              "treatment of the points in the near-surface band");
  g.Add("max_incidence_deg", &o.multimedia.max_incidence_deg, "multimedia: reject air rays steeper off-vertical, degrees");
  g.Add("preferred_max_incidence_deg", &o.multimedia.preferred_max_incidence_deg,
        "multimedia: use only rays within this incidence when at least min_rays are (0: off), degrees");
  g.Add("min_rays", &o.multimedia.min_rays, "multimedia: usable rays needed per point");
  g.Add("min_triangulation_angle_deg", &o.multimedia.min_triangulation_angle_deg,
        "multimedia: smallest ray intersection angle, degrees");
  g.Add("max_ray_distance_m", &o.multimedia.max_ray_distance_m,
        "multimedia: flag points whose RMS ray distance exceeds this (0: off), m");
  g.Add("refine_reprojection", &o.multimedia.refine_reprojection,
        "multimedia: refine each point by its reprojection error through the surface (Ceres)")
      .Flag("refine");
  g.Add("compute_reprojection_error", &o.multimedia.compute_reprojection_error,
        "multimedia: report the reprojection error through the surface")
      .Flag("reprojection-error");
  g.Add("max_view_angle_deg", &o.angle.max_view_angle_deg, "angle: skip cameras viewing further off nadir, degrees");
  g.Add("max_distance_m", &o.angle.max_distance_m, "angle: skip cameras horizontally further (0: off), m");
  g.AddChoice("angle_aggregation", &o.angle.aggregation,
              {{"mean", DepthAggregation::kMean}, {"median", DepthAggregation::kMedian}},
              "angle: mean or median of the per-camera depths")
      .Flag("aggregation");
  g.Add("image_margin_px", &o.angle.image_margin_px, "angle: cameras must see the point this far inside the image, px");
  g.Add("min_cameras", &o.angle.min_cameras, "angle: cameras needed per point");
  g.Add("fallback_to_angle", &o.fallback_to_angle, "multimedia: angle-correct points without enough observations");
  g.Add("filter", &o.filter, "run the bed filters (SOR + MLS) on the corrected points").FlagSetsFalse("no-filter");
  g.Add("dedup_cell_m", &o.filters.dedup_cell_m, "merge underwater points closer than this grid cell first, m");
  g.Add("sor", &o.filters.sor, "statistical outlier removal").FlagSetsFalse("no-sor");
  g.Add("sor_mean_k", &o.filters.sor_mean_k, "SOR neighbours").Flag("sor-k");
  g.Add("sor_std_mul", &o.filters.sor_std_mul, "SOR standard-deviation multiplier").Flag("sor-std");
  g.Add("mls", &o.filters.mls, "moving-least-squares smoothing").FlagSetsFalse("no-mls");
  g.Add("mls_radius_m", &o.filters.mls_radius_m, "MLS search radius, m");
  g.Add("mls_polynomial_order", &o.filters.mls_polynomial_order, "MLS polynomial order").Flag("mls-order");
  g.Add("mls_keep_unfitted", &o.filters.mls_keep_unfitted, "keep points MLS cannot fit (unsmoothed)")
      .FlagSetsFalse("mls-drop-unfitted");
  g.Add("keep_observations", &o.keep_observations, "write per-point observations to the output cloud")
      .FlagSetsFalse("drop-observations");
  g.Add("num_threads", &o.num_threads, "worker threads (0: all cores; the bed filters use the same)").Flag("threads");
}

Json RefractionOptionsToJson(const RefractionOptions& options) { return OptionsToJson(options); }

RefractionOptions RefractionOptionsFromYaml(const YamlReader& r, bool require_water_level) {
  RefractionOptions o;
  ReadOptionsYaml(r, &o);
  if (require_water_level) {
    if (!r.Has("water_level_m")) ThrowInput("{}: missing required key '{}'", r.file(),
                                            r.prefix().empty() ? std::string("water_level_m") : r.prefix() + ".water_level_m");
    o.Check();
  }
  return o;
}

}  // namespace rivermetry
