#include "sfm/georef.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>

#include <Eigen/SVD>

#include "core/constants.h"
#include "core/error.h"
#include "core/geodesy.h"
#include "core/log.h"
#include "core/point_cloud.h"
#include "core/stats.h"
#include "sfm/exif.h"

namespace rivermetry {

void GeorefOptions::Check() const {
  RM_CHECK_OPTION(ransac_threshold_m > 0, "ransac_threshold_m", ransac_threshold_m);
  RM_CHECK_OPTION(gnss_ransac_threshold_m > 0, "gnss_ransac_threshold_m", gnss_ransac_threshold_m);
  RM_CHECK_OPTION(ransac_iterations >= 1, "ransac_iterations", ransac_iterations);
  RM_CHECK_OPTION(max_gcp_triangulation_rms_px > 0, "max_gcp_triangulation_rms_px", max_gcp_triangulation_rms_px);
  RM_CHECK_OPTION(min_gcp_ray_angle_deg >= 0 && min_gcp_ray_angle_deg < 90, "min_gcp_ray_angle_deg",
                  min_gcp_ray_angle_deg);
  RM_CHECK_OPTION(collinearity_ratio > 0 && collinearity_ratio < 1, "collinearity_ratio", collinearity_ratio);
  RM_CHECK_OPTION(std::isnan(water_level_m) || std::isfinite(water_level_m), "water_level_m", water_level_m);
  RM_CHECK_OPTION(underwater_margin_m >= 0 && underwater_margin_m < 5, "underwater_margin_m", underwater_margin_m);
  RM_CHECK_OPTION(min_waterline_points >= 1, "min_waterline_points", min_waterline_points);
  ba.Check();
}

namespace {


// Ratio of the second to the first singular value of the centred point set (0 for collinear points).
double PlanarityRatio(const std::vector<Eigen::Vector3d>& pts) {
  if (pts.size() < 3) return 0.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= double(pts.size());
  Eigen::MatrixXd A(pts.size(), 3);
  for (size_t i = 0; i < pts.size(); ++i) A.row(i) = (pts[i] - mean).transpose();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A);
  const Eigen::Vector3d s = svd.singularValues();
  return s[0] > 0 ? s[1] / s[0] : 0.0;
}

double Rms(const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / v.size());
}

Json Vec(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

}  // namespace

bool TriangulateInModel(const ColmapModel& model, const std::vector<std::pair<uint32_t, Eigen::Vector2d>>& obs,
                        Eigen::Vector3d* point, double* rms_px, double* max_angle_deg) {
  std::vector<Ray> rays;
  std::vector<std::pair<const ColmapImage*, Camera>> views;
  for (const auto& [id, px] : obs) {
    const auto it = model.images.find(id);
    if (it == model.images.end()) continue;
    const Camera cam = model.cameras.at(it->second.camera_id).ToCamera();
    rays.push_back(PixelRayInWorld(cam, it->second.CamFromWorld(), px));
    views.emplace_back(&it->second, cam);
  }
  if (rays.size() < 2) return false;
  double max_angle = 0;
  for (size_t i = 0; i < rays.size(); ++i)
    for (size_t j = i + 1; j < rays.size(); ++j)
      max_angle = std::max(max_angle, RayAngle(rays[i].direction, rays[j].direction));
  if (max_angle_deg) *max_angle_deg = max_angle * 180.0 / kPi;
  if (!TriangulateRays(rays, point)) return false;
  double s = 0;
  size_t k = 0;
  for (const auto& [id, px] : obs) {
    const auto it = model.images.find(id);
    if (it == model.images.end()) continue;
    const Eigen::Vector3d pc = it->second.CamFromWorld().Apply(*point);
    if (pc.z() <= 0) return false;  // behind a camera
    const Eigen::Vector2d uv = views[k].second.Project(pc);
    s += (uv - px).squaredNorm();
    ++k;
  }
  if (rms_px) *rms_px = std::sqrt(s / k);
  return true;
}

