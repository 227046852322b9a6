#include "sfm/bundle_adjust.h"

#include <cmath>
#include <set>

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "core/error.h"
#include "core/geometry.h"
#include "core/log.h"

namespace rivermetry {

void BundleAdjustOptions::Check() const {
  RM_CHECK_OPTION(tie_sigma_px > 0, "tie_sigma_px", tie_sigma_px);
  RM_CHECK_OPTION(gcp_sigma_px > 0, "gcp_sigma_px", gcp_sigma_px);
  RM_CHECK_OPTION(huber_px > 0, "huber_px", huber_px);
  RM_CHECK_OPTION(max_iterations >= 1, "max_iterations", max_iterations);
  RM_CHECK_OPTION(num_threads >= 1, "num_threads", num_threads);
  RM_CHECK_OPTION(max_tie_error_px > 0, "max_tie_error_px", max_tie_error_px);
  RM_CHECK_OPTION(!std::isnan(min_tie_point_z), "min_tie_point_z", min_tie_point_z);
}

namespace {

// Intrinsics block: fx, fy, cx, cy, k1, k2, p1, p2 (rivermetry convention); k3 is a constant.
constexpr int kNumIntrinsics = 8;

template <typename T>
void ProjectBrown(const T* intr, double k3, const T* q_wxyz, const T* t, const T* X, T* uv) {
  T p[3];
  ceres::QuaternionRotatePoint(q_wxyz, X, p);
  p[0] += t[0];
  p[1] += t[1];
  p[2] += t[2];
  const T x = p[0] / p[2], y = p[1] / p[2];
  const T r2 = x * x + y * y;
  const T radial = T(1) + intr[4] * r2 + intr[5] * r2 * r2 + T(k3) * r2 * r2 * r2;
  const T xd = x * radial + T(2) * intr[6] * x * y + intr[7] * (r2 + T(2) * x * x);
  const T yd = y * radial + intr[6] * (r2 + T(2) * y * y) + T(2) * intr[7] * x * y;
  uv[0] = intr[0] * xd + intr[2];
  uv[1] = intr[1] * yd + intr[3];
}

struct ReprojectionCost {
  ReprojectionCost(const Eigen::Vector2d& px, double sigma, double k3) : px_(px), w_(1.0 / sigma), k3_(k3) {}
  template <typename T>
  bool operator()(const T* intr, const T* q, const T* t, const T* X, T* r) const {
    T uv[2];
    ProjectBrown(intr, k3_, q, t, X, uv);
    r[0] = (uv[0] - T(px_.x())) * T(w_);
    r[1] = (uv[1] - T(px_.y())) * T(w_);
    return true;
  }
  Eigen::Vector2d px_;
  double w_, k3_;
};

struct PointPriorCost {
  PointPriorCost(const Eigen::Vector3d& x, double sxy, double sz) : x_(x), wxy_(1.0 / sxy), wz_(1.0 / sz) {}
  template <typename T>
  bool operator()(const T* X, T* r) const {
    r[0] = (X[0] - T(x_.x())) * T(wxy_);
    r[1] = (X[1] - T(x_.y())) * T(wxy_);
    r[2] = (X[2] - T(x_.z())) * T(wz_);
    return true;
  }
  Eigen::Vector3d x_;
  double wxy_, wz_;
};

// Camera centre C = -R^T t.
struct CenterPriorCost {
  CenterPriorCost(const Eigen::Vector3d& c, double sxy, double sz) : c_(c), wxy_(1.0 / sxy), wz_(1.0 / sz) {}
  template <typename T>
  bool operator()(const T* q, const T* t, T* r) const {
    const T qi[4] = {q[0], -q[1], -q[2], -q[3]};
    T c[3];
    ceres::QuaternionRotatePoint(qi, t, c);
    r[0] = (-c[0] - T(c_.x())) * T(wxy_);
    r[1] = (-c[1] - T(c_.y())) * T(wxy_);
    r[2] = (-c[2] - T(c_.z())) * T(wz_);
    return true;
  }
  Eigen::Vector3d c_;
  double wxy_, wz_;
};

struct PoseBlock {
  double q[4];  // w, x, y, z
  double t[3];
};

}  // namespace

double TieReprojectionRms(const ColmapModel& model, double min_z) {
  std::map<uint32_t, Camera> cams;
  for (const auto& [id, c] : model.cameras) cams[id] = c.ToCamera();
  double sum = 0;
  size_t n = 0;
  for (const auto& [pid, p] : model.points3d) {
    if (p.xyz.z() < min_z) continue;
    for (const auto& te : p.track) {
      const ColmapImage& im = model.images.at(te.image_id);
      const Eigen::Vector2d uv = cams.at(im.camera_id).Project(im.CamFromWorld().Apply(p.xyz));
      const Eigen::Vector2d obs = KeypointToPixel(im.points2d[te.point2d_idx].xy);
      if (!uv.allFinite()) continue;
      sum += (uv - obs).squaredNorm();
      ++n;
    }
  }
  return n ? std::sqrt(sum / n) : 0.0;
}

BundleAdjustReport BundleAdjust(ColmapModel* model, std::vector<BaGcp>* gcps,
                                const std::vector<BaCameraPrior>& priors, const BundleAdjustOptions& o) {
  o.Check();
  BundleAdjustReport rep;
  Timer timer;
  rep.tie_rms_px_before = TieReprojectionRms(*model, o.min_tie_point_z);

  std::map<uint32_t, std::array<double, kNumIntrinsics>> intr;
  std::map<uint32_t, double> k3;
  for (const auto& [id, c] : model->cameras) {
    const Camera cam = c.ToCamera();
    if (cam.skew != 0) ThrowInput("bundle adjustment: camera {} has skew, which is not supported", id);
    intr[id] = {cam.fx, cam.fy, cam.cx, cam.cy, cam.k1, cam.k2, cam.p1, cam.p2};
    k3[id] = cam.k3;
  }
  std::map<uint32_t, PoseBlock> poses;
  for (const auto& [id, im] : model->images) {
    PoseBlock b;
    const Eigen::Quaterniond q = im.rotation.normalized();
    b.q[0] = q.w(); b.q[1] = q.x(); b.q[2] = q.y(); b.q[3] = q.z();
    for (int k = 0; k < 3; ++k) b.t[k] = im.translation[k];
    poses[id] = b;
  }
  std::map<uint64_t, Eigen::Vector3d> points;
  for (const auto& [id, p] : model->points3d) points[id] = p.xyz;

  ceres::Problem problem;
  ceres::LossFunction* huber = new ceres::HuberLoss(o.huber_px);
  std::vector<uint64_t> excluded;
  for (auto& [pid, p] : model->points3d) {
    if (p.xyz.z() < o.min_tie_point_z) {
      excluded.push_back(pid);
      continue;
    }
    for (const auto& te : p.track) {
      const ColmapImage& im = model->images.at(te.image_id);
      const Eigen::Vector2d px = KeypointToPixel(im.points2d[te.point2d_idx].xy);
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, kNumIntrinsics, 4, 3, 3>(
          new ReprojectionCost(px, o.tie_sigma_px, k3[im.camera_id]));
      PoseBlock& b = poses[te.image_id];
      problem.AddResidualBlock(cost, huber, intr[im.camera_id].data(), b.q, b.t, points[pid].data());
      ++rep.num_tie_observations;
    }
  }
  std::vector<Eigen::Vector3d> gcp_est(gcps ? gcps->size() : 0);
  if (gcps) {
    for (size_t g = 0; g < gcps->size(); ++g) {
      BaGcp& gcp = (*gcps)[g];
      if (!gcp.use_prior) continue;  // check points stay out of the adjustment
      gcp_est[g] = gcp.estimate_in_local;
      for (const auto& [image_id, px] : gcp.observations) {
        auto it = model->images.find(image_id);
        if (it == model->images.end()) continue;
        auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, kNumIntrinsics, 4, 3, 3>(
            new ReprojectionCost(px, o.gcp_sigma_px, k3[it->second.camera_id]));
        PoseBlock& b = poses[image_id];
        problem.AddResidualBlock(cost, nullptr, intr[it->second.camera_id].data(), b.q, b.t, gcp_est[g].data());
        ++rep.num_gcp_observations;
      }
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PointPriorCost, 3, 3>(
                                   new PointPriorCost(gcp.point_in_local, gcp.sigma_xy_m, gcp.sigma_z_m)),
                               nullptr, gcp_est[g].data());
    }
  }
  for (const auto& pr : priors) {
    auto it = poses.find(pr.image_id);
    if (it == poses.end()) continue;
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<CenterPriorCost, 3, 4, 3>(
                                 new CenterPriorCost(pr.center_in_local, pr.sigma_xy_m, pr.sigma_z_m)),
                             nullptr, it->second.q, it->second.t);
    ++rep.num_camera_priors;
  }
  for (auto& [id, b] : poses)
    if (problem.HasParameterBlock(b.q)) problem.SetManifold(b.q, new ceres::QuaternionManifold());
  for (auto& [id, v] : intr) {
    if (!problem.HasParameterBlock(v.data())) continue;
    if (!o.refine_intrinsics) {
      problem.SetParameterBlockConstant(v.data());
    } else if (!o.refine_principal_point) {
      problem.SetManifold(v.data(), new ceres::SubsetManifold(kNumIntrinsics, {2, 3}));
    }
  }
  if (rep.num_gcp_observations == 0 && rep.num_camera_priors == 0)
    ThrowInput("bundle adjustment: no GCP observation and no camera prior: the datum is undefined");

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_SCHUR;
  so.max_num_iterations = o.max_iterations;
  so.num_threads = o.num_threads;
  so.minimizer_progress_to_stdout = false;
  so.logging_type = ceres::SILENT;
  so.function_tolerance = 1e-8;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  rep.iterations = static_cast<int>(summary.iterations.size());
  rep.initial_cost = summary.initial_cost;
  rep.final_cost = summary.final_cost;
  rep.termination = ceres::TerminationTypeToString(summary.termination_type);
  rep.usable = summary.IsSolutionUsable() && std::isfinite(summary.final_cost);
  if (!rep.usable)
    ThrowProcessing("bundle adjustment failed: {} ({})", rep.termination, summary.message);

  for (auto& [id, im] : model->images) {
    const PoseBlock& b = poses[id];
    im.rotation = Eigen::Quaterniond(b.q[0], b.q[1], b.q[2], b.q[3]).normalized();
    im.translation = {b.t[0], b.t[1], b.t[2]};
  }
  for (auto& [id, p] : model->points3d) p.xyz = points[id];
  // Excluded points follow the adjusted cameras: linear re-triangulation of their tracks.
  rep.num_points_excluded = excluded.size();
  bool removed = false;
  for (uint64_t pid : excluded) {
    ColmapPoint3D& p = model->points3d.at(pid);
    std::vector<Ray> rays;
    for (const auto& te : p.track) {
      const ColmapImage& im = model->images.at(te.image_id);
      rays.push_back(PixelRayInWorld(model->cameras.at(im.camera_id).ToCamera(), im.CamFromWorld(),
                                     KeypointToPixel(im.points2d[te.point2d_idx].xy)));
    }
    Eigen::Vector3d x;
    if (rays.size() >= 2 && TriangulateRays(rays, &x) && x.allFinite()) {
      p.xyz = x;
      ++rep.num_points_retriangulated;
    } else {
      model->points3d.erase(pid);
      removed = true;
    }
  }
  if (removed) model->RelinkObservations();
  if (!excluded.empty())
    LogInfo("sfm: {} tie points below Z {:.3f} (model frame) kept out of the adjustment, {} re-triangulated",
            excluded.size(), o.min_tie_point_z, rep.num_points_retriangulated);
  if (o.refine_intrinsics) {
    for (auto& [id, c] : model->cameras) {
      Camera cam = c.ToCamera();
      const auto& v = intr[id];
      cam.fx = v[0]; cam.fy = v[1]; cam.cx = v[2]; cam.cy = v[3];
      cam.k1 = v[4]; cam.k2 = v[5]; cam.p1 = v[6]; cam.p2 = v[7];
      std::string forced = c.model;
      if (forced == "SIMPLE_RADIAL" || forced == "RADIAL" || forced == "SIMPLE_PINHOLE" || forced == "PINHOLE")
        forced = "OPENCV";  // refined fx != fy or tangential terms need the full model
      c = ColmapCamera::FromCamera(cam, id, forced);
    }
  }
  // Per-point mean reprojection errors and GCP results.
  std::map<uint32_t, Camera> cams;
  for (const auto& [id, c] : model->cameras) cams[id] = c.ToCamera();
  double sum = 0;
  size_t n = 0;
  const std::set<uint64_t> excluded_set(excluded.begin(), excluded.end());
  for (auto& [pid, p] : model->points3d) {
    double ps = 0;
    const bool adjusted = !excluded_set.count(pid);
    for (const auto& te : p.track) {
      const ColmapImage& im = model->images.at(te.image_id);
      const Eigen::Vector2d uv = cams.at(im.camera_id).Project(im.CamFromWorld().Apply(p.xyz));
      const double e = (uv - KeypointToPixel(im.points2d[te.point2d_idx].xy)).norm();
      if (!std::isfinite(e)) continue;
      ps += e;
      if (!adjusted) continue;  // the RMS and the count describe the adjusted tie points
      sum += e * e;
      ++n;
      if (e > o.max_tie_error_px) ++rep.tie_observations_above_max;
    }
    if (!p.track.empty()) p.error = ps / p.track.size();
  }
  rep.tie_rms_px_after = n ? std::sqrt(sum / n) : 0.0;
  if (gcps) {
    for (size_t g = 0; g < gcps->size(); ++g) {
      BaGcp& gcp = (*gcps)[g];
      if (!gcp.use_prior) continue;
      gcp.estimate_in_local = gcp_est[g];
      double s = 0;
      int m = 0;
      for (const auto& [image_id, px] : gcp.observations) {
        auto it = model->images.find(image_id);
        if (it == model->images.end()) continue;
        const Eigen::Vector2d uv = cams.at(it->second.camera_id).Project(it->second.CamFromWorld().Apply(gcp_est[g]));
        s += (uv - px).squaredNorm();
        ++m;
      }
      gcp.reprojection_rms_px = m ? std::sqrt(s / m) : 0.0;
    }
  }
  rep.seconds = timer.Seconds();
  LogInfo("sfm: bundle adjustment {} iterations, cost {:.4g} -> {:.4g}, tie RMS {:.3f} -> {:.3f} px, {:.1f} s",
          rep.iterations, rep.initial_cost, rep.final_cost, rep.tie_rms_px_before, rep.tie_rms_px_after, rep.seconds);
  return rep;
}

}  // namespace rivermetry
