#include "refraction/bed_filter.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>

#include "core/error.h"
#include "core/log.h"

namespace rivermetry {

void BedFilterOptions::Check() const {
  RM_CHECK_OPTION(std::isfinite(dedup_cell_m) && dedup_cell_m >= 0, "dedup_cell_m", dedup_cell_m);
  RM_CHECK_OPTION(sor_mean_k >= 2 && sor_mean_k <= 1000, "sor_mean_k", sor_mean_k);
  RM_CHECK_OPTION(std::isfinite(sor_std_mul) && sor_std_mul > 0, "sor_std_mul", sor_std_mul);
  RM_CHECK_OPTION(std::isfinite(mls_radius_m) && mls_radius_m > 0, "mls_radius_m", mls_radius_m);
  RM_CHECK_OPTION(mls_polynomial_order >= 0 && mls_polynomial_order <= 3, "mls_polynomial_order",
                  mls_polynomial_order);
  RM_CHECK_OPTION(num_threads >= 0 && num_threads <= 256, "num_threads", num_threads);
}

Json BedFilterReport::ToJson() const {
  return Json{{"input", input},
              {"non_finite_removed", non_finite_removed},
              {"duplicates_removed", duplicates_removed},
              {"sor_input", sor_input},
              {"sor_removed", sor_removed},
              {"mls_input", mls_input},
              {"mls_output", mls_output},
              {"mls_unfitted_kept", mls_unfitted_kept},
              {"mls_unfitted_removed", mls_unfitted_removed},
              {"mls_median_shift_m", mls_median_shift_m},
              {"mls_max_shift_m", mls_max_shift_m},
              {"output", output},
              {"seconds", seconds}};
}

BedFilterReport FilterBed(PointCloud* cloud, std::vector<bool>* select, const BedFilterOptions& opt) {
  opt.Check();
  Timer timer;
  BedFilterReport rep;
  const size_t n = cloud->size();
  if (select->size() != n) ThrowProcessing("FilterBed: selection has {} entries for {} points", select->size(), n);
  std::vector<bool> keep(n, true);
  std::vector<size_t> sel;
  for (size_t i = 0; i < n; ++i) {
    if (!(*select)[i]) continue;
    ++rep.input;
    if (!cloud->xyz[i].allFinite()) {
      keep[i] = false;
      ++rep.non_finite_removed;
      continue;
    }
    sel.push_back(i);
  }
  std::vector<double>& shift = cloud->scalars["mls_shift_m"];
  shift.assign(n, 0.0);
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(sel.size());
  for (size_t i : sel) pts.push_back(cloud->xyz[i]);
  const LocalFrame frame = LocalFrame::AroundPoints(pts);

  if (opt.dedup_cell_m > 0 && sel.size() > 1) {
    struct Key {
      int64_t x, y, z;
      size_t index;
    };
    std::vector<Key> keys;
    keys.reserve(sel.size());
    for (size_t i : sel) {
      const Eigen::Vector3d l = frame.ToLocal(cloud->xyz[i]) / opt.dedup_cell_m;
      keys.push_back({static_cast<int64_t>(std::floor(l.x())), static_cast<int64_t>(std::floor(l.y())),
                      static_cast<int64_t>(std::floor(l.z())), i});
    }
    std::sort(keys.begin(), keys.end(), [](const Key& a, const Key& b) {
      if (a.x != b.x) return a.x < b.x;
      if (a.y != b.y) return a.y < b.y;
      if (a.z != b.z) return a.z < b.z;
      return a.index < b.index;
    });
    for (size_t k = 1; k < keys.size(); ++k) {
      if (keys[k].x == keys[k - 1].x && keys[k].y == keys[k - 1].y && keys[k].z == keys[k - 1].z) {
        keep[keys[k].index] = false;
        ++rep.duplicates_removed;
      }
    }
    std::vector<size_t> rest;
    rest.reserve(sel.size());
    for (size_t i : sel)
      if (keep[i]) rest.push_back(i);
    sel.swap(rest);
  }

  auto to_pcl = [&](const std::vector<size_t>& idx) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
    pc->resize(idx.size());
    for (size_t k = 0; k < idx.size(); ++k) {
      const Eigen::Vector3d l = frame.ToLocal(cloud->xyz[idx[k]]);
      (*pc)[k] = pcl::PointXYZ(static_cast<float>(l.x()), static_cast<float>(l.y()), static_cast<float>(l.z()));
    }
    pc->width = static_cast<uint32_t>(idx.size());
    pc->height = 1;
    pc->is_dense = true;
    return pc;
  };