bool EstimateSim3dRansac(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                         double threshold, int iterations, Sim3d* out, std::vector<bool>* inliers_out) {
  const size_t n = src.size();
  if (n < 3 || dst.size() != n) return false;
  std::vector<std::array<size_t, 3>> triples;
  const double total = double(n) * (n - 1) * (n - 2) / 6.0;
  if (total <= iterations) {
    for (size_t a = 0; a < n; ++a)
      for (size_t b = a + 1; b < n; ++b)
        for (size_t c = b + 1; c < n; ++c) triples.push_back({a, b, c});
  } else {
    std::mt19937 rng(12345);
    std::uniform_int_distribution<size_t> d(0, n - 1);
    while (static_cast<int>(triples.size()) < iterations) {
      const size_t a = d(rng), b = d(rng), c = d(rng);
      if (a != b && b != c && a != c) triples.push_back({a, b, c});
    }
  }
  std::vector<bool> best;
  size_t best_count = 0;
  double best_err = 1e300;
  for (const auto& t : triples) {
    Sim3d s;
    if (!EstimateSim3d({src[t[0]], src[t[1]], src[t[2]]}, {dst[t[0]], dst[t[1]], dst[t[2]]}, &s)) continue;
    std::vector<bool> in(n);
    size_t count = 0;
    double err = 0;
    for (size_t i = 0; i < n; ++i) {
      const double e = (s.Apply(src[i]) - dst[i]).norm();
      in[i] = e < threshold;
      if (in[i]) {
        ++count;
        err += e;
      }
    }
    if (count > best_count || (count == best_count && err < best_err)) {
      best_count = count;
      best_err = err;
      best = in;
    }
  }
  if (best_count < 3) return false;
  // Refit on the inliers, then re-evaluate once.
  for (int round = 0; round < 2; ++round) {
    std::vector<Eigen::Vector3d> a, b;
    for (size_t i = 0; i < n; ++i)
      if (best[i]) {
        a.push_back(src[i]);
        b.push_back(dst[i]);
      }
    if (!EstimateSim3d(a, b, out)) return false;
    size_t count = 0;
    std::vector<bool> in(n);
    for (size_t i = 0; i < n; ++i) {
      in[i] = (out->Apply(src[i]) - dst[i]).norm() < threshold;
      count += in[i];
    }
    if (count < 3) break;
    best = in;
  }
  if (inliers_out) *inliers_out = best;
  return true;
}

namespace {

// Median Z (model frame) of the water-line points seen in two or more registered images, with their median
// absolute deviation; NaN when fewer than `min_points` triangulate within `max_rms_px`.
double WaterLevelFromWaterline(const ColmapModel& model, const std::vector<ImageObservation>& observations,
                               double max_rms_px, int min_points, size_t* used, double* mad) {
  std::map<std::string, std::vector<std::pair<uint32_t, Eigen::Vector2d>>> by_id;
  for (const auto& ob : observations) {
    const int64_t id = model.FindImage(ob.image);
    if (id >= 0) by_id[ob.id].emplace_back(uint32_t(id), ob.pixel);
  }
  std::vector<double> z;
  for (const auto& [id, obs] : by_id) {
    if (obs.size() < 2) continue;
    Eigen::Vector3d p;
    double rms = 0, angle = 0;
    if (TriangulateInModel(model, obs, &p, &rms, &angle) && rms <= max_rms_px && angle >= 1.0) z.push_back(p.z());
  }
  *used = z.size();
  if (z.size() < size_t(std::max(1, min_points))) return std::numeric_limits<double>::quiet_NaN();
  *mad = MedianAbsoluteDeviation(z);
  return Median(z);
}

}  // namespace

