// SfM benchmark: seconds per stage (extraction, matching, mapping, adjustment, dense) and peak memory, plus
// the accuracy figures of the targets against the virtual river's truth.
//
//   bench_sfm --survey DIR --out DIR [--model DIR] [--estimate-intrinsics] [--downscale S] [--keep-underwater]
//       DIR from `rivermetry simulate --preset small|reach --no-video --out DIR`; prints check-point RMSE
//       in GSD, dense dry-ground median |dz| in GSD and coverage of the dry area seen by >= 2 images.
//       --config takes a YAML with the project's `sfm:` keys (colmap:, georef:, dense:).
//   bench_sfm --lund DIR --out DIR [--model DIR]
//       the real photos (../shared/data/lund/images), georeferenced from EXIF GPS.
#include <cstring>
#include <iostream>

#include "core/config.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/ply.h"
#include "sfm/camera_network.h"
#include "sfm/evaluate.h"
#include "sfm/sfm_pipeline.h"

using namespace rivermetry;

int main(int argc, char** argv) {
  std::string survey, lund, out, model, matcher, config;
  int max_features = 0;
  bool estimate = false, refine = false, keep_underwater = false;
  double downscale = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << a << " needs a value\n";
        std::exit(1);
      }
      return argv[++i];
    };
    if (a == "--survey") survey = next();
    else if (a == "--lund") lund = next();
    else if (a == "--out") out = next();
    else if (a == "--model") model = next();
    else if (a == "--downscale") downscale = std::stod(next());
    else if (a == "--estimate-intrinsics") estimate = true;
    else if (a == "--matcher") matcher = next();
    else if (a == "--refine-intrinsics") refine = true;
    else if (a == "--keep-underwater") keep_underwater = true;
    else if (a == "--config") config = next();
    else if (a == "--max-features") max_features = std::stoi(next());
    else {
      std::cerr << "usage: bench_sfm (--survey DIR | --lund DIR) --out DIR [--model DIR] [--estimate-intrinsics] "
                   "[--downscale S] [--matcher M] [--max-features N] [--refine-intrinsics] [--keep-underwater] [--config SFM.yaml]\n";
      return 1;
    }
  }
  if ((survey.empty() == lund.empty()) || out.empty()) {
    std::cerr << "give --survey or --lund, and --out\n";
    return 1;
  }
  try {
    SfmOptions o;
    if (!config.empty()) ApplySfmYaml(YamlReader(LoadYamlFile(config), config), &o);
    o.out_dir = out;
    o.input_model = model;
    if (downscale > 0) o.dense_options.downscale = downscale;
    if (!matcher.empty()) o.colmap.matcher = matcher;
    o.georef.ba.refine_intrinsics = refine;
    if (max_features > 0) o.colmap.max_num_features = max_features;
    if (!survey.empty()) {
      o.images_dir = survey + "/photos";
      o.gcps = survey + "/gcps.csv";
      o.gcp_observations = survey + "/gcp_observations.csv";
      o.gnss_csv = survey + "/gnss.csv";
      // The water-line clicks give the level below which tie points stay out of the adjustment.
      o.waterline_observations = survey + "/waterline_observations.csv";
      o.georef.exclude_underwater_tie_points = !keep_underwater;
      o.crs = "EPSG:32633";
      if (!estimate) o.camera_file = survey + "/cameras/survey_camera.yaml";
    } else {
      o.images_dir = lund;
      o.gnss_from_exif = true;
      o.dense = false;
    }
    const SfmReport r = RunSfm(o);
    std::cout << "== bench_sfm " << (survey.empty() ? lund : survey) << "\n";
    std::cout << fmt::format("images: {} input, {} registered ({:.1f} %), {} sparse points, matcher {}\n",
                             r.colmap.input_images.size(), r.registered_images,
                             100.0 * r.registered_images / std::max<size_t>(1, r.colmap.input_images.size()),
                             r.colmap.points3d, r.colmap.matcher);
    std::cout << fmt::format("seconds: extraction {:.1f}  matching {:.1f}  mapping {:.1f}  adjustment {:.1f}  dense "
                             "{:.1f}  total {:.1f}\n",
                             r.seconds_extraction, r.seconds_matching, r.seconds_mapping, r.seconds_georef,
                             r.seconds_dense, r.seconds_total);
    std::cout << fmt::format("peak memory MiB: extraction {:.0f}  matching {:.0f}  mapping {:.0f}  adjustment {:.0f}  "
                             "dense {:.0f}  peak {:.0f}\n",
                             r.memory_extraction_mib, r.memory_matching_mib, r.memory_mapping_mib, r.memory_georef_mib,
                             r.memory_dense_mib, r.peak_memory_mib);
    const double n = double(std::max<size_t>(1, r.colmap.input_images.size()));
    std::cout << fmt::format("per photo: {:.2f} s in all (extraction {:.2f}, matching {:.2f}, mapping {:.2f}, "
                             "adjustment {:.2f}, dense {:.2f})\n",
                             r.seconds_total / n, r.seconds_extraction / n, r.seconds_matching / n,
                             r.seconds_mapping / n, r.seconds_georef / n, r.seconds_dense / n);
    if (!survey.empty()) {
      const SurveyTruthEvaluation e = EvaluateSfmOnVirtualRiver(r, o, survey, JoinPath(out, "dense_coverage.png"));
      const double gsd = e.gsd_m;
      std::cout << fmt::format("GSD (median depth / f): {:.4f} m\n", gsd);
      std::cout << fmt::format("check points: {}  RMSE xy {:.4f} m = {:.2f} GSD (target <= 1.5)  z {:.4f} m = {:.2f} "
                               "GSD (target <= 2.5)\n",
                               e.check_points, e.check_rmse_xy_m, e.check_rmse_xy_m / gsd, e.check_rmse_z_m,
                               e.check_rmse_z_m / gsd);
      if (r.dense_points > 0) {
        const DenseEvaluation& ev = e.dense;
        std::cout << fmt::format("dense: {} points, {} over dry ground: median |dz| {:.4f} m = {:.2f} GSD (target <= 2), "
                                 "mean dz {:.4f}, RMSE {:.4f}, p90 |dz| {:.4f} m\n",
                                 r.dense_points, ev.points_evaluated, ev.median_abs_dz_m, ev.median_abs_dz_m / gsd,
                                 ev.mean_dz_m, ev.rmse_dz_m, ev.p90_abs_dz_m);
        std::cout << fmt::format("dense coverage of dry ground seen by >= 2 images ({:.2f} m cells): {:.1f} % ({} of {}) "
                                 "(target >= 80 %)\n",
                                 e.coverage_cell_m, 100 * ev.coverage, ev.dry_cells_covered, ev.dry_cells_seen_twice);
        std::cout << fmt::format("dense coverage of dry ground seen by >= 2 near-nadir images: {:.1f} % ({} of {}); "
                                 "the rest is seen by oblique photos only\n",
                                 100 * ev.coverage_nadir, ev.dry_cells_covered_nadir, ev.dry_cells_seen_twice_nadir);
      }
    } else {
      std::cout << fmt::format("camera positions vs EXIF GPS: {} cameras, RMSE xy {:.2f} m, z {:.2f} m ({})\n",
                               r.georef.cameras.size(), r.georef.camera_rmse_xy_m, r.georef.camera_rmse_z_m,
                               r.georef.reference);
    }
  } catch (const std::exception& e) {
    std::cerr << "bench_sfm: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
