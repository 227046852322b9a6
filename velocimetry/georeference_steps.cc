#include "velocimetry/georeference_steps.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/geometry.h"
#include "velocimetry/coregistration.h"
#include "core/constants.h"
#include "core/stats.h"

namespace rivermetry::ptv_internal {

double AzimuthDeg(const Eigen::Vector2d& v) {
  double a = std::atan2(v.x(), v.y()) * 180 / kPi;
  if (a < 0) a += 360;
  return a;
}

double AngleDiffDeg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180) d -= 360;
  if (d < -180) d += 360;
  return std::abs(d);
}

TrackPointsOnPlane GeoreferenceTrackPoints(const Track& track, const PtvInputs& inputs, double max_incidence_deg,
                                           const std::map<int64_t, Eigen::Matrix3d>& homographies) {
  const Camera& cam = inputs.camera;
  const Eigen::Matrix3d K_inv = cam.K().inverse();
  const double min_cos = std::cos(max_incidence_deg * kPi / 180);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  TrackPointsOnPlane out;
  for (const auto& p : track.points) {
    Eigen::Vector3d ray_in_cam;
    Rigid3d cam_from_world = inputs.cam_from_world;
    if (!homographies.empty()) {
      const auto it = homographies.find(p.frame_index);
      if (it == homographies.end()) {
        ++out.unregistered;
        out.points_in_world.push_back(Eigen::Vector3d::Constant(nan));
        continue;
      }
      const Eigen::Vector2d u_ref = ApplyHomography(it->second, cam.UndistortPixel(p.pixel));
      ray_in_cam = (K_inv * u_ref.homogeneous()).normalized();
    } else {
      const auto it = inputs.cam_from_world_per_frame.find(p.frame_index);
      if (it != inputs.cam_from_world_per_frame.end()) cam_from_world = it->second;
      ray_in_cam = cam.PixelToRay(p.pixel);
    }
    const Rigid3d world_from_cam = cam_from_world.Inverse();
    Ray ray;
    ray.origin = world_from_cam.translation;
    ray.direction = world_from_cam.rotation * ray_in_cam;
    const RayPlaneHit hit = IntersectRayPlane(ray, inputs.water_plane_in_world, min_cos);
    if (hit.status == RayPlaneStatus::kBehind) ++out.behind;
    if (hit.status == RayPlaneStatus::kParallel) ++out.grazing;
    if (!hit.ok()) {
      out.points_in_world.push_back(Eigen::Vector3d::Constant(nan));
      continue;
    }
    out.points_in_world.push_back(hit.point);
    out.times_s.push_back(p.time_s);
    out.hits_in_world.push_back(hit.point);
  }
  return out;
}

std::string TrackImageFilter(const Track& track, const std::vector<Eigen::Vector3d>& points_in_world,
                             int possible_points, const PtvInputs& inputs, bool moving,
                             const TrackFilterOptions& options) {
  if (!moving) return ImageTrackFilter(track, possible_points, options);
  Track stab = track;
  stab.points.clear();
  for (size_t i = 0; i < track.points.size(); ++i) {
    if (!points_in_world[i].allFinite()) continue;
    TrackPoint p = track.points[i];
    p.pixel = inputs.camera.Project(inputs.cam_from_world.Apply(points_in_world[i]));
    if (p.pixel.allFinite()) stab.points.push_back(p);
  }
  return ImageTrackFilter(stab, possible_points, options);
}

void FitTrackVelocity(const std::vector<double>& ts, const std::vector<Eigen::Vector3d>& xs,
                      const std::string& method, TrackVelocity* v) {
  if (xs.size() < 2) return;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  double tm = 0;
  for (size_t i = 0; i < xs.size(); ++i) {
    mean += xs[i];
    tm += ts[i];
  }
  mean /= double(xs.size());
  tm /= double(xs.size());
  v->center_in_world = mean;
  v->duration_s = ts.back() - ts.front();
  if (!(v->duration_s > 0)) {
    if (v->rejected_by.empty()) v->rejected_by = "zero_duration";
    return;
  }
  if (method == "endpoints") {
    const Eigen::Vector3d d = xs.back() - xs.front();
    v->velocity_m_s = d.head<2>() / v->duration_s;
  } else {
    double stt = 0;
    Eigen::Vector3d stx = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < xs.size(); ++i) {
      stt += (ts[i] - tm) * (ts[i] - tm);
      stx += (ts[i] - tm) * (xs[i] - mean);
    }
    v->velocity_m_s = (stx / stt).head<2>();
  }
  v->speed_m_s = v->velocity_m_s.norm();
  v->direction_deg = AzimuthDeg(v->velocity_m_s);
}