GeorefReport Georeference(ColmapModel* model, const std::vector<Gcp>& gcps,
                          const std::vector<ImageObservation>& observations, const std::vector<GnssPosition>& gnss,
                          const GeorefOptions& o, const std::string& gcp_file, const std::string& obs_file,
                          const std::vector<ImageObservation>& waterline) {
  o.Check();
  if (model->images.empty()) ThrowInput("georeferencing: the model has no registered image");
  if (gcps.empty() && gnss.empty())
    ThrowInput("georeferencing: neither GCPs nor GNSS camera positions were given; the model would stay "
               "unreferenced");
  GeorefReport rep;
  std::map<std::string, size_t> gcp_index;
  for (size_t i = 0; i < gcps.size(); ++i) {
    if (!gcp_index.emplace(gcps[i].id, i).second) ThrowInput("{}: duplicate GCP id '{}'", gcp_file, gcps[i].id);
    if (!gcps[i].point_in_world.allFinite()) ThrowInput("{}: GCP '{}' has non-finite coordinates", gcp_file, gcps[i].id);
  }
  if (!gcps.empty() && observations.empty())
    ThrowInput("georeferencing: {} has {} GCPs but {} has no observation", gcp_file, gcps.size(), obs_file);

  // ---- GCP observations per GCP, in registered images
  std::vector<std::vector<std::pair<uint32_t, Eigen::Vector2d>>> gcp_obs(gcps.size());
  std::set<std::string> unknown_images;
  for (const auto& ob : observations) {
    const auto it = gcp_index.find(ob.id);
    if (it == gcp_index.end())
      ThrowInput("{}: observation of id '{}' in image '{}' has no GCP with that id in {}", obs_file, ob.id, ob.image,
                 gcp_file);
    const int64_t image_id = model->FindImage(ob.image);
    if (image_id < 0) {
      unknown_images.insert(ob.image);
      continue;
    }
    const Camera cam = model->cameras.at(model->images.at(uint32_t(image_id)).camera_id).ToCamera();
    if (!cam.IsInImage(ob.pixel, 0.5))
      ThrowInput("{}: observation of '{}' in image '{}' at ({}, {}) is outside the {}x{} image", obs_file, ob.id,
                 ob.image, ob.pixel.x(), ob.pixel.y(), cam.width, cam.height);
    gcp_obs[it->second].emplace_back(uint32_t(image_id), ob.pixel);
  }
  if (!unknown_images.empty()) {
    std::string names;
    for (const auto& n : unknown_images) names += " " + n;
    LogWarning("georeferencing: {} observations refer to images that are not registered in the model:{}", obs_file,
               names);
  }

  std::vector<Eigen::Vector3d> tri_model(gcps.size());
  std::vector<size_t> control;         // indices of usable control GCPs
  std::vector<double> rms_excluded(gcps.size(), 0.0);  // > 0: excluded for the RMS of its rays alone
  rep.gcps.resize(gcps.size());
  for (size_t i = 0; i < gcps.size(); ++i) {
    GcpResult& r = rep.gcps[i];
    r.id = gcps[i].id;
    r.is_check = gcps[i].is_check;
    r.point_in_world = gcps[i].point_in_world;
    r.num_images = static_cast<int>(gcp_obs[i].size());
    if (r.num_images < 2) {
      r.excluded_reason = fmt::format("seen in {} registered image(s), needs at least 2", r.num_images);
    } else {
      double rms = 0, angle = 0;
      if (!TriangulateInModel(*model, gcp_obs[i], &tri_model[i], &rms, &angle)) {
        r.excluded_reason = "triangulation failed (parallel rays or point behind a camera)";
      } else if (angle < o.min_gcp_ray_angle_deg) {
        r.excluded_reason = fmt::format("ray intersection angle {:.2f} deg < {:.2f}", angle, o.min_gcp_ray_angle_deg);
      } else if (rms > o.max_gcp_triangulation_rms_px) {
        r.excluded_reason = fmt::format("triangulation reprojection RMS {:.2f} px > {:.2f} (wrong observation?)",
                                        rms, o.max_gcp_triangulation_rms_px);
        rms_excluded[i] = rms;
      }
    }
    if (!r.excluded_reason.empty()) {
      LogWarning("georeferencing: GCP '{}' {}: {}", r.id, r.is_check ? "(check point) not evaluated" : "excluded",
                 r.excluded_reason);
      continue;
    }
    if (!r.is_check) control.push_back(i);
  }

  // ---- GNSS positions of registered images
  std::vector<std::pair<uint32_t, const GnssPosition*>> gnss_reg;
  for (const auto& g : gnss) {
    const int64_t id = model->FindImage(g.image);
    if (id >= 0) gnss_reg.emplace_back(uint32_t(id), &g);
  }
  if (!gnss.empty() && gnss_reg.empty())
    ThrowInput("georeferencing: none of the {} GNSS positions belongs to a registered image", gnss.size());

  const bool use_gcps = !gcps.empty();
  // "; 'id': reason" for every control GCP left out, for the "too few control GCPs" errors.
  auto why_excluded = [&] {
    std::string why;
    for (const auto& r : rep.gcps)
      if (!r.is_check && !r.excluded_reason.empty()) why += fmt::format("; '{}': {}", r.id, r.excluded_reason);
    return why;
  };
  // Fewer than 3 control GCPs consistent in COLMAP's model, others excluded only for their rays' RMS there, and
  // GNSS positions at hand (a large block straight from COLMAP): the model is referenced by the camera
  // positions first, adjusted with them, and the GCPs are checked again in the adjusted model (below).
  size_t rms_only = 0;
  for (size_t i = 0; i < gcps.size(); ++i) rms_only += !gcps[i].is_check && rms_excluded[i] > 0;
  const bool defer_gcps = use_gcps && control.size() < 3 && control.size() + rms_only >= 3 && gnss_reg.size() >= 3 &&
                          o.bundle_adjust;
  const bool gcp_similarity = use_gcps && !defer_gcps;
  if (defer_gcps)
    LogWarning("georeferencing: only {} control GCP(s) are consistent in COLMAP's model ({} more excluded for their "
               "rays' RMS there): referencing by the {} GNSS camera positions first, then checking the GCPs again "
               "in the adjusted model", control.size(), rms_only, gnss_reg.size());
  std::vector<Eigen::Vector3d> src, dst;
  if (gcp_similarity) {
    if (control.size() < 3) {
      ThrowInput("georeferencing: only {} usable control GCP(s) in {} (at least 3 needed){}", control.size(),
                 gcp_file, why_excluded());
    }
    for (size_t i : control) {
      src.push_back(tri_model[i]);
      dst.push_back(gcps[i].point_in_world);
    }
    const double ratio = PlanarityRatio(dst);
    if (ratio < o.collinearity_ratio) {
      std::string ids;
      for (size_t i : control) ids += " " + gcps[i].id;
      ThrowInput("georeferencing: the usable control GCPs in {} are (nearly) collinear (spread ratio {:.2g} < {}):{}; "
                 "the rotation about their line is undetermined",
                 gcp_file, ratio, o.collinearity_ratio, ids);
    }
    rep.reference = gnss_reg.empty() ? "gcp" : "gcp+gnss";
  } else {
    if (gnss_reg.size() < 3)
      ThrowInput("georeferencing: only {} registered images have a GNSS position (at least 3 needed)", gnss_reg.size());
    for (const auto& [id, g] : gnss_reg) {
      src.push_back(CameraCenterInWorld(model->images.at(id).CamFromWorld()));
      dst.push_back(g->center_in_world);
    }
    const double ratio = PlanarityRatio(dst);
    if (ratio < o.collinearity_ratio)
      ThrowInput("georeferencing: the GNSS camera positions are (nearly) collinear (spread ratio {:.2g} < {}); "
                 "the rotation about the flight line is undetermined: add GCPs",
                 ratio, o.collinearity_ratio);
    rep.reference = "gnss";
  }

  // ---- robust similarity
  Sim3d world_from_model;
  std::vector<bool> inl;
  const double thr = gcp_similarity ? o.ransac_threshold_m : o.gnss_ransac_threshold_m;
  if (!EstimateSim3dRansac(src, dst, thr, o.ransac_iterations, &world_from_model, &inl))
    ThrowProcessing("georeferencing: no similarity fits 3 or more {} within {} m (model and reference disagree)",
                    gcp_similarity ? "GCPs" : "camera positions", thr);
  if (gcp_similarity) {
    std::vector<size_t> kept;
    for (size_t k = 0; k < control.size(); ++k) {
      if (inl[k]) {
        kept.push_back(control[k]);
      } else {
        GcpResult& r = rep.gcps[control[k]];
        r.excluded_reason = fmt::format("outlier of the similarity (residual {:.3f} m > {} m)",
                                        (world_from_model.Apply(src[k]) - dst[k]).norm(), thr);
        LogWarning("georeferencing: GCP '{}' excluded: {}", r.id, r.excluded_reason);
      }
    }
    control = kept;
    if (control.size() < 3) ThrowProcessing("georeferencing: fewer than 3 consistent control GCPs remain");
  }
  rep.world_from_model = world_from_model;

  // ---- local frame and adjustment
  LocalFrame frame = LocalFrame::AroundPoints(dst);
  rep.local_origin = frame.origin;
  Sim3d local_from_model = world_from_model;
  local_from_model.translation -= frame.origin;
  model->Transform(local_from_model);

  std::vector<BaGcp> ba_gcps;
  // Control GCP i into the adjustment, starting from its triangulation in the local frame.
  auto add_control = [&](size_t i, const Eigen::Vector3d& estimate_in_local) {
    BaGcp b;
    b.id = gcps[i].id;
    b.point_in_local = frame.ToLocal(gcps[i].point_in_world);
    b.sigma_xy_m = gcps[i].sigma_xy_m > 0 ? gcps[i].sigma_xy_m : 0.01;
    b.sigma_z_m = gcps[i].sigma_z_m > 0 ? gcps[i].sigma_z_m : 0.02;
    b.observations = gcp_obs[i];
    b.estimate_in_local = estimate_in_local;
    ba_gcps.push_back(b);
  };
  for (size_t i : control) {
    add_control(i, local_from_model.Apply(tri_model[i]));
    rep.gcps[i].used = true;
  }
  rep.control_points_used = control.size();
  std::vector<BaCameraPrior> priors;
  if (!gcp_similarity || o.use_gnss_priors)
    for (const auto& [id, g] : gnss_reg) {
      BaCameraPrior p;
      p.image_id = id;
      p.center_in_local = frame.ToLocal(g->center_in_world);
      p.sigma_xy_m = g->sigma_xy_m;
      p.sigma_z_m = g->sigma_z_m;
      priors.push_back(p);
    }
  // Residuals after the similarity alone.
  for (size_t i = 0; i < gcps.size(); ++i)
    if (rep.gcps[i].excluded_reason.empty() || rep.gcps[i].used)
      rep.gcps[i].residual_after_sim3_m = world_from_model.Apply(tri_model[i]) - gcps[i].point_in_world;
  if (o.bundle_adjust) {
    UnderwaterExclusion& uw = rep.underwater;
    uw.points_total = model->points3d.size();
    BundleAdjustOptions ba = o.ba;
    if (!o.exclude_underwater_tie_points) {
      uw.level_source = "disabled (exclude_underwater_tie_points: false)";
    } else if (std::isfinite(o.water_level_m)) {
      uw.level_source = "given";
      uw.water_level_m = o.water_level_m;
      ba.min_tie_point_z = o.water_level_m + o.underwater_margin_m - frame.origin.z();
    } else if (waterline.empty()) {
      uw.level_source = "not applied: no water level and no water-line observations given";
    }
    rep.ba = BundleAdjust(model, &ba_gcps, priors, ba);
    if (o.exclude_underwater_tie_points && !std::isfinite(o.water_level_m) && !waterline.empty()) {
      // The level from the first adjustment's cameras is good to a few centimetres: enough to sort the tie
      // points (the margin covers it); the water-level stage measures it properly on the final cameras.
      const double level_local = WaterLevelFromWaterline(*model, waterline, o.max_gcp_triangulation_rms_px,
                                                         o.min_waterline_points, &uw.waterline_points,
                                                         &uw.waterline_spread_m);
      if (std::isfinite(level_local)) {
        uw.level_source = "water-line observations";
        uw.water_level_m = level_local + frame.origin.z();
        ba.min_tie_point_z = level_local + o.underwater_margin_m;
        LogInfo("sfm: water level {:.3f} m from {} water-line points (MAD {:.3f} m): adjusting again without the "
                "tie points below {:.3f} m",
                uw.water_level_m, uw.waterline_points, uw.waterline_spread_m, uw.water_level_m + o.underwater_margin_m);
        rep.ba = BundleAdjust(model, &ba_gcps, priors, ba);
      } else {
        uw.level_source = fmt::format("not applied: {} water-line point(s) seen in two or more images, {} needed",
                                      uw.waterline_points, o.min_waterline_points);
        LogWarning("sfm: underwater tie points kept in the adjustment: {}", uw.level_source);
      }
    }
    // GCPs whose rays disagreed in COLMAP's model may agree in the adjusted one: on a block of 154 photos of
    // 12 MP, COLMAP's cameras put 17 of 20 GCPs' rays 5-12 px apart, the adjusted ones 0.4-1.1 px (clicks
    // with 0.3 px noise). Such a GCP is a good observation of a model that was not yet good
    // enough; it is taken in (control points: one more adjustment with them), and named in the report.
    bool more_control = false;
    for (size_t i = 0; i < gcps.size(); ++i) {
      if (!(rms_excluded[i] > 0)) continue;
      Eigen::Vector3d p;
      double rms = 0, angle = 0;
      if (!TriangulateInModel(*model, gcp_obs[i], &p, &rms, &angle) || rms > o.max_gcp_triangulation_rms_px ||
          angle < o.min_gcp_ray_angle_deg)
        continue;
      GcpResult& r = rep.gcps[i];
      // As the similarity's RANSAC does for the others: its surveyed coordinates must agree with the model.
      const double off_m = (p - frame.ToLocal(gcps[i].point_in_world)).norm();
      if (off_m > o.ransac_threshold_m) {
        r.excluded_reason += fmt::format("; after the adjustment its rays agree ({:.2f} px) but meet {:.3f} m from "
                                         "its surveyed coordinates (> {} m)", rms, off_m, o.ransac_threshold_m);
        continue;
      }
      LogInfo("georeferencing: GCP '{}' taken in after the adjustment: its rays' RMS is {:.2f} px there, {:.2f} px "
              "in COLMAP's model", r.id, rms, rms_excluded[i]);
      r.excluded_reason.clear();
      r.readmitted = true;
      r.rms_before_adjustment_px = rms_excluded[i];
      if (r.is_check) continue;
      add_control(i, p);
      r.used = true;
      ++rep.control_points_used;
      more_control = true;
    }
    if (defer_gcps && rep.control_points_used < 3) {
      ThrowInput("georeferencing: only {} usable control GCP(s) in {} after adjusting with the GNSS positions (at "
                 "least 3 needed){}", rep.control_points_used, gcp_file, why_excluded());
    }
    if (more_control) rep.ba = BundleAdjust(model, &ba_gcps, priors, ba);
    if (defer_gcps) rep.reference = "gcp+gnss";
    uw.points_excluded = rep.ba.num_points_excluded;
    if (std::isfinite(ba.min_tie_point_z)) uw.excluded_below_m = ba.min_tie_point_z + frame.origin.z();
    uw.applied = uw.points_excluded > 0 || std::isfinite(ba.min_tie_point_z);
    rep.adjusted = true;
  }

  // ---- evaluation: every GCP (control and check) triangulated from the final cameras
  std::vector<double> cxy, cz, kx, ky, kxy, kz;
  for (size_t i = 0; i < gcps.size(); ++i) {
    GcpResult& r = rep.gcps[i];
    if (!r.used && !(r.is_check && r.excluded_reason.empty())) continue;
    Eigen::Vector3d p;
    double rms = 0;
    if (!TriangulateInModel(*model, gcp_obs[i], &p, &rms, nullptr)) {
      r.excluded_reason = "triangulation failed after the adjustment";
      continue;
    }
    r.estimate_in_world = frame.ToWorld(p);
    r.residual_m = r.estimate_in_world - r.point_in_world;
    r.reprojection_rms_px = rms;
    if (r.is_check) {
      ++rep.check_points;
      kx.push_back(r.residual_m.x());
      ky.push_back(r.residual_m.y());
      kxy.push_back(r.residual_m.head<2>().norm());
      kz.push_back(r.residual_m.z());
    } else {
      cxy.push_back(r.residual_m.head<2>().norm());
      cz.push_back(r.residual_m.z());
    }
  }
  rep.control_rmse_xy_m = Rms(cxy);
  rep.control_rmse_z_m = Rms(cz);
  rep.check_rmse_x_m = Rms(kx);
  rep.check_rmse_y_m = Rms(ky);
  rep.check_rmse_xy_m = Rms(kxy);
  rep.check_rmse_z_m = Rms(kz);

  // ---- back to world coordinates
  Sim3d to_world;
  to_world.translation = frame.origin;
  model->Transform(to_world);

  std::vector<double> gxy, gz;
  for (size_t k = 0; k < gnss_reg.size(); ++k) {
    const auto& [id, g] = gnss_reg[k];
    CameraPositionResult c;
    c.image = g->image;
    c.gnss_in_world = g->center_in_world;
    c.estimate_in_world = CameraCenterInWorld(model->images.at(id).CamFromWorld());
    c.residual_m = c.estimate_in_world - c.gnss_in_world;
    c.inlier = gcp_similarity ? true : bool(inl[k]);
    gxy.push_back(c.residual_m.head<2>().norm());
    gz.push_back(c.residual_m.z());
    rep.cameras.push_back(c);
  }
  rep.camera_rmse_xy_m = Rms(gxy);
  rep.camera_rmse_z_m = Rms(gz);
  LogInfo("sfm: georeferenced by {}: {} control GCPs (RMSE xy {:.4f} z {:.4f} m), {} check points (RMSE xy {:.4f} "
          "z {:.4f} m), {} GNSS cameras (RMSE xy {:.3f} z {:.3f} m)",
          rep.reference, rep.control_points_used, rep.control_rmse_xy_m, rep.control_rmse_z_m, rep.check_points,
          rep.check_rmse_xy_m, rep.check_rmse_z_m, rep.cameras.size(), rep.camera_rmse_xy_m, rep.camera_rmse_z_m);
  return rep;
}

