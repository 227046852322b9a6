#include "refraction/angle_correction.h"

#include <algorithm>
#include <cmath>

#include "core/constants.h"
#include "core/error.h"

namespace rivermetry {

const char* ToString(DepthAggregation a) { return a == DepthAggregation::kMedian ? "median" : "mean"; }

DepthAggregation ParseDepthAggregation(const std::string& name) {
  if (name == "mean") return DepthAggregation::kMean;
  if (name == "median") return DepthAggregation::kMedian;
  ThrowInput("invalid option angle_aggregation = '{}' (expected mean or median)", name);
}

void AngleCorrectionOptions::Check() const {
  RM_CHECK_OPTION(max_view_angle_deg > 0 && max_view_angle_deg < 90, "max_view_angle_deg", max_view_angle_deg);
  RM_CHECK_OPTION(std::isfinite(max_distance_m) && max_distance_m >= 0, "max_distance_m", max_distance_m);
  RM_CHECK_OPTION(std::isfinite(image_margin_px) && image_margin_px >= 0, "image_margin_px", image_margin_px);
  RM_CHECK_OPTION(min_cameras >= 1, "min_cameras", min_cameras);
}

const char* ToString(AngleStatus s) {
  switch (s) {
    case AngleStatus::kCorrected: return "corrected";
    case AngleStatus::kNotUnderwater: return "not below the water surface";
    case AngleStatus::kNoCamera: return "no camera sees the point within the limits";
  }
  return "?";
}

double AngleCorrectedDepth(double h_a, double r, const RefractiveIndices& ind) {
  const double ratio = ind.Ratio();
  if (r < 1e-6) return h_a * ratio;  // limit tan(r)/tan(i) -> n_water/n_air
  const double i = std::asin(std::sin(r) / ratio);
  return h_a * std::tan(r) / std::tan(i);
}

AngleCorrectedPoint AngleCorrectPoint(const Eigen::Vector3d& p, const CameraSet& cameras, const Plane& plane,
                                      const RefractiveIndices& ind, const AngleCorrectionOptions& opt,
                                      std::vector<double>* depths) {
  AngleCorrectedPoint out;
  out.apparent_depth_m = -plane.SignedDistance(p);
  if (!(out.apparent_depth_m > 0)) {
    out.status = AngleStatus::kNotUnderwater;
    return out;
  }
  depths->clear();
  const double max_r = opt.max_view_angle_deg * kDegToRad;
  for (size_t k = 0; k < cameras.size(); ++k) {
    const RegisteredImage& im = cameras.image(k);
    Eigen::Vector2d px;
    if (!CameraSeesPoint(im.camera, im.cam_from_world.Apply(p), opt.image_margin_px, &px)) continue;
    ++out.cameras_seeing;
    const Eigen::Vector3d v = cameras.center_in_world(k) - p;
    const double dz = plane.normal.dot(v);
    if (!(dz > 0)) continue;
    const double horizontal = (v - dz * plane.normal).norm();
    if (opt.max_distance_m > 0 && horizontal > opt.max_distance_m) continue;
    const double r = std::atan(horizontal / dz);
    if (r > max_r) continue;
    depths->push_back(AngleCorrectedDepth(out.apparent_depth_m, r, ind));
  }
  out.camera_count = static_cast<int>(depths->size());
  if (out.camera_count < opt.min_cameras || out.camera_count == 0) {
    out.status = AngleStatus::kNoCamera;
    return out;
  }
  double mean = 0;
  for (double h : *depths) mean += h;
  mean /= depths->size();
  double var = 0;
  for (double h : *depths) var += (h - mean) * (h - mean);
  out.depth_spread_m = std::sqrt(var / depths->size());
  double h = mean;
  if (opt.aggregation == DepthAggregation::kMedian) {
    const size_t m = depths->size() / 2;
    std::nth_element(depths->begin(), depths->begin() + m, depths->end());
    h = (*depths)[m];
    if (depths->size() % 2 == 0) h = 0.5 * (h + *std::max_element(depths->begin(), depths->begin() + m));
  }
  out.corrected_depth_m = h;
  out.point_in_world = p - (h - out.apparent_depth_m) * plane.normal;
  out.status = AngleStatus::kCorrected;
  return out;
}

}  // namespace rivermetry
