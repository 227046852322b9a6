#include "velocimetry/resection.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "core/constants.h"
#include "core/error.h"

namespace rivermetry {

void ResectionOptions::Check() const {
  RM_CHECK_OPTION(min_gcps >= 4, "resection.min_gcps", min_gcps);
  RM_CHECK_OPTION(min_spread_ratio >= 0 && min_spread_ratio < 1, "resection.min_spread_ratio", min_spread_ratio);
  RM_CHECK_OPTION(min_image_spread_px >= 0, "resection.min_image_spread_px", min_image_spread_px);
  RM_CHECK_OPTION(outlier_threshold_px > 0, "resection.outlier_threshold_px", outlier_threshold_px);
  RM_CHECK_OPTION(outlier_median_factor >= 1, "resection.outlier_median_factor", outlier_median_factor);
  RM_CHECK_OPTION(max_rms_px > 0, "resection.max_rms_px", max_rms_px);
  RM_CHECK_OPTION(huber_px > 0, "resection.huber_px", huber_px);
  RM_CHECK_OPTION(pixel_sigma_px > 0, "resection.pixel_sigma_px", pixel_sigma_px);
  planar.Check();
}

void PlanarPoseOptions::Check() const {
  RM_CHECK_OPTION(max_off_plane_m > 0, "resection.planar.max_off_plane_m", max_off_plane_m);
  RM_CHECK_OPTION(max_focal_rel_std > 0, "resection.planar.max_focal_rel_std", max_focal_rel_std);
  RM_CHECK_OPTION(max_homography_condition > 1, "resection.planar.max_homography_condition",
                  max_homography_condition);
  RM_CHECK_OPTION(min_gcps_for_k1 >= 4, "resection.planar.min_gcps_for_k1", min_gcps_for_k1);
  RM_CHECK_OPTION(distortion == "auto" || distortion == "k1" || distortion == "fixed", "resection.planar.distortion",
                  distortion);
}

namespace {

// Principal extents (standard deviations along the principal axes, descending) of a point set.
template <int D>
Eigen::Matrix<double, D, 1> PrincipalExtents(const std::vector<Eigen::Matrix<double, D, 1>>& pts) {
  Eigen::Matrix<double, D, 1> e;
  PrincipalAxes<D>(pts, &e);
  return e;
}

struct ReprojectionCost {
  ReprojectionCost(const Camera& c, const Eigen::Vector3d& x, const Eigen::Vector2d& obs) : cam(c), X(x), uv(obs) {}
  template <typename T>
  bool operator()(const T* aa, const T* center, T* residual) const {
    const T d[3] = {T(X.x()) - center[0], T(X.y()) - center[1], T(X.z()) - center[2]};
    T p[3];
    ceres::AngleAxisRotatePoint(aa, d, p);
    if (!(p[2] > T(1e-9))) return false;
    const T x = p[0] / p[2], y = p[1] / p[2];
    const T r2 = x * x + y * y;
    const T radial = T(1.0) + r2 * (T(cam.k1) + r2 * (T(cam.k2) + r2 * T(cam.k3)));
    const T xd = x * radial + T(2.0 * cam.p1) * x * y + T(cam.p2) * (r2 + T(2.0) * x * x);
    const T yd = y * radial + T(cam.p1) * (r2 + T(2.0) * y * y) + T(2.0 * cam.p2) * x * y;
    residual[0] = T(cam.fx) * xd + T(cam.skew) * yd + T(cam.cx) - T(uv.x());
    residual[1] = T(cam.fy) * yd + T(cam.cy) - T(uv.y());
    return true;
  }
  Camera cam;
  Eigen::Vector3d X;
  Eigen::Vector2d uv;
};

struct Solution {
  Eigen::Vector3d aa = Eigen::Vector3d::Zero();      // angle-axis of cam_from_world_local rotation
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // camera centre in the local frame
  double cost = std::numeric_limits<double>::infinity();
  std::string solver;
};

double Refine(const Camera& cam, const std::vector<Eigen::Vector3d>& X, const std::vector<Eigen::Vector2d>& uv,
              const std::vector<int>& use, double huber_px, Solution* s) {
  ceres::Problem problem;
  for (int i : use) {
    auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 3, 3>(new ReprojectionCost(cam, X[i], uv[i]));
    problem.AddResidualBlock(cost, new ceres::HuberLoss(huber_px), s->aa.data(), s->center.data());
  }
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::DENSE_QR;
  opt.max_num_iterations = 100;
  opt.function_tolerance = 1e-12;
  opt.gradient_tolerance = 1e-14;
  opt.parameter_tolerance = 1e-12;
  opt.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);
  if (!summary.IsSolutionUsable()) return std::numeric_limits<double>::infinity();
  return summary.final_cost;
}

std::vector<double> Residuals(const Camera& cam, const Solution& s, const std::vector<Eigen::Vector3d>& X,
                              const std::vector<Eigen::Vector2d>& uv) {
  std::vector<double> r(X.size());
  for (size_t i = 0; i < X.size(); ++i) {
    ReprojectionCost c(cam, X[i], uv[i]);
    double res[2];
    r[i] = c(s.aa.data(), s.center.data(), res) ? std::hypot(res[0], res[1]) : std::numeric_limits<double>::infinity();
  }
  return r;
}

Solution SolveBest(const Camera& cam, const std::vector<Eigen::Vector3d>& X, const std::vector<Eigen::Vector2d>& uv,
                   const std::vector<int>& use, double huber_px) {
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (int i : use) {
    obj.emplace_back(X[i].x(), X[i].y(), X[i].z());
    img.emplace_back(uv[i].x(), uv[i].y());
  }
  cv::Mat K;
  cv::eigen2cv(cam.K(), K);
  const std::vector<double> dist = cam.OpenCvDistortion();
  const std::pair<int, const char*> solvers[] = {{cv::SOLVEPNP_SQPNP, "sqpnp"},
                                                 {cv::SOLVEPNP_EPNP, "epnp"},
                                                 {cv::SOLVEPNP_IPPE, "ippe"},
                                                 {cv::SOLVEPNP_ITERATIVE, "iterative"}};
  Solution best;
  for (const auto& [flag, name] : solvers) {
    cv::Mat rvec, tvec;
    bool ok = false;
    try {
      ok = cv::solvePnP(obj, img, K, dist, rvec, tvec, false, flag);
    } catch (const cv::Exception&) {
      ok = false;  // e.g. IPPE on non-planar points
    }
    if (!ok || rvec.empty() || tvec.empty()) continue;
    Eigen::Vector3d r(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
    Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
    if (!r.allFinite() || !t.allFinite()) continue;
    Solution s;
    s.aa = r;
    Eigen::Matrix3d R;
    ceres::AngleAxisToRotationMatrix(r.data(), ceres::ColumnMajorAdapter3x3(R.data()));
    s.center = -R.transpose() * t;
    s.solver = name;
    s.cost = Refine(cam, X, uv, use, huber_px, &s);
    if (s.cost < best.cost) best = s;
  }
  return best;
}

}  // namespace

std::vector<double> ReprojectionResiduals(const Camera& camera, const Rigid3d& cam_from_world,
                                          const std::vector<GcpPixel>& gcps) {
  std::vector<double> r;
  for (const auto& g : gcps) {
    const Eigen::Vector2d p = camera.Project(cam_from_world.Apply(g.point_in_world));
    r.push_back(p.allFinite() ? (p - g.pixel).norm() : std::numeric_limits<double>::quiet_NaN());
  }
  return r;
}

Json ToJson(const ResectionReport& r) {
  Json j;
  const Eigen::Quaterniond& q = r.cam_from_world.rotation;
  j["cam_from_world"] = {{"qvec_wxyz", {q.w(), q.x(), q.y(), q.z()}},
                         {"tvec", {r.cam_from_world.translation.x(), r.cam_from_world.translation.y(),
                                   r.cam_from_world.translation.z()}}};
  j["center_in_world"] = {r.center_in_world.x(), r.center_in_world.y(), r.center_in_world.z()};
  j["center_std_m"] = {r.center_std_m.x(), r.center_std_m.y(), r.center_std_m.z()};
  j["rotation_std_deg"] = {r.rotation_std_deg.x(), r.rotation_std_deg.y(), r.rotation_std_deg.z()};
  j["sigma0_px"] = r.sigma0_px;
  j["rms_reprojection_px"] = r.rms_px;
  j["max_reprojection_px"] = r.max_px;
  j["gcps"] = r.num_gcps;
  j["inliers"] = r.num_inliers;
  j["redundancy"] = r.redundancy;
  j["start_solver"] = r.start_solver;
  j["spread_ratio"] = r.spread_ratio;
  j["relief_ratio"] = r.relief_ratio;
  Json per = Json::array();
  for (size_t i = 0; i < r.ids.size(); ++i)
    per.push_back({{"id", r.ids[i]}, {"residual_px", r.residual_px[i]}, {"inlier", bool(r.inlier[i])}});
  j["residuals"] = per;
  return j;
}

ResectionReport ResectCamera(const Camera& camera, const std::vector<GcpPixel>& gcps, const ResectionOptions& options) {
  options.Check();
  camera.Check();
  ResectionReport rep;
  rep.num_gcps = int(gcps.size());
  if (rep.num_gcps < options.min_gcps)
    ThrowInput("resection: {} GCPs given, at least {} are needed (4 is the least that can be checked)", rep.num_gcps,
               options.min_gcps);
  std::vector<Eigen::Vector3d> world;
  std::vector<Eigen::Vector2d> pix;
  for (const auto& g : gcps) {
    if (!g.point_in_world.allFinite() || !g.pixel.allFinite())
      ThrowInput("resection: GCP '{}' has a non-finite coordinate", g.id);
    world.push_back(g.point_in_world);
    pix.push_back(g.pixel);
    rep.ids.push_back(g.id);
  }
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (const auto& w : world) origin += w;
  origin /= double(world.size());
  std::vector<Eigen::Vector3d> local;
  for (const auto& w : world) local.push_back(w - origin);

  const Eigen::Vector3d ext = PrincipalExtents<3>(local);
  rep.spread_ratio = ext(0) > 0 ? ext(1) / ext(0) : 0.0;
  rep.relief_ratio = ext(0) > 0 ? ext(2) / ext(0) : 0.0;
  if (!(ext(0) > 1e-6) || rep.spread_ratio < options.min_spread_ratio)
    ThrowInput("resection: the {} GCPs are (nearly) collinear in the world (spread ratio {:.4f} < {}); "
               "add GCPs off the line",
               rep.num_gcps, rep.spread_ratio, options.min_spread_ratio);
  const Eigen::Vector2d iext = PrincipalExtents<2>(pix);
  if (iext(1) < options.min_image_spread_px)
    ThrowInput("resection: the GCPs' pixels are (nearly) collinear in the image (minor extent {:.1f} px < {} px)",
               iext(1), options.min_image_spread_px);

  std::vector<int> use(world.size());
  for (size_t i = 0; i < use.size(); ++i) use[i] = int(i);
  Solution sol;
  std::vector<double> res;
  while (true) {
    sol = SolveBest(camera, local, pix, use, options.huber_px);
    if (!std::isfinite(sol.cost)) ThrowProcessing("resection: no PnP solver found a pose for the {} GCPs", use.size());
    res = Residuals(camera, sol, local, pix);
    if (!options.reject_outliers || int(use.size()) - 1 < options.min_gcps) break;
    int worst = -1;
    for (int i : use)
      if (worst < 0 || res[i] > res[worst]) worst = i;
    std::vector<double> in_res;
    for (int i : use) in_res.push_back(res[i]);
    std::nth_element(in_res.begin(), in_res.begin() + in_res.size() / 2, in_res.end());
    const double median = in_res[in_res.size() / 2];
    if (res[worst] <= options.outlier_threshold_px || res[worst] <= options.outlier_median_factor * median) break;
    use.erase(std::find(use.begin(), use.end(), worst));
  }
  rep.inlier.assign(world.size(), false);
  for (int i : use) rep.inlier[i] = true;
  rep.residual_px = res;
  rep.num_inliers = int(use.size());
  rep.redundancy = 2 * rep.num_inliers - 6;
  double ss = 0;
  rep.max_px = 0;
  for (int i : use) {
    ss += res[i] * res[i];
    rep.max_px = std::max(rep.max_px, res[i]);
  }
  rep.rms_px = std::sqrt(ss / rep.num_inliers);
  rep.start_solver = sol.solver;
  if (!(rep.rms_px <= options.max_rms_px)) {
    std::string list;
    for (size_t i = 0; i < res.size(); ++i) list += fmt::format("{}{}={:.1f}", i ? " " : "", rep.ids[i], res[i]);
    ThrowProcessing("resection: RMS reprojection error {:.2f} px exceeds resection.max_rms_px = {} (residuals px: {})",
                    rep.rms_px, options.max_rms_px, list);
  }

  // Covariance without the robust loss, on the inliers.
  ceres::Problem problem;
  for (int i : use)
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 3, 3>(new ReprojectionCost(camera, local[i], pix[i])),
        nullptr, sol.aa.data(), sol.center.data());
  ceres::Covariance::Options copt;
  copt.algorithm_type = ceres::DENSE_SVD;
  ceres::Covariance cov(copt);
  std::vector<std::pair<const double*, const double*>> blocks = {
      {sol.aa.data(), sol.aa.data()}, {sol.center.data(), sol.center.data()}};
  if (!cov.Compute(blocks, &problem))
    ThrowProcessing("resection: the pose is not identifiable from the {} inlier GCPs (rank-deficient covariance)",
                    rep.num_inliers);
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> c_rot, c_center;
  cov.GetCovarianceBlock(sol.aa.data(), sol.aa.data(), c_rot.data());
  cov.GetCovarianceBlock(sol.center.data(), sol.center.data(), c_center.data());
  const double sigma0_sq = rep.redundancy >= 2 ? ss / rep.redundancy : options.pixel_sigma_px * options.pixel_sigma_px;
  rep.sigma0_px = std::sqrt(sigma0_sq);
  for (int k = 0; k < 3; ++k) {
    rep.center_std_m(k) = std::sqrt(std::max(0.0, c_center(k, k) * sigma0_sq));
    rep.rotation_std_deg(k) = std::sqrt(std::max(0.0, c_rot(k, k) * sigma0_sq)) * 180.0 / kPi;
  }

  Eigen::Matrix3d R;
  ceres::AngleAxisToRotationMatrix(sol.aa.data(), ceres::ColumnMajorAdapter3x3(R.data()));
  rep.center_in_world = sol.center + origin;
  rep.cam_from_world = Rigid3d::FromMatrix(R, -R * rep.center_in_world);
  return rep;
}

}  // namespace rivermetry