  if (opt.sor && sel.size() > static_cast<size_t>(opt.sor_mean_k)) {
    rep.sor_input = sel.size();
    auto pc = to_pcl(sel);
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(pc);
    sor.setMeanK(opt.sor_mean_k);
    sor.setStddevMulThresh(opt.sor_std_mul);
    pcl::Indices inliers;
    sor.filter(inliers);
    std::vector<bool> inlier(sel.size(), false);
    for (int k : inliers)
      if (k >= 0 && static_cast<size_t>(k) < sel.size()) inlier[k] = true;
    std::vector<size_t> rest;
    rest.reserve(inliers.size());
    for (size_t k = 0; k < sel.size(); ++k) {
      if (inlier[k]) {
        rest.push_back(sel[k]);
      } else {
        keep[sel[k]] = false;
        ++rep.sor_removed;
      }
    }
    sel.swap(rest);
  } else if (opt.sor) {
    rep.sor_input = sel.size();
    LogWarning("refraction filter: {} underwater points, too few for the outlier filter (k = {}); skipped",
               sel.size(), opt.sor_mean_k);
  }

  if (opt.mls && sel.size() >= 3) {
    rep.mls_input = sel.size();
    auto pc = to_pcl(sel);
    pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointXYZ> mls;
    mls.setInputCloud(pc);
    mls.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
    mls.setSearchRadius(opt.mls_radius_m);
    mls.setPolynomialOrder(opt.mls_polynomial_order);
    mls.setComputeNormals(false);
    const unsigned threads = opt.num_threads > 0 ? opt.num_threads : std::max(1u, std::thread::hardware_concurrency());
    mls.setNumberOfThreads(threads);
    pcl::PointCloud<pcl::PointXYZ> out;
    mls.process(out);
    const auto corr = mls.getCorrespondingIndices();
    std::vector<bool> fitted(sel.size(), false);
    std::vector<double> shifts;
    if (corr && corr->indices.size() == out.size()) {
      for (size_t j = 0; j < out.size(); ++j) {
        const int k = corr->indices[j];
        if (k < 0 || static_cast<size_t>(k) >= sel.size() || fitted[k]) continue;
        const Eigen::Vector3d local(out[j].x, out[j].y, out[j].z);
        if (!local.allFinite()) continue;
        const size_t i = sel[k];
        // Keep the double precision of the input: apply the float shift computed in the local frame.
        const Eigen::Vector3d in_local((*pc)[k].x, (*pc)[k].y, (*pc)[k].z);
        const Eigen::Vector3d d = local - in_local;
        cloud->xyz[i] += d;
        shift[i] = d.norm();
        shifts.push_back(shift[i]);
        fitted[k] = true;
      }
    } else {
      ThrowProcessing("MLS returned {} points but {} correspondences", out.size(),
                      corr ? corr->indices.size() : size_t(0));
    }
    rep.mls_output = shifts.size();
    for (size_t k = 0; k < sel.size(); ++k) {
      if (fitted[k]) continue;
      if (opt.mls_keep_unfitted) {
        ++rep.mls_unfitted_kept;
      } else {
        keep[sel[k]] = false;
        ++rep.mls_unfitted_removed;
      }
    }
    if (!shifts.empty()) {
      std::nth_element(shifts.begin(), shifts.begin() + shifts.size() / 2, shifts.end());
      rep.mls_median_shift_m = shifts[shifts.size() / 2];
      rep.mls_max_shift_m = *std::max_element(shifts.begin(), shifts.end());
    }
  }

  size_t removed = 0;
  for (size_t i = 0; i < n; ++i) removed += !keep[i];
  if (removed > 0) {
    std::vector<bool> new_select;
    new_select.reserve(n - removed);
    for (size_t i = 0; i < n; ++i)
      if (keep[i]) new_select.push_back((*select)[i]);
    *cloud = cloud->Select(keep);
    *select = std::move(new_select);
  }
  rep.output = 0;
  for (bool s : *select) rep.output += s;
  rep.seconds = timer.Seconds();
  return rep;
}

}  // namespace rivermetry
