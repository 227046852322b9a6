#include "velocimetry/planar_pose.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Dense>
#include <opencv2/calib3d.hpp>

#include "core/constants.h"
#include "core/error.h"
#include "core/log.h"

namespace rivermetry {

PlanarCameraPrior PlanarCameraPrior::ImageSizeOnly(int width, int height) {
  PlanarCameraPrior p;
  p.width = width;
  p.height = height;
  p.source = fmt::format("image size only ({}x{}): square pixels, principal point at the centre, no distortion",
                         width, height);
  return p;
}

PlanarCameraPrior PlanarCameraPrior::FromCamera(const Camera& camera, std::string source) {
  PlanarCameraPrior p;
  p.width = camera.width;
  p.height = camera.height;
  p.from_file = true;
  p.camera = camera;
  p.source = std::move(source);
  return p;
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The lens as far as it is fixed: everything but the focal (and k1 when estimated).
struct Lens {
  double cx = 0, cy = 0, aspect = 1, skew_ratio = 0;  // fy = aspect f, skew = skew_ratio f
  double k2 = 0, k3 = 0, p1 = 0, p2 = 0;
};

struct PlanarCost {
  PlanarCost(const Lens& l, const Eigen::Vector3d& x, const Eigen::Vector2d& obs) : lens(l), X(x), uv(obs) {}
  template <typename T>
  bool operator()(const T* f, const T* k1, const T* aa, const T* center, T* residual) const {
    const T d[3] = {T(X.x()) - center[0], T(X.y()) - center[1], T(X.z()) - center[2]};
    T p[3];
    ceres::AngleAxisRotatePoint(aa, d, p);
    if (!(p[2] > T(1e-9))) return false;
    const T x = p[0] / p[2], y = p[1] / p[2];
    const T r2 = x * x + y * y;
    const T radial = T(1.0) + r2 * (k1[0] + r2 * (T(lens.k2) + r2 * T(lens.k3)));
    const T xd = x * radial + T(2.0 * lens.p1) * x * y + T(lens.p2) * (r2 + T(2.0) * x * x);
    const T yd = y * radial + T(lens.p1) * (r2 + T(2.0) * y * y) + T(2.0 * lens.p2) * x * y;
    residual[0] = f[0] * (xd + T(lens.skew_ratio) * yd) + T(lens.cx) - T(uv.x());
    residual[1] = f[0] * T(lens.aspect) * yd + T(lens.cy) - T(uv.y());
    return true;
  }
  Lens lens;
  Eigen::Vector3d X;
  Eigen::Vector2d uv;
};

struct Solution {
  double f = 0, k1 = 0;
  Eigen::Vector3d aa = Eigen::Vector3d::Zero();      // angle-axis of cam_from_world (local frame)
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // camera centre in the local frame
  double cost = kInf;
};

void AddResiduals(ceres::Problem* problem, const Lens& lens, const std::vector<Eigen::Vector3d>& X,
                  const std::vector<Eigen::Vector2d>& uv, const std::vector<int>& use, double huber_px,
                  bool estimate_k1, Solution* s) {
  for (int i : use) {
    auto* cost = new ceres::AutoDiffCostFunction<PlanarCost, 2, 1, 1, 3, 3>(new PlanarCost(lens, X[i], uv[i]));
    problem->AddResidualBlock(cost, huber_px > 0 ? new ceres::HuberLoss(huber_px) : nullptr, &s->f, &s->k1,
                              s->aa.data(), s->center.data());
  }
  problem->SetParameterLowerBound(&s->f, 0, 1.0);
  if (!estimate_k1) problem->SetParameterBlockConstant(&s->k1);
}

double Refine(const Lens& lens, const std::vector<Eigen::Vector3d>& X, const std::vector<Eigen::Vector2d>& uv,
              const std::vector<int>& use, double huber_px, bool estimate_k1, Solution* s) {
  ceres::Problem problem;
  AddResiduals(&problem, lens, X, uv, use, huber_px, estimate_k1, s);
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::DENSE_QR;
  opt.max_num_iterations = 200;
  opt.function_tolerance = 1e-12;
  opt.gradient_tolerance = 1e-14;
  opt.parameter_tolerance = 1e-12;
  opt.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);
  if (!summary.IsSolutionUsable() || !std::isfinite(summary.final_cost)) return kInf;
  return summary.final_cost;
}

std::vector<double> Residuals(const Lens& lens, const Solution& s, const std::vector<Eigen::Vector3d>& X,
                              const std::vector<Eigen::Vector2d>& uv) {
  std::vector<double> r(X.size());
  for (size_t i = 0; i < X.size(); ++i) {
    PlanarCost c(lens, X[i], uv[i]);
    double res[2];
    r[i] = c(&s.f, &s.k1, s.aa.data(), s.center.data(), res) ? std::hypot(res[0], res[1]) : kInf;
  }
  return r;
}

// The plane-to-image homography and the starts it gives.
struct Dlt {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();  // plane coordinates / plane_scale -> q (see below), norm 1
  double condition = kInf;
  double focal_closed_form_px = 0;              // 0: the constraints give no positive 1/f^2
};

// q = normalised (undistorted) image coordinates * fx_nominal / image_scale: for the true focal f, q is the
// pinhole projection with focal f / image_scale and square pixels.
Dlt ComputeDlt(const std::vector<Eigen::Vector2d>& plane, const std::vector<Eigen::Vector2d>& q,
               double image_scale) {
  std::vector<cv::Point2d> src, dst;
  for (size_t i = 0; i < plane.size(); ++i) {
    src.emplace_back(plane[i].x(), plane[i].y());
    dst.emplace_back(q[i].x(), q[i].y());
  }
  Dlt d;
  cv::Mat Hcv;
  try {
    Hcv = cv::findHomography(src, dst, 0);
  } catch (const cv::Exception&) {
    return d;
  }
  if (Hcv.empty()) return d;
  Eigen::Matrix3d H;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) H(r, c) = Hcv.at<double>(r, c);
  if (!H.allFinite() || H.norm() == 0) return d;
  H /= H.norm();
  d.H = H;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H);
  const Eigen::Vector3d sv = svd.singularValues();
  d.condition = sv(2) > 0 ? sv(0) / sv(2) : kInf;
  // Orthogonality constraints in w = 1/f^2 (f in q units): A w + B = 0.
  const double a1 = H(0, 0) * H(0, 1) + H(1, 0) * H(1, 1), b1 = H(2, 0) * H(2, 1);
  const double a2 = H(0, 0) * H(0, 0) + H(1, 0) * H(1, 0) - H(0, 1) * H(0, 1) - H(1, 1) * H(1, 1);
  const double b2 = H(2, 0) * H(2, 0) - H(2, 1) * H(2, 1);
  const double den = a1 * a1 + a2 * a2;
  const double w = den > 0 ? -(a1 * b1 + a2 * b2) / den : 0.0;
  if (std::isfinite(w) && w > 0) d.focal_closed_form_px = image_scale / std::sqrt(w);
  return d;
}

