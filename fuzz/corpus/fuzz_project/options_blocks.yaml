project: {name: fuzz, crs: "EPSG:32633"}
inputs:
  photos: /
  gcps: /dev/null
  gcp_observations: /dev/null
  water_level_m: 1.0
  sections: /dev/null
  videos: [{name: v, file: /dev/null, camera: /dev/null, pose: /dev/null, moving: true}]
sfm: {run_dense: false, colmap: {matcher: sequential, max_num_features: 2000}, georef: {refine_intrinsics: true}, dense: {downscale: 0.25}}
water_level: {pixel_sigma_px: 1.5, cloud: {cell_size_m: 0.2, dry_classes: [2]}}
refraction: {method: angle, sor_mean_k: 12}
surface: {dem: {cell_size_m: 0.2, statistic: mean, exclude_classes: [9, 42]}, mesh_from: points}
sections: {sensitivity_deltas_m: [0.01, 0.05], survey: {max_offset_m: 2}}
ptv: {tracker: {template_size_px: 15, subpixel: gaussian}, background: off, coregistration: {detector: orb}, mask: {erode_px: 3}, resection: {min_gcps: 5}}
discharge: {station_count: 21, fill: interpolate, coefficient: {model: log, roughness_ks_m: 0.1}}
