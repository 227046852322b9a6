#include "sfm/dense.h"

#include <set>
#include <vector>

#include <opencv2/core.hpp>

#include "core/constants.h"
#include "core/error.h"
#include "core/log.h"
#include "sfm/dense_steps.h"

namespace rivermetry {

void DenseOptions::Check() const {
  RM_CHECK_OPTION(downscale > 0 && downscale <= 1, "downscale", downscale);
  RM_CHECK_OPTION(pairs_per_image >= 1, "pairs_per_image", pairs_per_image);
  RM_CHECK_OPTION(min_baseline_ratio > 0, "min_baseline_ratio", min_baseline_ratio);
  RM_CHECK_OPTION(max_baseline_ratio > min_baseline_ratio, "max_baseline_ratio", max_baseline_ratio);
  RM_CHECK_OPTION(same_direction_max_baseline_ratio >= 0, "same_direction_max_baseline_ratio",
                  same_direction_max_baseline_ratio);
  RM_CHECK_OPTION(same_direction_max_angle_deg >= 0 && same_direction_max_angle_deg < 90,
                  "same_direction_max_angle_deg", same_direction_max_angle_deg);
  RM_CHECK_OPTION(min_shared_points >= 1, "min_shared_points", min_shared_points);
  RM_CHECK_OPTION(block_size >= 1 && block_size % 2 == 1 && block_size <= 21, "block_size", block_size);
  RM_CHECK_OPTION(uniqueness_ratio >= 0 && uniqueness_ratio <= 100, "uniqueness_ratio", uniqueness_ratio);
  RM_CHECK_OPTION(depth_margin >= 0 && depth_margin < 1, "depth_margin", depth_margin);
  RM_CHECK_OPTION(sample_step_px >= 1, "sample_step_px", sample_step_px);
  RM_CHECK_OPTION(min_ray_angle_deg >= 0 && min_ray_angle_deg < 90, "min_ray_angle_deg", min_ray_angle_deg);
  RM_CHECK_OPTION(max_ray_distance_px > 0, "max_ray_distance_px", max_ray_distance_px);
  RM_CHECK_OPTION(consistency_rel > 0 && consistency_rel < 1, "consistency_rel", consistency_rel);
  RM_CHECK_OPTION(min_agreeing_views >= 0, "min_agreeing_views", min_agreeing_views);
  RM_CHECK_OPTION(voxel_m >= 0, "voxel_m", voxel_m);
  RM_CHECK_OPTION(num_threads >= 1, "num_threads", num_threads);
}

PointCloud DenseReconstruct(const CameraNetwork& network, const ColmapModel& sparse, const std::string& images_dir,
                            const DenseOptions& o, DenseReport* report_out) {
  using namespace dense_internal;
  o.Check();
  DenseReport rep;
  Timer timer;
  cv::setNumThreads(o.num_threads);
  const int n = static_cast<int>(network.images.size());
  if (n < 2) ThrowProcessing("dense: the camera network has {} image(s); at least 2 are needed", n);

  // ---- views and sparse statistics
  std::vector<View> views = MakeViews(network, o.downscale);
  AddSparsePoints(sparse, &views);
  const SparseStatistics stats = SparseDepthStatistics(views);
  rep.median_gsd_m = stats.median_gsd_m;
  if (!(rep.median_gsd_m > 0)) ThrowProcessing("dense: no sparse point in front of any camera (depth range unknown)");
  rep.voxel_m = o.voxel_m > 0 ? o.voxel_m : rep.median_gsd_m / o.downscale;
  std::vector<Eigen::Vector3d> centers;
  for (const auto& v : views) centers.push_back(v.center);
  const LocalFrame frame = LocalFrame::AroundPoints(centers);

  // ---- pair selection, images (only those in a pair)
  const auto pairs = SelectPairs(views, o);
  if (pairs.empty())
    ThrowProcessing("dense: no image pair shares >= {} sparse points with a baseline/depth ratio in [{}, {}]",
                    o.min_shared_points, o.min_baseline_ratio, o.max_baseline_ratio);
  std::set<int> used;
  for (const auto& [key, choice] : pairs) {
    used.insert(key.first);
    used.insert(key.second);
  }
  LoadPairImages(used, images_dir, o.downscale, &views);

  // ---- pass 1: rectify, match, triangulate, splat depths
  std::vector<Candidate> cands;
  Progress progress("sfm: dense matching", static_cast<int64_t>(pairs.size()), "pairs");
  for (const auto& [key, choice] : pairs) {
    Timer pt;
    DensePair dp;
    dp.image_a = views[key.first].image->image_id;
    dp.image_b = views[key.second].image->image_id;
    dp.name_a = views[key.first].image->name;
    dp.name_b = views[key.second].image->name;
    dp.shared_points = choice.shared_points;
    dp.baseline_ratio = choice.baseline_ratio;
    const PairOutcome outcome =
        MatchPair(&views, key.first, key.second, sparse, frame, stats.network_depth_m, o, &dp, &cands);
    if (outcome == PairOutcome::kDifferentSizes) continue;
    if (outcome == PairOutcome::kMatched) {
      dp.seconds = pt.Seconds();
      rep.pairs.push_back(dp);
    }
    progress.Increment();
  }
  progress.Finish();
  rep.candidate_points = cands.size();
  rep.seconds_matching = timer.Seconds();
  Timer ft;

  // ---- pass 2: third-view consistency and voxel fusion
  auto voxels = FuseCandidates(cands, views, used, frame, rep.voxel_m, o, &rep.rejected_inconsistent);
  PointCloud cloud = CloudFromVoxels(&voxels, views, frame);
  rep.fused_points = cloud.size();
  rep.seconds_fusion = ft.Seconds();
  LogInfo("sfm: dense {} pairs, {} candidates, {} rejected by third views, {} fused points (voxel {:.3f} m), "
          "matching {:.1f} s, fusion {:.1f} s",
          rep.pairs.size(), rep.candidate_points, rep.rejected_inconsistent, rep.fused_points, rep.voxel_m,
          rep.seconds_matching, rep.seconds_fusion);
  if (report_out) *report_out = rep;
  return cloud;
}

}  // namespace rivermetry