// The pose from the homography at a focal (px): K^-1 H = mu [r1 r2 t / plane_scale].
bool PoseFromHomography(const Dlt& d, double focal_px, double image_scale, double plane_scale,
                        const Eigen::Matrix3d& plane_axes, Solution* s) {
  const double fq = focal_px / image_scale;
  Eigen::Matrix3d M = d.H;
  M.row(0) /= fq;
  M.row(1) /= fq;
  const double n = M.col(0).norm() + M.col(1).norm();
  if (!(n > 0)) return false;
  double lambda = 2.0 / n;
  if (lambda * M(2, 2) < 0) lambda = -lambda;  // the GCPs' centroid (plane origin) in front of the camera
  Eigen::Matrix3d Rp;
  Rp.col(0) = lambda * M.col(0);
  Rp.col(1) = lambda * M.col(1);
  Rp.col(2) = Rp.col(0).cross(Rp.col(1));
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(Rp, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Rp = svd.matrixU() * svd.matrixV().transpose();
  if (Rp.determinant() < 0) return false;
  const Eigen::Vector3d t = lambda * M.col(2) * plane_scale;
  Eigen::Matrix3d R = Rp * plane_axes.transpose();  // cam_from_local
  if (!R.allFinite() || !t.allFinite()) return false;
  s->f = focal_px;
  s->center = -R.transpose() * t;
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(static_cast<const double*>(R.data())), s->aa.data());
  return s->aa.allFinite();
}

