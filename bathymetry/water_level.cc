#include "bathymetry/water_level.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <fmt/format.h>

#include "bathymetry/mesh_section.h"
#include "bathymetry/surface.h"
#include "core/constants.h"
#include "core/error.h"
#include "core/log.h"
#include "core/stats.h"

namespace rivermetry {
namespace {

std::string BaseName(const std::string& path) {
  const size_t k = path.find_last_of("/\\");
  return k == std::string::npos ? path : path.substr(k + 1);
}

double Mad(const std::vector<double>& v, double med) {
  std::vector<double> d;
  d.reserve(v.size());
  for (double x : v) d.push_back(std::abs(x - med));
  return Median(d);
}

}  // namespace

// ---- Camera file -------------------------------------------------------------------------------------------

std::vector<PosedImage> PosedImagesFromNetwork(const CameraNetwork& network, const std::string& what) {
  std::vector<PosedImage> out;
  std::set<std::string> names;
  for (size_t k = 0; k < network.images.size(); ++k) {
    const NetworkImage& im = network.images[k];
    if (im.name.empty()) ThrowInput("{}: images[{}]: missing string field 'name'", what, k);
    PosedImage p;
    p.name = BaseName(im.name);
    if (!names.insert(p.name).second) ThrowInput("{}: image '{}': duplicate image name", what, p.name);
    p.camera = im.camera;
    p.cam_from_world = im.cam_from_world;
    out.push_back(std::move(p));
  }
  if (out.empty()) ThrowInput("{}: no images", what);
  return out;
}

std::vector<PosedImage> ReadPosedImagesJson(const std::string& path) {
  return PosedImagesFromNetwork(ReadCameraNetwork(path), path);
}

CameraNetwork PosedImagesToNetwork(const std::vector<PosedImage>& images) {
  CameraNetwork n;
  int32_t id = 1;
  for (const PosedImage& im : images) n.images.push_back({id++, im.name, im.camera, im.cam_from_world});
  return n;
}

Json PosedImagesToJson(const std::vector<PosedImage>& images) {
  return CameraNetworkToJson(PosedImagesToNetwork(images));
}

// ---- Water level from the water line --------------------------------------------------------------------

void WaterLevelOptions::Check() const {
  RM_CHECK_OPTION(std::isfinite(pixel_sigma_px) && pixel_sigma_px > 0, "pixel_sigma_px", pixel_sigma_px);
  RM_CHECK_OPTION(std::isfinite(min_triangulation_angle_deg) && min_triangulation_angle_deg >= 0 &&
                      min_triangulation_angle_deg < 90,
                  "min_triangulation_angle_deg", min_triangulation_angle_deg);
  RM_CHECK_OPTION(std::isfinite(max_ray_rms_m) && max_ray_rms_m > 0, "max_ray_rms_m", max_ray_rms_m);
  RM_CHECK_OPTION(std::isfinite(outlier_mad_factor) && outlier_mad_factor > 0, "outlier_mad_factor", outlier_mad_factor);
  RM_CHECK_OPTION(std::isfinite(min_robust_sigma_m) && min_robust_sigma_m > 0, "min_robust_sigma_m", min_robust_sigma_m);
  RM_CHECK_OPTION(std::isfinite(surface_sigma_m) && surface_sigma_m >= 0, "surface_sigma_m", surface_sigma_m);
  RM_CHECK_OPTION(std::isfinite(max_ray_distance_m) && max_ray_distance_m > 0, "max_ray_distance_m", max_ray_distance_m);
  RM_CHECK_OPTION(min_observations >= 1, "min_observations", min_observations);
}

WaterLevelReport EstimateWaterLevel(const std::vector<ImageObservation>& observations,
                                    const std::vector<PosedImage>& images, const Dem* dem, const MeshRayCaster* mesh,
                                    const WaterLevelOptions& options) {
  options.Check();
  WaterLevelReport rep;
  std::map<std::string, const PosedImage*> by_name;
  for (const PosedImage& im : images) by_name[BaseName(im.name)] = &im;

  // Group the observations by id; observations in images without a pose are skipped (or an error).
  struct Obs {
    const PosedImage* image;
    Eigen::Vector2d pixel;
  };
  std::map<std::string, std::vector<Obs>> by_id;
  std::set<std::string> missing;
  for (size_t k = 0; k < observations.size(); ++k) {
    const ImageObservation& o = observations[k];
    if (!o.pixel.allFinite()) ThrowInput("water-line observation {} (id '{}', image '{}') is not finite", k, o.id, o.image);
    auto it = by_name.find(BaseName(o.image));
    if (it == by_name.end()) {
      if (options.error_on_missing_pose)
        ThrowInput("water-line observation {} (id '{}'): image '{}' has no camera pose", k, o.id, o.image);
      missing.insert(o.image);
      continue;
    }
    by_id[o.id].push_back({it->second, o.pixel});
  }
  rep.images_without_pose.assign(missing.begin(), missing.end());
  for (const std::string& m : missing)
    rep.warnings.push_back(fmt::format("image '{}' has no camera pose: its water-line observations are skipped", m));

  auto ray_of = [](const Obs& o, const Eigen::Vector2d& px) { return PixelRayInWorld(o.image->camera, o.image->cam_from_world, px); };
  auto surface_hit = [&](const Ray& r, Eigen::Vector3d* p) -> bool {
    if (mesh) return mesh->Intersect(r, options.max_ray_distance_m, p);
    if (dem) return IntersectRayDem(*dem, r, options.max_ray_distance_m, p);
    return false;
  };
  const double sig = options.pixel_sigma_px;
  auto single_ray = [&](const std::string& id, const Obs& o) {
    WaterLinePoint w;
    w.id = id;
    w.images = {o.image->name};
    w.method = "surface";
    if (!dem && !mesh) {
      w.reject_reason = "seen in one image only and no dry-bank surface (DEM or mesh) given";
    } else if (!surface_hit(ray_of(o, o.pixel), &w.point_in_world)) {
      w.reject_reason = "ray misses the dry-bank surface";
    } else {
      double var = 0;  // random part; the surface's own uncertainty is added in the combination
      for (int axis = 0; axis < 2; ++axis) {
        Eigen::Vector3d a, b;
        Eigen::Vector2d d = Eigen::Vector2d::Zero();
        d[axis] = sig;
        const bool ha = surface_hit(ray_of(o, o.pixel + d), &a), hb = surface_hit(ray_of(o, o.pixel - d), &b);
        if (ha && hb) var += std::pow(0.5 * (a.z() - b.z()), 2);
        else if (ha) var += std::pow(a.z() - w.point_in_world.z(), 2);
        else if (hb) var += std::pow(b.z() - w.point_in_world.z(), 2);
      }
      w.sigma_z_m = std::sqrt(var);
      w.used = true;
    }
    rep.points.push_back(w);
  };

  for (const auto& [id, obs] : by_id) {
    std::set<std::string> distinct;
    for (const Obs& o : obs) distinct.insert(o.image->name);
    bool done = false;
    std::string why;
    if (distinct.size() >= 2) {
      std::vector<Ray> rays;
      for (const Obs& o : obs) rays.push_back(ray_of(o, o.pixel));
      double max_angle = 0;
      for (size_t a = 0; a < rays.size(); ++a)
        for (size_t b = a + 1; b < rays.size(); ++b) max_angle = std::max(max_angle, RayAngle(rays[a].direction, rays[b].direction));
      Eigen::Vector3d x;
      double rms = 0;
      if (max_angle < options.min_triangulation_angle_deg * kPi / 180.0) {
        why = fmt::format("rays meet at {:.2f} deg < {} deg", max_angle * 180 / kPi, options.min_triangulation_angle_deg);
      } else if (!TriangulateRays(rays, &x, &rms)) {
        why = "rays are parallel";
      } else if (rms > options.max_ray_rms_m) {
        why = fmt::format("rays miss each other by {:.3f} m RMS (> {} m): probably not the same point", rms,
                          options.max_ray_rms_m);
      } else {
        bool in_front = true;
        Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
        for (size_t k = 0; k < rays.size(); ++k) {
          const double range = (x - rays[k].origin).dot(rays[k].direction);
          if (!(range > 0)) in_front = false;
          const Camera& c = obs[k].image->camera;
          const double s_perp = sig * std::max(range, 1e-6) / (0.5 * (c.fx + c.fy));
          A += (Eigen::Matrix3d::Identity() - rays[k].direction * rays[k].direction.transpose()) / (s_perp * s_perp);
        }
        if (!in_front) {
          why = "the intersection lies behind a camera";
        } else {
          WaterLinePoint w;
          w.id = id;
          w.images.assign(distinct.begin(), distinct.end());
          w.method = "triangulated";
          w.point_in_world = x;
          w.ray_rms_m = rms;
          const Eigen::Matrix3d cov = A.inverse();
          w.sigma_z_m = std::sqrt(std::max(cov(2, 2), 0.0));
          w.used = std::isfinite(w.sigma_z_m);
          if (!w.used) w.reject_reason = "singular triangulation geometry";
          rep.points.push_back(w);
          done = true;
        }
      }
    }
    if (done) continue;
    if (!why.empty())
      rep.warnings.push_back(fmt::format("water-line id '{}': not triangulated ({}); using single rays", id, why));
    for (const Obs& o : obs) single_ray(id, o);
  }

  // Robust combination.
  std::vector<double> zs;
  for (const auto& w : rep.points)
    if (w.used) zs.push_back(w.point_in_world.z());
  if (static_cast<int>(zs.size()) < options.min_observations)
    ThrowProcessing("water level: only {} usable water-line points out of {} observations (need {}){}", zs.size(),
                    observations.size(), options.min_observations,
                    (!dem && !mesh) ? "; single-image observations need a dry-bank surface (--dem or --mesh)" : "");
  rep.median_m = Median(zs);
  rep.robust_sigma_m = 1.4826 * Mad(zs, rep.median_m);
  const double thr = options.outlier_mad_factor * std::max(rep.robust_sigma_m, options.min_robust_sigma_m);
  // Weights include the surface uncertainty of single rays; it is systematic (one surface for all rays),
  // so it is carried separately and does not average down.
  const double s2_surface = options.surface_sigma_m * options.surface_sigma_m;
  auto weight = [&](const WaterLinePoint& w) {
    return 1.0 / std::max(w.sigma_z_m * w.sigma_z_m + (w.method == "surface" ? s2_surface : 0.0), 1e-12);
  };
  double sw = 0, swz = 0, sw2 = 0, sw_single = 0, s_rand = 0;
  for (auto& w : rep.points) {
    if (!w.used) continue;
    const double dev = w.point_in_world.z() - rep.median_m;
    if (std::abs(dev) > thr) {
      w.used = false;
      w.reject_reason = fmt::format("outlier: {:+.3f} m from the median ({:.1f} robust sigmas)", dev,
                                    dev / std::max(rep.robust_sigma_m, options.min_robust_sigma_m));
      continue;
    }
    const double wt = weight(w);
    sw += wt;
    swz += wt * w.point_in_world.z();
    sw2 += wt * wt;
    s_rand += wt * wt * w.sigma_z_m * w.sigma_z_m;
    if (w.method == "surface") sw_single += wt;
  }
  for (const auto& w : rep.points) {
    if (w.used) {
      ++rep.used;
      (w.method == "triangulated" ? rep.triangulated : rep.single_ray)++;
    } else {
      ++rep.rejected;
    }
  }
  if (rep.used < options.min_observations)
    ThrowProcessing("water level: only {} water-line points left after rejecting {} outliers (need {})", rep.used,
                    rep.rejected, options.min_observations);
  rep.water_level_m = swz / sw;
  rep.n_effective = sw * sw / sw2;
  rep.u_geometry_m = std::sqrt(s_rand) / sw;  // random ray errors through the weighted mean
  double chi = 0;
  for (const auto& w : rep.points)
    if (w.used) chi += weight(w) * std::pow(w.point_in_world.z() - rep.water_level_m, 2);
  // Standard error of the weighted mean from the scatter (external error).
  rep.u_spread_m = rep.used > 1 ? std::sqrt(chi / (rep.used - 1) / sw) : 0.0;
  rep.u_surface_m = options.surface_sigma_m * sw_single / sw;
  rep.birge_ratio = rep.u_geometry_m > 0 ? rep.u_spread_m / rep.u_geometry_m : 0.0;
  const double u_random = std::max(rep.u_geometry_m, rep.u_spread_m);
  rep.uncertainty_m = std::sqrt(u_random * u_random + rep.u_surface_m * rep.u_surface_m);
  if (rep.rejected > 0)
    rep.warnings.push_back(fmt::format("{} of {} water-line points rejected (see points[].reject_reason)", rep.rejected,
                                       rep.points.size()));
  if (rep.birge_ratio > 3)
    rep.warnings.push_back(fmt::format("scatter of the water-line points is {:.1f} times what the ray geometry "
                                       "explains: check the marking (waves, wet banks, wrong ids)",
                                       rep.birge_ratio));
  return rep;
}

Json WaterLevelReportToJson(const WaterLevelReport& r) {
  Json j;
  j["water_level_m"] = r.water_level_m;
  j["standard_uncertainty_m"] = r.uncertainty_m;
  j["u_geometry_m"] = r.u_geometry_m;
  j["u_spread_m"] = r.u_spread_m;
  j["u_surface_m"] = r.u_surface_m;
  j["birge_ratio"] = r.birge_ratio;
  j["median_m"] = r.median_m;
  j["robust_sigma_m"] = r.robust_sigma_m;
  j["n_effective"] = r.n_effective;
  j["used"] = r.used;
  j["rejected"] = r.rejected;
  j["triangulated"] = r.triangulated;
  j["single_ray"] = r.single_ray;
  Json pts = Json::array();
  for (const auto& w : r.points)
    pts.push_back({{"id", w.id},
                   {"images", w.images},
                   {"method", w.method},
                   {"x", w.point_in_world.x()},
                   {"y", w.point_in_world.y()},
                   {"z", w.point_in_world.z()},
                   {"sigma_z_m", w.sigma_z_m},
                   {"ray_rms_m", w.ray_rms_m},
                   {"used", w.used},
                   {"reject_reason", w.reject_reason}});
  j["points"] = pts;
  j["images_without_pose"] = r.images_without_pose;
  j["warnings"] = r.warnings;
  return j;
}

// ---- From the cloud ---------------------------------------------------------------------------------------

void CloudLevelOptions::Check() const {
  RM_CHECK_OPTION(std::isfinite(cell_size_m) && cell_size_m > 0, "cell_size_m", cell_size_m);
  RM_CHECK_OPTION(!dry_classes.empty(), "dry_classes.size()", dry_classes.size());
  RM_CHECK_OPTION(!wet_classes.empty(), "wet_classes.size()", wet_classes.size());
  RM_CHECK_OPTION(min_boundary_cells >= 1, "min_boundary_cells", min_boundary_cells);
}

CloudLevelReport WaterLevelFromCloud(const PointCloud& cloud, const CloudLevelOptions& options) {
  options.Check();
  if (!cloud.HasClassification())
    ThrowInput("water level from the cloud: the cloud has no classification (needs dry and underwater classes)");
  cloud.CheckFinite("water level cloud");
  CloudLevelReport rep;
  auto is_in = [](const std::vector<uint8_t>& set, uint8_t c) { return std::find(set.begin(), set.end(), c) != set.end(); };
  std::vector<double> water_z;
  Eigen::Vector2d lo(std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()), hi = -lo;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const uint8_t c = cloud.classification[i];
    if (c == static_cast<uint8_t>(PointClass::kWater)) water_z.push_back(cloud.xyz[i].z());
    if (is_in(options.dry_classes, c) || is_in(options.wet_classes, c)) {
      lo = lo.cwiseMin(cloud.xyz[i].head<2>());
      hi = hi.cwiseMax(cloud.xyz[i].head<2>());
    }
  }
  rep.water_surface_points = water_z.size();
  if (!water_z.empty()) rep.water_surface_median_m = Median(water_z);
  if (!(hi.x() >= lo.x())) ThrowProcessing("water level from the cloud: no dry or underwater points");
  const double s = options.cell_size_m;
  const double fc = std::floor((hi.x() - lo.x()) / s) + 1, fr = std::floor((hi.y() - lo.y()) / s) + 1;
  if (fc * fr > double(1 << 27)) ThrowInput("water level from the cloud: cell_size_m = {} gives too many cells", s);
  const int W = static_cast<int>(fc), H = static_cast<int>(fr);
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> dry_min(static_cast<size_t>(W) * H, inf), wet_max(static_cast<size_t>(W) * H, -inf);
  for (size_t i = 0; i < cloud.size(); ++i) {
    const uint8_t c = cloud.classification[i];
    const bool dry = is_in(options.dry_classes, c), wet = is_in(options.wet_classes, c);
    if (!dry && !wet) continue;
    const int cx = std::min(W - 1, static_cast<int>((cloud.xyz[i].x() - lo.x()) / s));
    const int cy = std::min(H - 1, static_cast<int>((cloud.xyz[i].y() - lo.y()) / s));
    const size_t k = static_cast<size_t>(cy) * W + cx;
    if (dry) { ++rep.dry_points; dry_min[k] = std::min(dry_min[k], cloud.xyz[i].z()); }
    if (wet) { ++rep.wet_points; wet_max[k] = std::max(wet_max[k], cloud.xyz[i].z()); }
  }
  if (rep.dry_points == 0 || rep.wet_points == 0)
    ThrowProcessing("water level from the cloud: needs both dry ({}) and underwater ({}) points", rep.dry_points,
                    rep.wet_points);
  auto near = [&](const std::vector<double>& v, int cx, int cy, bool want_finite_low) {
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int x = cx + dx, y = cy + dy;
        if (x < 0 || y < 0 || x >= W || y >= H) continue;
        const double val = v[static_cast<size_t>(y) * W + x];
        if (want_finite_low ? val < inf : val > -inf) return true;
      }
    return false;
  };
  // Mixed cells (both classes in the cell: the water's edge runs through it) give the midpoint of their
  // lowest dry and highest wet point; without enough of them, 3x3 neighbourhoods are used.
  std::vector<double> samples, dry_s, wet_s;
  for (size_t k = 0; k < dry_min.size(); ++k)
    if (dry_min[k] < inf && wet_max[k] > -inf) {
      dry_s.push_back(dry_min[k]);
      wet_s.push_back(wet_max[k]);
      samples.push_back(0.5 * (dry_min[k] + wet_max[k]));
    }
  rep.mixed_cells = samples.size();
  if (static_cast<int>(samples.size()) < options.min_boundary_cells) {
    samples.clear();
    dry_s.clear();
    wet_s.clear();
    for (int cy = 0; cy < H; ++cy)
      for (int cx = 0; cx < W; ++cx) {
        const size_t k = static_cast<size_t>(cy) * W + cx;
        if (dry_min[k] < inf && near(wet_max, cx, cy, false)) dry_s.push_back(dry_min[k]);
        if (wet_max[k] > -inf && near(dry_min, cx, cy, true)) wet_s.push_back(wet_max[k]);
      }
    samples = dry_s;
    samples.insert(samples.end(), wet_s.begin(), wet_s.end());
    if (static_cast<int>(dry_s.size()) < options.min_boundary_cells ||
        static_cast<int>(wet_s.size()) < options.min_boundary_cells)
      ThrowProcessing("water level from the cloud: only {} dry and {} wet boundary cells (need {} each)", dry_s.size(),
                      wet_s.size(), options.min_boundary_cells);
  }
  rep.boundary_samples = samples.size();
  rep.water_level_m = Median(samples);
  rep.robust_sigma_m = 1.4826 * Mad(samples, rep.water_level_m);
  rep.uncertainty_m = rep.robust_sigma_m / std::sqrt(static_cast<double>(samples.size()));
  rep.lowest_dry_median_m = Median(dry_s);
  rep.highest_wet_median_m = Median(wet_s);
  return rep;
}

Json CloudLevelReportToJson(const CloudLevelReport& r) {
  Json j;
  j["water_level_m"] = r.water_level_m;
  j["robust_sigma_m"] = r.robust_sigma_m;
  j["standard_uncertainty_m"] = r.uncertainty_m;
  j["lowest_dry_median_m"] = r.lowest_dry_median_m;
  j["highest_wet_median_m"] = r.highest_wet_median_m;
  j["dry_points"] = r.dry_points;
  j["wet_points"] = r.wet_points;
  j["boundary_samples"] = r.boundary_samples;
  j["mixed_cells"] = r.mixed_cells;
  j["water_surface_points"] = r.water_surface_points;
  if (r.water_surface_points > 0) j["water_surface_median_m"] = r.water_surface_median_m;
  return j;
}

}  // namespace rivermetry