double MainDirectionFilter(double max_deviation_deg, std::vector<TrackVelocity>* velocities) {
  // Circular mean of the surviving tracks.
  Eigen::Vector2d dir_sum = Eigen::Vector2d::Zero();
  for (const auto& v : *velocities)
    if (v.rejected_by.empty() && v.speed_m_s > 0) dir_sum += v.velocity_m_s / v.speed_m_s;
  const double main_dir = dir_sum.norm() > 0 ? AzimuthDeg(dir_sum) : 0.0;
  for (auto& v : *velocities)
    if (v.rejected_by.empty() && AngleDiffDeg(v.direction_deg, main_dir) > max_deviation_deg)
      v.rejected_by = "main_direction";
  return main_dir;
}

void StatisticalFilter(double k, std::vector<TrackVelocity>* velocities) {
  if (!(k > 0)) return;
  double s = 0, s2 = 0;
  int n = 0;
  for (const auto& v : *velocities)
    if (v.rejected_by.empty()) {
      s += v.speed_m_s;
      s2 += v.speed_m_s * v.speed_m_s;
      ++n;
    }
  if (n < 3) return;
  const double m = s / n, sd = std::sqrt(std::max(0.0, s2 / n - m * m));
  for (auto& v : *velocities)
    if (v.rejected_by.empty() && std::abs(v.speed_m_s - m) > k * sd) v.rejected_by = "statistical";
}

void LocalFilter(const TrackFilterOptions& fo, std::vector<TrackVelocity>* velocities) {
  std::vector<TrackVelocity>& out = *velocities;
  std::vector<size_t> kept;
  for (size_t i = 0; i < out.size(); ++i)
    if (out[i].rejected_by.empty()) kept.push_back(i);
  std::vector<bool> reject(out.size(), false);
  const double r2 = fo.local_radius_m * fo.local_radius_m;
  for (size_t i : kept) {
    std::vector<double> nb;
    for (size_t j : kept)
      if (j != i && (out[j].center_in_world - out[i].center_in_world).head<2>().squaredNorm() <= r2)
        nb.push_back(out[j].speed_m_s);
    if (int(nb.size()) < fo.local_min_neighbours) continue;
    const double med = Quantile(nb, 0.5);
    if (med > 0 && std::abs(out[i].speed_m_s - med) / med > fo.local_max_relative_deviation) reject[i] = true;
  }
  for (size_t i : kept)
    if (reject[i]) out[i].rejected_by = "local";
}

void TrackStatistics(const std::vector<TrackVelocity>& velocities, PtvReport* report) {
  report->tracks_total = int64_t(velocities.size());
  report->tracks_kept = 0;
  report->rejected_by.clear();
  std::vector<double> speeds;
  for (const auto& v : velocities) {
    if (v.rejected_by.empty()) {
      ++report->tracks_kept;
      speeds.push_back(v.speed_m_s);
    } else {
      ++report->rejected_by[v.rejected_by];
    }
  }
  if (speeds.empty()) return;
  double s = 0, s2 = 0;
  for (double x : speeds) {
    s += x;
    s2 += x * x;
  }
  report->speed_mean_m_s = s / speeds.size();
  report->speed_std_m_s = std::sqrt(std::max(0.0, s2 / speeds.size() - report->speed_mean_m_s * report->speed_mean_m_s));
  report->speed_median_m_s = Quantile(speeds, 0.5);
  report->speed_p10_m_s = Quantile(speeds, 0.1);
  report->speed_p90_m_s = Quantile(speeds, 0.9);
}

}  // namespace rivermetry::ptv_internal