// True when the distortion of `s` stops increasing the radius before the image's farthest corner (a k1 that
// fits the GCPs but folds the image: 1 + 3 k1 r^2 + ... <= 0 somewhere inside it).
bool LensFolds(const Lens& lens, const Solution& s, int width, int height) {
  double rd_max = 0;  // distorted normalised radius of the farthest corner
  for (double u : {0.0, double(width - 1)})
    for (double v : {0.0, double(height - 1)})
      rd_max = std::max(rd_max, std::hypot((u - lens.cx) / s.f, (v - lens.cy) / (s.f * lens.aspect)));
  const double step = rd_max / 2000;
  for (double r = 0; r < 3 * rd_max; r += step) {
    const double r2 = r * r;
    const double rd = r * (1 + r2 * (s.k1 + r2 * (lens.k2 + r2 * lens.k3)));
    if (rd >= rd_max) return false;
    if (1 + r2 * (3 * s.k1 + r2 * (5 * lens.k2 + r2 * 7 * lens.k3)) < 0.2) return true;
  }
  return true;
}

}  // namespace

PlanarPoseReport EstimatePlanarPose(const PlanarCameraPrior& prior, const std::vector<GcpPixel>& gcps,
                                    const ResectionOptions& options) {
  options.Check();
  const PlanarPoseOptions& po = options.planar;
  if (prior.width <= 0 || prior.height <= 0)
    ThrowInput("planar pose: image size {}x{} is not usable", prior.width, prior.height);
  if (prior.from_file) prior.camera.Check();
  PlanarPoseReport rep;
  rep.camera_source = prior.source;
  rep.num_gcps = int(gcps.size());
  if (rep.num_gcps < options.min_gcps)
    ThrowInput("planar pose: {} GCPs given, at least {} on one plane are needed (4 is the least that can be "
               "checked)",
               rep.num_gcps, options.min_gcps);
  // k1 is estimated where asked ("k1", from 4 GCPs up: 8 equations for pose, focal and k1), or where nothing
  // gives the lens and min_gcps_for_k1 GCPs check it ("auto"). From 4 or 5 GCPs k1 takes up a lens' distortion
  // but also the pixel noise (a distortion-free lens then gets a k1 of its own): "auto" keeps the pinhole there.
  bool estimate_k1 = po.distortion == "k1" || (po.distortion == "auto" && !prior.from_file &&
                                               rep.num_gcps >= po.min_gcps_for_k1);
  if (po.distortion == "auto" && !prior.from_file && !estimate_k1)
    rep.notes.push_back(fmt::format("the lens' distortion is not estimated from {} GCPs (fewer than "
                                    "resection.planar.min_gcps_for_k1 = {}): a pinhole is fitted; set "
                                    "resection.planar.distortion = k1 if the lens distorts (docs/velocimetry.md)",
                                    rep.num_gcps, po.min_gcps_for_k1));
  std::vector<Eigen::Vector3d> world;
  std::vector<Eigen::Vector2d> pix;
  for (const auto& g : gcps) {
    if (!g.point_in_world.allFinite() || !g.pixel.allFinite())
      ThrowInput("planar pose: GCP '{}' has a non-finite coordinate", g.id);
    world.push_back(g.point_in_world);
    pix.push_back(g.pixel);
    rep.ids.push_back(g.id);
  }

  // ---- geometry gates: spread, plane
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (const auto& w : world) origin += w;
  origin /= double(world.size());
  std::vector<Eigen::Vector3d> local;
  for (const auto& w : world) local.push_back(w - origin);
  Eigen::Vector3d ext;
  Eigen::Matrix3d axes;
  PrincipalAxes<3>(local, &ext, &axes);
  rep.spread_ratio = ext(0) > 0 ? ext(1) / ext(0) : 0.0;
  if (!(ext(0) > 1e-6) || rep.spread_ratio < options.min_spread_ratio)
    ThrowInput("planar pose: the {} GCPs are (nearly) collinear in the world (spread ratio {:.4f} < {}); "
               "add GCPs off the line",
               rep.num_gcps, rep.spread_ratio, options.min_spread_ratio);
  axes.col(2) = axes.col(0).cross(axes.col(1)).normalized();  // right-handed plane frame [e1 e2 n]
  if (axes(2, 2) < 0) {  // normal up (for the report); keep the frame right-handed
    axes.col(1) = -axes.col(1);
    axes.col(2) = -axes.col(2);
  }
  rep.plane_tilt_deg = std::acos(std::min(1.0, std::abs(axes(2, 2)))) * kRadToDeg;
  rep.plane_height_m = origin.z();
  int worst = 0;
  for (size_t i = 0; i < local.size(); ++i) {
    rep.off_plane_m.push_back(axes.col(2).dot(local[i]));
    if (std::abs(rep.off_plane_m[i]) > std::abs(rep.off_plane_m[worst])) worst = int(i);
  }
  rep.max_off_plane_m = std::abs(rep.off_plane_m[worst]);
  rep.worst_off_plane_id = rep.ids[worst];
  if (rep.max_off_plane_m > po.max_off_plane_m)
    ThrowInput("planar pose: the GCPs are not on one plane: GCP '{}' is {:.3f} m off the best-fit plane "
               "(resection.planar.max_off_plane_m = {} m; plane at Z = {:.3f} m, tilted {:.1f} deg). A planar "
               "pose needs GCPs on one plane (the water surface); with 3-D GCPs give the camera's intrinsics",
               rep.worst_off_plane_id, rep.max_off_plane_m, po.max_off_plane_m, rep.plane_height_m,
               rep.plane_tilt_deg);
  // A homography needs no n-1 of the GCPs on one line (4 GCPs: no 3 on a line).
  for (size_t skip = 0; skip < local.size(); ++skip) {
    std::vector<Eigen::Vector3d> rest;
    for (size_t i = 0; i < local.size(); ++i)
      if (i != skip) rest.push_back(local[i]);
    Eigen::Vector3d e;
    Eigen::Matrix3d a;
    PrincipalAxes<3>(rest, &e, &a);
    if (!(e(0) > 1e-6) || e(1) / e(0) < options.min_spread_ratio)
      ThrowInput("planar pose: the {} GCPs other than '{}' are (nearly) collinear (spread ratio {:.4f} < {}): the "
                 "plane-to-image homography is not determined; add GCPs off that line",
                 rest.size(), rep.ids[skip], e(0) > 0 ? e(1) / e(0) : 0.0, options.min_spread_ratio);
  }
  Eigen::Vector2d iext;
  Eigen::Matrix2d iaxes;
  PrincipalAxes<2>(pix, &iext, &iaxes);
  if (iext(1) < options.min_image_spread_px)
    ThrowInput("planar pose: the GCPs' pixels are (nearly) collinear in the image (minor extent {:.1f} px < {} px)",
               iext(1), options.min_image_spread_px);

  // ---- the lens as far as it is known, and the DLT coordinates
  Camera nominal;  // undistorts the pixels for the DLT (at the file's focal)
  const double image_scale = 0.5 * (prior.width + prior.height);
  Lens lens;
  double k1_start = 0;
  if (prior.from_file) {
    nominal = prior.camera;
    lens.cx = nominal.cx;
    lens.cy = nominal.cy;
    lens.aspect = nominal.fy / nominal.fx;
    lens.skew_ratio = nominal.skew / nominal.fx;
    lens.k2 = nominal.k2;
    lens.k3 = nominal.k3;
    lens.p1 = nominal.p1;
    lens.p2 = nominal.p2;
    k1_start = nominal.k1;
  } else {
    nominal.width = prior.width;
    nominal.height = prior.height;
    nominal.fx = nominal.fy = image_scale;
    nominal.cx = 0.5 * (prior.width - 1);  // centre of the image (centre of the top-left pixel = (0, 0))
    nominal.cy = 0.5 * (prior.height - 1);
    lens.cx = nominal.cx;
    lens.cy = nominal.cy;
  }
  std::vector<Eigen::Vector2d> q(pix.size()), plane(pix.size());
  double plane_rms = 0;
  for (size_t i = 0; i < pix.size(); ++i) {
    bool ok = true;
    const Eigen::Vector2d xn = nominal.PixelToNormalized(pix[i], &ok);
    if (!ok) ThrowInput("planar pose: GCP '{}' pixel ({:.1f}, {:.1f}) cannot be undistorted with the camera's lens",
                        rep.ids[i], pix[i].x(), pix[i].y());
    q[i] = xn * nominal.fx / image_scale;
    plane[i] = Eigen::Vector2d(axes.col(0).dot(local[i]), axes.col(1).dot(local[i]));
    plane_rms += plane[i].squaredNorm();
  }
  const double plane_scale = std::sqrt(plane_rms / double(plane.size()) / 2.0);
  for (auto& p : plane) p /= plane_scale;

  // ---- DLT, starts, refinement (over the GCPs in `use`)
  // The pinhole (or the camera file's lens) from several focal starts; with k1, continued from that solution
  // with k1 free, and from fits with k1 held at other values. With 4 GCPs (no redundancy) the equations have
  // several exact solutions: the continuation's when it is exact, else the exact one with the least distortion.
  // Solutions whose k1 folds the image are refused; when all are, `k1_folds` is set and the pinhole returned.
  bool k1_folds = false;
  auto solve = [&](const std::vector<int>& use, bool with_k1, Dlt* dlt_out) {
    std::vector<Eigen::Vector2d> pl, qq;
    for (int i : use) {
      pl.push_back(plane[i]);
      qq.push_back(q[i]);
    }
    const Dlt dlt = ComputeDlt(pl, qq, image_scale);
    *dlt_out = dlt;
    if (!(dlt.condition <= po.max_homography_condition))
      ThrowInput("planar pose: the GCPs' homography is degenerate (condition number {:.3g} > "
                 "resection.planar.max_homography_condition = {:.3g}): three of the {} GCPs on a line, or "
                 "duplicated points?",
                 dlt.condition, po.max_homography_condition, use.size());
    auto from_starts = [&](const Dlt& d, double k1, bool free_k1) {
      std::vector<double> starts;
      if (d.focal_closed_form_px > 0.05 * prior.width && d.focal_closed_form_px < 50.0 * prior.width)
        starts.push_back(d.focal_closed_form_px);
      if (prior.from_file) starts.push_back(prior.camera.fx);
      for (double m : {0.5, 0.8, 1.2, 2.0, 3.5}) starts.push_back(m * prior.width);
      Solution best;
      for (double f0 : starts) {
        Solution s;
        s.k1 = k1;
        if (!PoseFromHomography(d, f0, image_scale, plane_scale, axes, &s)) continue;
        s.cost = Refine(lens, local, pix, use, options.huber_px, free_k1, &s);
        if (s.cost < best.cost) best = s;
      }
      return best;
    };
    const Solution fixed = from_starts(dlt, k1_start, false);
    if (!with_k1) return fixed;
    // k1 continued from fits with k1 held at the start and at other values (a strong lens makes the fit at
    // the start a poor one).
    std::vector<Solution> candidates;
    for (double dk : {0.0, -0.1, -0.25, 0.1}) {
      Solution c = dk == 0.0 ? fixed : from_starts(dlt, k1_start + dk, false);
      if (!std::isfinite(c.cost)) continue;
      c.cost = Refine(lens, local, pix, use, options.huber_px, true, &c);
      candidates.push_back(c);
    }
    const bool exact = 2 * int(use.size()) <= 8;
    const double exact_cost = 1e-8 * double(use.size());
    Solution best;
    bool best_is_continuation = false, folded = false;
    for (size_t i = 0; i < candidates.size(); ++i) {
      const Solution& c = candidates[i];
      if (!std::isfinite(c.cost)) continue;
      if (LensFolds(lens, c, prior.width, prior.height)) {
        folded = true;
        continue;
      }
      if (exact && c.cost <= exact_cost && best.cost <= exact_cost) {  // both fit exactly
        if (!best_is_continuation && std::abs(c.k1 - k1_start) < std::abs(best.k1 - k1_start)) best = c;
        continue;
      }
      if (c.cost < best.cost * (1 - 1e-6)) {
        best = c;
        best_is_continuation = i == 0;
      }
    }
    if (!std::isfinite(best.cost) && folded) {
      k1_folds = true;
      return fixed;
    }
    return best;
  };

  std::vector<int> use;
  Solution sol;
  Dlt dlt;
  std::vector<double> res;
  auto fit = [&] {
    use.resize(world.size());
    for (size_t i = 0; i < use.size(); ++i) use[i] = int(i);
    while (true) {
      sol = solve(use, estimate_k1, &dlt);
      if (!std::isfinite(sol.cost))
        ThrowProcessing("planar pose: no focal length and pose fit the {} GCPs", use.size());
      res = Residuals(lens, sol, local, pix);
      // A GCP is dropped only while the rest keep a redundancy (and auto's k1 its min_gcps_for_k1).
      const int rest = int(use.size()) - 1;
      if (!options.reject_outliers || rest < options.min_gcps || 2 * rest - (estimate_k1 ? 8 : 7) < 1 ||
          (estimate_k1 && po.distortion == "auto" && rest < po.min_gcps_for_k1))
        break;
      int w = -1;
      for (int i : use)
        if (w < 0 || res[i] > res[w]) w = i;
      std::vector<double> in_res;
      for (int i : use) in_res.push_back(res[i]);
      std::nth_element(in_res.begin(), in_res.begin() + in_res.size() / 2, in_res.end());
      const double median = in_res[in_res.size() / 2];
      if (res[w] <= options.outlier_threshold_px || res[w] <= options.outlier_median_factor * median) break;
      use.erase(std::find(use.begin(), use.end(), w));
    }
  };
  fit();
  if (estimate_k1 && k1_folds) {
    rep.notes.push_back("every k1 that fits the GCPs folds the image before its corners (the radial mapping stops "
                        "increasing): the fit without k1 is used");
    LogWarning("planar pose: {}", rep.notes.back());
    estimate_k1 = false;
    fit();
  }
  // Fills the report's fit, precision and determination fields from `sol` and `use`.
  auto evaluate = [&] {
    rep.homography_condition = dlt.condition;
    rep.focal_closed_form_px = dlt.focal_closed_form_px;
    rep.inlier.assign(world.size(), false);
    for (int i : use) rep.inlier[i] = true;
    rep.residual_px = res;
    rep.num_inliers = int(use.size());
    const int num_params = 7 + (estimate_k1 ? 1 : 0);
    rep.redundancy = 2 * rep.num_inliers - num_params;
    double ss = 0;
    rep.max_px = 0;
    rep.k1_std = 0;
    rep.center_std_m.setZero();
    for (int i : use) {
      ss += res[i] * res[i];
      rep.max_px = std::max(rep.max_px, res[i]);
    }
    rep.rms_px = std::sqrt(ss / rep.num_inliers);
    if (!(rep.rms_px <= options.max_rms_px)) {
      std::string list;
      for (size_t i = 0; i < res.size(); ++i) list += fmt::format("{}{}={:.1f}", i ? " " : "", rep.ids[i], res[i]);
      ThrowProcessing("planar pose: RMS reprojection error {:.2f} px exceeds resection.max_rms_px = {} (residuals px: "
                      "{}); are the GCPs on one plane, the pixels in the first used frame?{}",
                      rep.rms_px, options.max_rms_px, list,
                      estimate_k1 ? ""
                      : k1_folds  ? " k1 was refused: every k1 that fits folds the image; give a camera file with the lens"
                                  : " A lens that distorts: resection.planar.distortion = k1, or a camera file");
    }

    // ---- precision: covariance without the robust loss
    const double sigma0_sq = rep.redundancy >= 2 ? ss / rep.redundancy : options.pixel_sigma_px * options.pixel_sigma_px;
    rep.sigma0_px = std::sqrt(sigma0_sq);
    Solution at = sol;
    ceres::Problem problem;
    AddResiduals(&problem, lens, local, pix, use, 0.0, estimate_k1, &at);
    ceres::Covariance::Options copt;
    copt.algorithm_type = ceres::DENSE_SVD;
    ceres::Covariance cov(copt);
    std::vector<std::pair<const double*, const double*>> blocks = {{&at.f, &at.f}, {at.center.data(), at.center.data()}};
    if (estimate_k1) blocks.push_back({&at.k1, &at.k1});
    bool identifiable = cov.Compute(blocks, &problem);
    rep.focal_std_px = kInf;
    if (identifiable) {
      double c_ff = 0;
      Eigen::Matrix<double, 3, 3, Eigen::RowMajor> c_center;
      cov.GetCovarianceBlock(&at.f, &at.f, &c_ff);
      cov.GetCovarianceBlock(at.center.data(), at.center.data(), c_center.data());
      rep.focal_std_px = std::sqrt(std::max(0.0, c_ff * sigma0_sq));
      for (int k = 0; k < 3; ++k) rep.center_std_m(k) = std::sqrt(std::max(0.0, c_center(k, k) * sigma0_sq));
      if (estimate_k1) {
        double c_kk = 0;
        cov.GetCovarianceBlock(&at.k1, &at.k1, &c_kk);
        rep.k1_std = std::sqrt(std::max(0.0, c_kk * sigma0_sq));
      }
      identifiable = std::isfinite(rep.focal_std_px);
    }
    rep.focal_determined = identifiable && rep.focal_std_px <= po.max_focal_rel_std * sol.f;
  };
  evaluate();
  if (!rep.focal_determined && estimate_k1 && po.distortion == "auto") {
    rep.notes.push_back(fmt::format("with k1 estimated the {} GCPs do not determine the focal ({:.0f} +- {:.0f} px): the "
                                    "fit without k1 is used (more GCPs, or a camera file with the lens, give it)",
                                    rep.num_inliers, sol.f, rep.focal_std_px));
    LogWarning("planar pose: {}", rep.notes.back());
    estimate_k1 = false;
    fit();
    evaluate();
  }
  if (rep.redundancy <= 0)
    rep.notes.push_back(fmt::format("{} GCPs for {} unknowns (pose, focal{}): no redundancy, the GCPs are not checked "
                                    "against each other (a misplaced GCP goes unnoticed); add GCPs to check them",
                                    rep.num_inliers, 7 + (estimate_k1 ? 1 : 0), estimate_k1 ? ", k1" : ""));
  rep.validity = fmt::format("valid at the GCPs' plane only (Z = {:.3f} m): the velocities assume the water surface "
                             "is at that height",
                             rep.plane_height_m);

  if (!rep.focal_determined) {
    const std::string why =
        fmt::format("the {} GCPs do not determine the focal length (estimate {:.0f} px +- {:.0f} px, "
                    "resection.planar.max_focal_rel_std = {}): a near fronto-parallel view of the GCPs' plane, where "
                    "the focal and the distance to the plane trade off",
                    rep.num_inliers, sol.f, rep.focal_std_px, po.max_focal_rel_std);
    if (!prior.from_file)
      ThrowInput("planar pose: {}; give a camera file with the focal (--camera), or GCPs seen more obliquely", why);
    // The camera file's focal: a resection with fixed intrinsics on the same GCPs.
    const ResectionReport rr = ResectCamera(prior.camera, gcps, options);
    rep.camera = prior.camera;
    rep.cam_from_world = rr.cam_from_world;
    rep.center_in_world = rr.center_in_world;
    rep.center_std_m = rr.center_std_m;
    rep.focal_px = prior.camera.fx;
    rep.focal_source = "camera file (" + why + ")";
    rep.k1 = prior.camera.k1;
    rep.k1_estimated = false;
    rep.sigma0_px = rr.sigma0_px;
    rep.rms_px = rr.rms_px;
    rep.max_px = rr.max_px;
    rep.num_inliers = rr.num_inliers;
    rep.redundancy = rr.redundancy;
    rep.residual_px = rr.residual_px;
    rep.inlier = rr.inlier;
    return rep;
  }

  Camera& c = rep.camera;
  c = prior.from_file ? prior.camera : nominal;
  c.width = prior.width;
  c.height = prior.height;
  c.fx = sol.f;
  c.fy = sol.f * lens.aspect;
  c.skew = sol.f * lens.skew_ratio;
  c.k1 = sol.k1;
  c.Check();
  rep.focal_px = sol.f;
  rep.focal_source = "estimated";
  rep.k1 = sol.k1;
  rep.k1_estimated = estimate_k1;
  Eigen::Matrix3d R;
  ceres::AngleAxisToRotationMatrix(sol.aa.data(), ceres::ColumnMajorAdapter3x3(R.data()));
  rep.center_in_world = sol.center + origin;
  rep.cam_from_world = Rigid3d::FromMatrix(R, -R * rep.center_in_world);
  return rep;
}