Json GeorefReport::ToJson() const {
  Json j;
  j["reference"] = reference;
  j["local_origin"] = Vec(local_origin);
  j["world_from_model"] = {{"scale", world_from_model.scale},
                           {"rotation_wxyz", {world_from_model.rotation.w(), world_from_model.rotation.x(),
                                              world_from_model.rotation.y(), world_from_model.rotation.z()}},
                           {"translation", Vec(world_from_model.translation)}};
  j["control_points_used"] = control_points_used;
  j["check_points"] = check_points;
  j["control_rmse_xy_m"] = control_rmse_xy_m;
  j["control_rmse_z_m"] = control_rmse_z_m;
  j["check_rmse_x_m"] = check_rmse_x_m;
  j["check_rmse_y_m"] = check_rmse_y_m;
  j["check_rmse_xy_m"] = check_rmse_xy_m;
  j["check_rmse_z_m"] = check_rmse_z_m;
  j["camera_rmse_xy_m"] = camera_rmse_xy_m;
  j["camera_rmse_z_m"] = camera_rmse_z_m;
  Json g = Json::array();
  for (const auto& r : gcps)
    g.push_back({{"id", r.id}, {"check", r.is_check}, {"used", r.used}, {"excluded_reason", r.excluded_reason},
                 {"images", r.num_images}, {"surveyed", Vec(r.point_in_world)}, {"estimate", Vec(r.estimate_in_world)},
                 {"residual_after_similarity_m", Vec(r.residual_after_sim3_m)}, {"residual_m", Vec(r.residual_m)},
                 {"reprojection_rms_px", r.reprojection_rms_px}, {"readmitted", r.readmitted},
                 {"rms_before_adjustment_px", r.rms_before_adjustment_px}});
  j["gcps"] = g;
  Json c = Json::array();
  for (const auto& r : cameras)
    c.push_back({{"image", r.image}, {"gnss", Vec(r.gnss_in_world)}, {"estimate", Vec(r.estimate_in_world)},
                 {"residual_m", Vec(r.residual_m)}, {"inlier", r.inlier}});
  j["cameras"] = c;
  j["bundle_adjustment"] = {{"run", adjusted},
                            {"iterations", ba.iterations},
                            {"initial_cost", ba.initial_cost},
                            {"final_cost", ba.final_cost},
                            {"termination", ba.termination},
                            {"tie_observations", ba.num_tie_observations},
                            {"gcp_observations", ba.num_gcp_observations},
                            {"camera_priors", ba.num_camera_priors},
                            {"tie_rms_px_before", ba.tie_rms_px_before},
                            {"tie_rms_px_after", ba.tie_rms_px_after},
                            {"seconds", ba.seconds}};
  j["underwater_tie_points"] = {{"applied", underwater.applied},
                                {"level_source", underwater.level_source},
                                {"water_level_m", underwater.water_level_m},
                                {"excluded_below_m", underwater.excluded_below_m},
                                {"waterline_points", underwater.waterline_points},
                                {"waterline_mad_m", underwater.waterline_spread_m},
                                {"points_excluded", underwater.points_excluded},
                                {"points_total", underwater.points_total}};
  return j;
}

std::string GeorefReport::Summary() const {
  std::string s = "rivermetry sfm - georeferencing report\n======================================\n\n";
  s += fmt::format("reference: {}\nlocal origin: {:.3f} {:.3f} {:.3f}\nsimilarity scale: {:.6f}\n", reference,
                   local_origin.x(), local_origin.y(), local_origin.z(), world_from_model.scale);
  if (adjusted)
    s += fmt::format("bundle adjustment: {} iterations, {}, tie-point RMS {:.3f} -> {:.3f} px ({} observations, {} "
                     "GCP observations, {} camera priors)\n",
                     ba.iterations, ba.termination, ba.tie_rms_px_before, ba.tie_rms_px_after, ba.num_tie_observations,
                     ba.num_gcp_observations, ba.num_camera_priors);
  if (adjusted) {
    if (underwater.applied)
      s += fmt::format("underwater tie points: {} of {} below {:.3f} m (water level {:.3f} m, {}) kept out of the "
                       "adjustment\n",
                       underwater.points_excluded, underwater.points_total, underwater.excluded_below_m,
                       underwater.water_level_m, underwater.level_source);
    else
      s += fmt::format("underwater tie points: {}\n", underwater.level_source);
  }
  if (!gcps.empty()) {
    s += "\nGround control (residual = model - surveyed, m)\n";
    s += fmt::format("{:<12} {:<7} {:>4} {:>9} {:>9} {:>9} {:>8}  {}\n", "id", "type", "imgs", "dX", "dY", "dZ",
                     "rms px", "note");
    for (const auto& r : gcps) {
      const bool evaluated = r.used || (r.is_check && r.excluded_reason.empty());
      s += fmt::format("{:<12} {:<7} {:>4} ", r.id, r.is_check ? "check" : "control", r.num_images);
      if (evaluated)
        s += fmt::format("{:>9.4f} {:>9.4f} {:>9.4f} {:>8.2f}  {}\n", r.residual_m.x(), r.residual_m.y(),
                         r.residual_m.z(), r.reprojection_rms_px,
                         r.readmitted ? fmt::format("taken in after the adjustment (RMS {:.2f} px in COLMAP's model)",
                                                    r.rms_before_adjustment_px)
                                      : "");
      else
        s += fmt::format("{:>9} {:>9} {:>9} {:>8}  {}\n", "-", "-", "-", "-", r.excluded_reason);
    }
    s += fmt::format("\ncontrol points used: {}   RMSE xy {:.4f} m   z {:.4f} m\n", control_points_used,
                     control_rmse_xy_m, control_rmse_z_m);
    s += fmt::format("check points: {}   RMSE x {:.4f}  y {:.4f}  xy {:.4f}  z {:.4f} m\n", check_points,
                     check_rmse_x_m, check_rmse_y_m, check_rmse_xy_m, check_rmse_z_m);
  }
  if (!cameras.empty()) {
    s += "\nCamera positions (residual = adjusted - GNSS, m)\n";
    for (const auto& c : cameras)
      s += fmt::format("{:<24} {:>9.3f} {:>9.3f} {:>9.3f}{}\n", c.image, c.residual_m.x(), c.residual_m.y(),
                       c.residual_m.z(), c.inlier ? "" : "  (outlier)");
    s += fmt::format("camera positions: {}   RMSE xy {:.3f} m   z {:.3f} m\n", cameras.size(), camera_rmse_xy_m,
                     camera_rmse_z_m);
  }
  return s;
}