Json ToJson(const PlanarPoseReport& r) {
  Json j;
  const Camera& c = r.camera;
  j["camera"] = {{"width", c.width}, {"height", c.height}, {"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx},
                 {"cy", c.cy},       {"skew", c.skew},     {"k1", c.k1}, {"k2", c.k2}, {"k3", c.k3},
                 {"p1", c.p1},       {"p2", c.p2}};
  j["camera_source"] = r.camera_source;
  const Eigen::Quaterniond& q = r.cam_from_world.rotation;
  j["cam_from_world"] = {{"qvec_wxyz", {q.w(), q.x(), q.y(), q.z()}},
                         {"tvec", {r.cam_from_world.translation.x(), r.cam_from_world.translation.y(),
                                   r.cam_from_world.translation.z()}}};
  j["center_in_world"] = {r.center_in_world.x(), r.center_in_world.y(), r.center_in_world.z()};
  j["center_std_m"] = {r.center_std_m.x(), r.center_std_m.y(), r.center_std_m.z()};
  j["focal_px"] = r.focal_px;
  // JSON has no infinity: a focal the covariance cannot bound is null.
  j["focal_std_px"] = std::isfinite(r.focal_std_px) ? Json(r.focal_std_px) : Json(nullptr);
  j["focal_determined"] = r.focal_determined;
  j["focal_source"] = r.focal_source;
  j["focal_closed_form_px"] = r.focal_closed_form_px;
  j["k1_estimated"] = r.k1_estimated;
  j["k1"] = r.k1;
  j["k1_std"] = r.k1_std;
  j["sigma0_px"] = r.sigma0_px;
  j["rms_reprojection_px"] = r.rms_px;
  j["max_reprojection_px"] = r.max_px;
  j["gcps"] = r.num_gcps;
  j["inliers"] = r.num_inliers;
  j["redundancy"] = r.redundancy;
  j["plane_height_m"] = r.plane_height_m;
  j["plane_tilt_deg"] = r.plane_tilt_deg;
  j["max_off_plane_m"] = r.max_off_plane_m;
  j["worst_off_plane_gcp"] = r.worst_off_plane_id;
  j["homography_condition"] = r.homography_condition;
  j["spread_ratio"] = r.spread_ratio;
  Json per = Json::array();
  for (size_t i = 0; i < r.ids.size(); ++i)
    per.push_back({{"id", r.ids[i]},
                   {"residual_px", r.residual_px[i]},
                   {"inlier", bool(r.inlier[i])},
                   {"off_plane_m", r.off_plane_m[i]}});
  j["residuals"] = per;
  j["validity"] = r.validity;
  j["notes"] = r.notes;
  return j;
}

}  // namespace rivermetry