std::vector<GnssPosition> GnssFromExif(const std::string& images_dir, const std::vector<std::string>& images,
                                       int utm_zone, int* zone_out, bool* northern_out) {
  std::vector<GnssPosition> out;
  int zone = utm_zone;
  bool northern = true;
  bool first = true;
  for (const auto& name : images) {
    const std::string path = images_dir + "/" + name;
    const auto gps = ReadExifGps(path);
    if (!gps) ThrowInput("sfm GNSS from EXIF: {} has no EXIF GPS position", path);
    UtmCoordinate u = GeographicToUtm(gps->position, first ? zone : zone);
    if (first) {
      zone = u.zone;
      northern = u.northern;
      first = false;
    } else if (u.northern != northern) {
      u = GeographicToUtm(gps->position, zone);
    }
    GnssPosition g;
    g.image = name;
    g.center_in_world = {u.easting_m, u.northing_m, u.height_m};
    if (!gps->has_altitude) g.sigma_z_m = 1e4;  // no altitude: effectively unconstrained in height
    out.push_back(g);
  }
  if (zone_out) *zone_out = zone;
  if (northern_out) *northern_out = northern;
  return out;
}

std::vector<GnssPosition> ReadGnssCsv(const std::string& path, int utm_zone) {
  const CsvTable t = CsvTable::Read(path);
  const int ci = t.Column("image");
  auto any = [&](std::initializer_list<const char*> names) {
    for (const char* n : names)
      if (t.HasColumn(n)) return true;
    return false;
  };
  auto col = [&](std::initializer_list<const char*> names) {
    for (const char* n : names)
      if (t.HasColumn(n)) return t.Column(n);
    return t.Column(*names.begin());  // throws naming the missing column
  };
  // Projected columns are preferred when both are present (rivermetry simulate writes both).
  const bool projected = any({"X", "E", "easting", "easting_m"});
  const bool geographic = !projected && any({"lat", "latitude", "latitude_deg"});
  if (!projected && !geographic)
    ThrowInput("{}: GNSS CSV needs columns image + X,Y,Z (or easting_m,northing_m,height_m) or lat,lon,alt", path);
  int c1, c2, c3;
  if (geographic) {
    c1 = col({"lat", "latitude", "latitude_deg"});
    c2 = col({"lon", "longitude", "longitude_deg"});
    c3 = col({"alt", "altitude", "height", "height_m"});
  } else {
    c1 = col({"X", "E", "easting", "easting_m"});
    c2 = col({"Y", "N", "northing", "northing_m"});
    c3 = col({"Z", "H", "height_utm_m", "height", "height_m"});
  }
  const int sxy = t.Find("sigma_xy") >= 0 ? t.Find("sigma_xy") : t.Find("sigma_xy_m");
  const int sz = t.Find("sigma_z") >= 0 ? t.Find("sigma_z") : t.Find("sigma_z_m");
  std::vector<GnssPosition> out;
  std::set<std::string> seen;
  int zone = utm_zone;
  for (size_t r = 0; r < t.rows(); ++r) {
    GnssPosition g;
    g.image = t.Cell(r, ci);
    if (!seen.insert(g.image).second) ThrowInput("{}:{}: duplicate image '{}'", path, t.LineOf(r), g.image);
    if (geographic) {
      Geographic geo{t.Number(r, c1), t.Number(r, c2), t.Number(r, c3)};
      const UtmCoordinate u = GeographicToUtm(geo, zone);
      zone = u.zone;
      g.center_in_world = {u.easting_m, u.northing_m, u.height_m};
    } else {
      g.center_in_world = {t.Number(r, c1), t.Number(r, c2), t.Number(r, c3)};
    }
    if (sxy >= 0) g.sigma_xy_m = t.Number(r, sxy);
    if (sz >= 0) g.sigma_z_m = t.Number(r, sz);
    if (!(g.sigma_xy_m > 0) || !(g.sigma_z_m > 0))
      ThrowInput("{}:{}: sigma_xy/sigma_z must be > 0", path, t.LineOf(r));
    out.push_back(g);
  }
  if (out.empty()) ThrowInput("{}: no GNSS position", path);
  return out;
}

}  // namespace rivermetry
