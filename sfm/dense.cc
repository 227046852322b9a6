#include "sfm/dense.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <unordered_map>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/constants.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/stats.h"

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

namespace {


Camera Scaled(const Camera& c, double s) {
  Camera o = c;
  o.fx *= s;
  o.fy *= s;
  o.skew *= s;
  o.cx = (c.cx + 0.5) * s - 0.5;
  o.cy = (c.cy + 0.5) * s - 0.5;
  o.width = std::max(1, static_cast<int>(std::lround(c.width * s)));
  o.height = std::max(1, static_cast<int>(std::lround(c.height * s)));
  return o;
}

struct View {
  const NetworkImage* image = nullptr;
  Camera scaled;
  Eigen::Matrix3d R;        // cam_from_world rotation
  Eigen::Vector3d center;   // world
  cv::Mat colour;           // scaled, BGR
  cv::Mat grey;
  cv::Mat depth;            // CV_32F, scaled geometry, 0 = none
  std::set<uint64_t> sparse_ids;
  double median_depth = 0;
  std::vector<double> depths;
};

struct Candidate {
  float xyz[3];      // local frame
  int32_t a, b;      // view indices
  float pa[2], pb[2];
  uint8_t rgb[3];
};

cv::Mat CvK(const Camera& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, c.skew, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}
cv::Mat CvD(const Camera& c) { return (cv::Mat_<double>(1, 5) << c.k1, c.k2, c.p1, c.p2, c.k3); }

void Splat(cv::Mat* depth, const Eigen::Vector2d& px_scaled, float z) {
  const int u = static_cast<int>(std::lround(px_scaled.x())), v = static_cast<int>(std::lround(px_scaled.y()));
  if (u < 0 || v < 0 || u >= depth->cols || v >= depth->rows) return;
  float& d = depth->at<float>(v, u);
  if (d == 0 || z < d) d = z;
}

}  // namespace

PointCloud DenseReconstruct(const CameraNetwork& network, const ColmapModel& sparse, const std::string& images_dir,
                            const DenseOptions& o, DenseReport* report_out) {
  o.Check();
  DenseReport rep;
  Timer timer;
  cv::setNumThreads(o.num_threads);
  const int n = static_cast<int>(network.images.size());
  if (n < 2) ThrowProcessing("dense: the camera network has {} image(s); at least 2 are needed", n);

  // ---- views and sparse statistics
  std::vector<View> views(n);
  std::map<int32_t, int> index_of;
  std::vector<Eigen::Vector3d> centers;
  std::vector<double> gsds;
  for (int i = 0; i < n; ++i) {
    View& v = views[i];
    v.image = &network.images[i];
    v.scaled = Scaled(v.image->camera, o.downscale);
    v.R = v.image->cam_from_world.R();
    v.center = CameraCenterInWorld(v.image->cam_from_world);
    index_of[v.image->image_id] = i;
    centers.push_back(v.center);
  }
  for (const auto& [pid, p] : sparse.points3d)
    for (const auto& t : p.track) {
      const auto it = index_of.find(static_cast<int32_t>(t.image_id));
      if (it == index_of.end()) continue;
      View& v = views[it->second];
      v.sparse_ids.insert(pid);
      const double z = (v.R * (p.xyz - v.center)).z();
      if (z > 0) v.depths.push_back(z);
    }
  for (auto& v : views) {
    v.median_depth = v.depths.empty() ? 0.0 : Median(v.depths);
    if (v.median_depth > 0) gsds.push_back(v.median_depth / v.image->camera.fx);
  }
  rep.median_gsd_m = Median(gsds);
  std::vector<double> median_depths;
  for (const auto& v : views)
    if (v.median_depth > 0) median_depths.push_back(v.median_depth);
  const double network_depth = Median(median_depths);
  if (!(rep.median_gsd_m > 0)) ThrowProcessing("dense: no sparse point in front of any camera (depth range unknown)");
  rep.voxel_m = o.voxel_m > 0 ? o.voxel_m : rep.median_gsd_m / o.downscale;
  const LocalFrame frame = LocalFrame::AroundPoints(centers);

  // ---- pair selection
  auto axis_angle = [&](int i, int j) {  // angle between the optical axes, degrees
    const double c = views[i].R.row(2).dot(views[j].R.row(2));
    return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / kPi;
  };
  std::set<std::pair<int, int>> pair_set;
  std::map<std::pair<int, int>, std::pair<int, double>> pair_info;
  for (int i = 0; i < n; ++i) {
    std::vector<std::tuple<double, int, int, double>> cand;  // score, j, shared, ratio
    std::tuple<double, int, int, double> same_direction{0.0, -1, 0, 0.0};  // best same-direction partner
    for (int j = 0; j < n; ++j) {
      if (j == i || views[i].median_depth <= 0) continue;
      int shared = 0;
      for (uint64_t id : views[i].sparse_ids) shared += views[j].sparse_ids.count(id);
      if (shared < o.min_shared_points) continue;
      const double ratio = (views[i].center - views[j].center).norm() / views[i].median_depth;
      if (ratio < o.min_baseline_ratio) continue;
      if (ratio <= o.max_baseline_ratio) cand.emplace_back(shared * std::min(1.0, ratio / 0.15), j, shared, ratio);
      if (ratio <= o.same_direction_max_baseline_ratio && axis_angle(i, j) < o.same_direction_max_angle_deg &&
          shared > std::get<2>(same_direction))
        same_direction = {double(shared), j, shared, ratio};
    }
    std::sort(cand.begin(), cand.end(), [](const auto& a, const auto& b) { return std::get<0>(a) > std::get<0>(b); });
    if (static_cast<int>(cand.size()) > o.pairs_per_image) cand.resize(o.pairs_per_image);
    // An image whose partners all look in other directions (an oblique photo among nadir ones) also gets
    // its best partner looking the same way: only such a pair sees the ground the oblique photos add.
    const bool has_same_direction = std::any_of(cand.begin(), cand.end(), [&](const auto& c) {
      return axis_angle(i, std::get<1>(c)) < o.same_direction_max_angle_deg;
    });
    if (!has_same_direction && std::get<1>(same_direction) >= 0) cand.push_back(same_direction);
    for (const auto& c : cand) {
      const int j = std::get<1>(c);
      const auto key = std::make_pair(std::min(i, j), std::max(i, j));
      if (pair_set.insert(key).second) pair_info[key] = {std::get<2>(c), std::get<3>(c)};
    }
  }
  if (pair_set.empty())
    ThrowProcessing("dense: no image pair shares >= {} sparse points with a baseline/depth ratio in [{}, {}]",
                    o.min_shared_points, o.min_baseline_ratio, o.max_baseline_ratio);

  // ---- images (only those in a pair)
  std::set<int> used;
  for (const auto& [a, b] : pair_set) {
    used.insert(a);
    used.insert(b);
  }
  for (int i : used) {
    View& v = views[i];
    const std::string path = JoinPath(images_dir, v.image->name);
    cv::Mat im = cv::imread(path, cv::IMREAD_COLOR);
    if (im.empty()) ThrowInput("dense: image {} cannot be read", path);
    if (im.cols != v.image->camera.width || im.rows != v.image->camera.height)
      ThrowInput("dense: image {} is {}x{} but its camera is {}x{}", path, im.cols, im.rows, v.image->camera.width,
                 v.image->camera.height);
    if (o.downscale < 1)
      cv::resize(im, v.colour, cv::Size(v.scaled.width, v.scaled.height), 0, 0, cv::INTER_AREA);
    else
      v.colour = im;
    cv::cvtColor(v.colour, v.grey, cv::COLOR_BGR2GRAY);
    v.depth = cv::Mat::zeros(v.grey.size(), CV_32F);
  }

  // ---- pass 1: rectify, match, triangulate, splat depths
  std::vector<Candidate> cands;
  const double min_cos = std::cos(o.min_ray_angle_deg * kPi / 180.0);
  Progress progress("sfm: dense matching", static_cast<int64_t>(pair_set.size()), "pairs");
  for (const auto& key : pair_set) {
    Timer pt;
    const int ia = key.first, ib = key.second;
    View& A = views[ia];
    View& B = views[ib];
    DensePair dp;
    dp.image_a = A.image->image_id;
    dp.image_b = B.image->image_id;
    dp.name_a = A.image->name;
    dp.name_b = B.image->name;
    dp.shared_points = pair_info[key].first;
    dp.baseline_ratio = pair_info[key].second;
    const Eigen::Matrix3d Rrel = B.R * A.R.transpose();
    const Eigen::Vector3d Trel = B.image->cam_from_world.translation - Rrel * A.image->cam_from_world.translation;
    cv::Mat R, T, R1, R2, P1, P2, Q;
    cv::eigen2cv(Rrel, R);
    cv::eigen2cv(Trel, T);
    const cv::Size size(A.scaled.width, A.scaled.height);
    if (B.scaled.width != A.scaled.width || B.scaled.height != A.scaled.height) {
      LogWarning("dense: pair {}-{} skipped: different image sizes", A.image->name, B.image->name);
      continue;
    }
    cv::stereoRectify(CvK(A.scaled), CvD(A.scaled), CvK(B.scaled), CvD(B.scaled), size, R, T, R1, R2, P1, P2, Q,
                      cv::CALIB_ZERO_DISPARITY, 1.0, size);
    cv::Mat m1x, m1y, m2x, m2y, ra, rb, mask1, mask2;
    cv::initUndistortRectifyMap(CvK(A.scaled), CvD(A.scaled), R1, P1, size, CV_32FC1, m1x, m1y);
    cv::initUndistortRectifyMap(CvK(B.scaled), CvD(B.scaled), R2, P2, size, CV_32FC1, m2x, m2y);
    cv::remap(A.grey, ra, m1x, m1y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    cv::remap(B.grey, rb, m2x, m2y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    const cv::Mat ones = cv::Mat(size, CV_8U, cv::Scalar(255));
    cv::remap(ones, mask1, m1x, m1y, cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
    cv::remap(ones, mask2, m2x, m2y, cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
    const double f = P1.at<double>(0, 0), pcx = P1.at<double>(0, 2), pcy = P1.at<double>(1, 2);
    const double tx = P2.at<double>(0, 3), ty = P2.at<double>(1, 3);
    const bool vertical = std::fabs(ty) > std::fabs(tx);
    const bool standard = vertical ? ty < 0 : tx < 0;  // camera A is the "left" (or "upper") image
    // rectified rotations: ray_in_rect = Ri * ray_in_cam
    Eigen::Matrix3d eR1, eR2;
    cv::cv2eigen(R1, eR1);
    cv::cv2eigen(R2, eR2);
    View& L = standard ? A : B;
    View& Rv = standard ? B : A;
    const Eigen::Matrix3d& RL = standard ? eR1 : eR2;
    const Eigen::Matrix3d& RR = standard ? eR2 : eR1;
    const int il = standard ? ia : ib, ir = standard ? ib : ia;
    const int match_width = vertical ? size.height : size.width;
    // The sparse points both images see, in the matching frame (columns along the baseline; transposed when
    // vertical): left column, row and disparity. Disparity = |t| / depth in the rectified frame.
    struct Seed {
      double x, y, d;
    };
    std::vector<Seed> seeds;
    std::vector<double> ds;
    for (uint64_t id : A.sparse_ids) {
      if (!B.sparse_ids.count(id)) continue;
      const Eigen::Vector3d& X = sparse.points3d.at(id).xyz;
      const Eigen::Vector3d pl = RL * (L.R * (X - L.center)), pr = RR * (Rv.R * (X - Rv.center));
      if (pl.z() <= 0 || pr.z() <= 0) continue;
      const Eigen::Vector2d ul(f * pl.x() / pl.z() + pcx, f * pl.y() / pl.z() + pcy);
      const Eigen::Vector2d ur(f * pr.x() / pr.z() + pcx, f * pr.y() / pr.z() + pcy);
      const Seed sd = vertical ? Seed{ul.y(), ul.x(), ul.y() - ur.y()} : Seed{ul.x(), ul.y(), ul.x() - ur.x()};
      if (sd.d <= 0) continue;
      seeds.push_back(sd);
      ds.push_back(sd.d);
    }
    if (seeds.size() < 3) {
      LogWarning("dense: pair {}-{} skipped: fewer than 3 shared sparse points in front of the cameras",
                 A.image->name, B.image->name);
      progress.Increment();
      continue;
    }
    // Global disparity range, widened by depth_margin in depth.
    const double dmin = Quantile(ds, 0.02) / (1 + o.depth_margin), dmax = Quantile(ds, 0.98) / (1 - o.depth_margin);
    // Plane prior: disparity of a plane is affine in the rectified pixel, d = a x + b y + c. In an oblique pair
    // the depth, and so the disparity, changes strongly from the top to the bottom of the image while the
    // ground stays close to a plane: matching the residual to the plane needs a much smaller search range.
    double pa = 0, pb = 0, pc = 0;
    bool use_plane = false;
    double e_lo = 0, e_hi = 0;
    if (o.plane_prior && seeds.size() >= 10) {
      // Least squares, then again without the seeds beyond 3 MADs of the first fit (mismatches, water).
      std::vector<const Seed*> used_seeds;
      for (const auto& sd : seeds) used_seeds.push_back(&sd);
      std::vector<double> res;
      for (int round = 0; round < 2 && used_seeds.size() >= 10; ++round) {
        Eigen::MatrixXd M(used_seeds.size(), 3);
        Eigen::VectorXd rhs(used_seeds.size());
        for (size_t k = 0; k < used_seeds.size(); ++k) {
          M.row(Eigen::Index(k)) << used_seeds[k]->x, used_seeds[k]->y, 1.0;
          rhs(Eigen::Index(k)) = used_seeds[k]->d;
        }
        const Eigen::Vector3d abc = M.colPivHouseholderQr().solve(rhs);
        pa = abc.x();
        pb = abc.y();
        pc = abc.z();
        res.clear();
        for (const Seed* sd : used_seeds) res.push_back(sd->d - (pa * sd->x + pb * sd->y + pc));
        if (round == 1) break;
        const double med = Median(res), mad = std::max(1.0, 1.4826 * MedianAbsoluteDeviation(res));
        std::vector<const Seed*> kept;
        for (size_t k = 0; k < used_seeds.size(); ++k)
          if (std::fabs(res[k] - med) < 3 * mad) kept.push_back(used_seeds[k]);
        used_seeds.swap(kept);
      }
      if (used_seeds.size() >= 10 && !res.empty()) {
        // Residual range of the seeds, widened by 8 % of the typical disparity (relief the seeds missed).
        const double margin = std::max(16.0, 0.08 * Median(ds));
        e_lo = Quantile(res, 0.02) - margin;
        e_hi = Quantile(res, 0.98) + margin;
        use_plane = o.plane_prior && std::fabs(1 - pa) > 0.5 && (e_hi - e_lo) < 0.5 * (dmax - dmin);
      }
    }
    cv::Mat left = standard ? ra : rb, right = standard ? rb : ra;
    cv::Mat lmask = standard ? mask1 : mask2, rmask = standard ? mask2 : mask1;
    if (vertical) {
      cv::transpose(left, left);
      cv::transpose(right, right);
      cv::transpose(lmask, lmask);
      cv::transpose(rmask, rmask);
    }
    const int bs = o.block_size;
    auto run_sgbm = [&](int min_disp, int num_disp, const cv::Mat& l, const cv::Mat& r, cv::Mat* disp) {
      auto sgbm = cv::StereoSGBM::create(min_disp, num_disp, bs, 8 * bs * bs, 32 * bs * bs, o.disp12_max_diff, 0,
                                         o.uniqueness_ratio, o.speckle_window, 2, cv::StereoSGBM::MODE_SGBM_3WAY);
      try {
        sgbm->compute(l, r, *disp);
        return true;
      } catch (const cv::Exception& e) {
        LogWarning("dense: pair {}-{}: StereoSGBM failed: {}", A.image->name, B.image->name, e.what());
        return false;
      }
    };
    size_t matched = 0;
    // One match: left pixel (xl, y) with disparity d (matching frame, transposed when vertical); `sample_x`
    // is the column of the disparity map it came from, which decides whether it also becomes a candidate.
    auto add_match = [&](double xl, int y, double d, int sample_x) {
      const double xr = xl - d;
      if (xl < 0 || xl > match_width - 1 || xr < 0 || xr > match_width - 1 ||
          !lmask.at<uint8_t>(y, static_cast<int>(xl)) ||
          !rmask.at<uint8_t>(y, static_cast<int>(xr)))
        return;
      const double x = xl;
      // rectified pixel coordinates (untransposed)
      Eigen::Vector2d pl(x, y), pr(xr, y);
      if (vertical) {
        pl = {static_cast<double>(y), static_cast<double>(x)};
        pr = {static_cast<double>(y), xr};
      }
      const Eigen::Vector3d rayl_rect((pl.x() - pcx) / f, (pl.y() - pcy) / f, 1.0);
      const Eigen::Vector3d rayr_rect((pr.x() - pcx) / f, (pr.y() - pcy) / f, 1.0);
      const Eigen::Vector3d rayl_cam = RL.transpose() * rayl_rect, rayr_cam = RR.transpose() * rayr_rect;
      const Eigen::Vector3d dl = (L.R.transpose() * rayl_cam).normalized(), dr = (Rv.R.transpose() * rayr_cam).normalized();
      const double c = dl.dot(dr);
      if (c > min_cos) return;
      // closest points of the two rays
      const Eigen::Vector3d w0 = L.center - Rv.center;
      const double bq = dl.dot(dr), dq = dl.dot(w0), eq = dr.dot(w0);
      const double den = 1 - bq * bq;
      if (den < 1e-12) return;
      const double sl = (bq * eq - dq) / den, sr = (eq - bq * dq) / den;
      if (sl <= 0 || sr <= 0) return;
      const Eigen::Vector3d ql = L.center + sl * dl, qr = Rv.center + sr * dr;
      const Eigen::Vector3d X = 0.5 * (ql + qr);
      const double zl = (L.R * (X - L.center)).z(), zr = (Rv.R * (X - Rv.center)).z();
      if (zl <= 0 || zr <= 0) return;
      if ((ql - qr).norm() > o.max_ray_distance_px * zl / L.scaled.fx) return;
      const Eigen::Vector2d full_l = L.image->camera.Project(rayl_cam), full_r = Rv.image->camera.Project(rayr_cam);
      if (!full_l.allFinite() || !full_r.allFinite()) return;
      const Eigen::Vector2d sc_l = (full_l.array() + 0.5) * o.downscale - 0.5;
      const Eigen::Vector2d sc_r = (full_r.array() + 0.5) * o.downscale - 0.5;
      Splat(&L.depth, sc_l, static_cast<float>(zl));
      Splat(&Rv.depth, sc_r, static_cast<float>(zr));
      ++matched;
      // Candidates: every sample_step_px-th pixel at the network's typical depth, denser where the ground is
      // farther (the far field of oblique photos, whose pixels each cover several nadir pixels of ground),
      // sparser where it is closer, so that candidates are spread about evenly over the ground.
      const int step = std::max(1, static_cast<int>(std::lround(o.sample_step_px * network_depth / zl)));
      if (sample_x % step != 0 || y % step != 0) return;
      Candidate cd;
      const Eigen::Vector3d loc = frame.ToLocal(X);
      for (int k = 0; k < 3; ++k) cd.xyz[k] = static_cast<float>(loc[k]);
      cd.a = il;
      cd.b = ir;
      cd.pa[0] = static_cast<float>(full_l.x());
      cd.pa[1] = static_cast<float>(full_l.y());
      cd.pb[0] = static_cast<float>(full_r.x());
      cd.pb[1] = static_cast<float>(full_r.y());
      const int u = std::clamp(static_cast<int>(std::lround(sc_l.x())), 0, L.colour.cols - 1);
      const int v = std::clamp(static_cast<int>(std::lround(sc_l.y())), 0, L.colour.rows - 1);
      const cv::Vec3b bgr = L.colour.at<cv::Vec3b>(v, u);
      cd.rgb[0] = bgr[2];
      cd.rgb[1] = bgr[1];
      cd.rgb[2] = bgr[0];
      cands.push_back(cd);
    };
    dp.plane_prior = use_plane;
    if (use_plane) {
      // Warp the right image by the plane: W(x, y) = right(x - dp(x, y), y). SGBM then finds the residual e'
      // with left(x) ~ W(x - e'), and the disparity is d = dp(x, y) + e' (1 - a).
      const double k = 1 - pa;
      cv::Mat mapx(right.size(), CV_32F), mapy(right.size(), CV_32F);
      for (int y = 0; y < right.rows; ++y)
        for (int x = 0; x < right.cols; ++x) {
          mapx.at<float>(y, x) = static_cast<float>(x - (pa * x + pb * y + pc));
          mapy.at<float>(y, x) = static_cast<float>(y);
        }
      cv::Mat warped;
      cv::remap(right, warped, mapx, mapy, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
      const int min_disp = static_cast<int>(std::floor(e_lo / k));
      const int num_disp = std::max(16, static_cast<int>(std::ceil((e_hi - e_lo) / k / 16.0)) * 16);
      // SGBM leaves the first min_disp + num_disp columns without disparity: pad them on the left.
      const int pad = std::max(0, min_disp + num_disp);
      if (num_disp > 16 * 40 || num_disp >= match_width + pad - o.block_size) {
        LogWarning("dense: pair {}-{} skipped: residual disparity range {:.0f}..{:.0f} px does not fit the {} px image",
                   A.image->name, B.image->name, e_lo, e_hi, match_width);
        progress.Increment();
        continue;
      }
      cv::Mat lp, wp, disp16;
      cv::copyMakeBorder(left, lp, 0, 0, pad, 0, cv::BORDER_CONSTANT, 0);
      cv::copyMakeBorder(warped, wp, 0, 0, pad, 0, cv::BORDER_CONSTANT, 0);
      if (!run_sgbm(min_disp, num_disp, lp, wp, &disp16)) {
        progress.Increment();
        continue;
      }
      for (int y = 0; y < disp16.rows; ++y) {
        const short* drow = disp16.ptr<short>(y);
        for (int xs = pad; xs < disp16.cols; ++xs) {
          const short d16 = drow[xs];
          if (d16 < min_disp * 16) continue;  // invalid
          const int x = xs - pad;
          add_match(x, y, pa * x + pb * y + pc + d16 / 16.0 * k, x);
        }
      }
    } else {
      // The right image is matched shifted by `shift` columns (the smallest expected disparity): SGBM then
      // searches 0..num_disp and leaves only num_disp columns without disparity (filled by the mirrored pass
      // below), so wide-baseline pairs whose overlap is a narrow band of each image can be matched too.
      const int shift = std::clamp(static_cast<int>(std::floor(dmin)), 0, match_width - 1);
      const int num_disp = std::max(16, static_cast<int>(std::ceil((dmax - shift) / 16.0)) * 16);
      const int shifted_width = match_width - shift;
      // OpenCV 4.6 SGBM aborts (an exception thrown during cleanup -> std::terminate) when the disparity range
      // does not fit the image: check the range against the matched dimension first.
      if (num_disp > 16 * 40 || num_disp >= shifted_width - o.block_size) {
        LogWarning("dense: pair {}-{} skipped: disparity range {:.0f}..{:.0f} px does not fit the {} px image",
                   A.image->name, B.image->name, dmin, dmax, match_width);
        progress.Increment();
        continue;
      }
      const cv::Mat left_s = left.colRange(shift, match_width).clone(), right_s = right.colRange(0, shifted_width).clone();
      cv::Mat disp16;  // of left_s: left column x + shift, disparity d + shift
      if (!run_sgbm(0, num_disp, left_s, right_s, &disp16)) {
        progress.Increment();
        continue;
      }
      for (int y = 0; y < disp16.rows; ++y) {
        const short* drow = disp16.ptr<short>(y);
        for (int xs = 0; xs < disp16.cols; ++xs) {
          const short d16 = drow[xs];
          if (d16 < 0) continue;  // invalid (SGBM marks them below the minimum disparity)
          const int x = xs + shift;
          add_match(x, y, d16 / 16.0 + shift, x);
        }
      }
      // SGBM leaves the first num_disp columns of the (shifted) left image without disparity; their matches
      // lie in the first columns of the right image. Matching the mirrored pair (right image as the left one)
      // recovers that band, which otherwise is a hole along the edge of every pair's overlap.
      {
        cv::Mat fl, fr, disp_mirror;
        cv::flip(right_s, fl, 1);
        cv::flip(left_s, fr, 1);
        const bool ok = run_sgbm(0, num_disp, fl, fr, &disp_mirror);
        for (int y = 0; ok && y < disp_mirror.rows; ++y) {
          const short* drow = disp_mirror.ptr<short>(y);
          for (int xm = 0; xm < disp_mirror.cols; ++xm) {
            const short d16 = drow[xm];
            if (d16 < 0) continue;
            const int xr = disp_mirror.cols - 1 - xm;  // right_s column = right column
            const double d = d16 / 16.0 + shift, xl = xr + d;
            if (xl - shift >= num_disp) continue;  // the direct pass has this pixel
            add_match(xl, y, d, xr);
          }
        }
      }
    }
    dp.matched_pixels = matched;
    dp.seconds = pt.Seconds();
    rep.pairs.push_back(dp);
    progress.Increment();
  }
  progress.Finish();
  rep.candidate_points = cands.size();
  rep.seconds_matching = timer.Seconds();
  Timer ft;

  // ---- pass 2: third-view consistency and voxel fusion
  // Voxel fusion: the mean of the consistent candidates in a voxel, seen by the union of their views; the
  // observations are the projections of that point into those original (distorted, full-resolution) images.
  struct VoxelEntry {
    double x = 0, y = 0, z = 0, r = 0, g = 0, b = 0;
    int count = 0;
    std::vector<int> views;
  };
  std::unordered_map<int64_t, VoxelEntry> voxels;
  voxels.reserve(cands.size() / 4 + 16);
  auto key_of = [&](const float* p) {
    const int64_t ix = static_cast<int64_t>(std::floor(p[0] / rep.voxel_m)) + (1 << 20);
    const int64_t iy = static_cast<int64_t>(std::floor(p[1] / rep.voxel_m)) + (1 << 20);
    const int64_t iz = static_cast<int64_t>(std::floor(p[2] / rep.voxel_m)) + (1 << 20);
    return (ix << 42) | (iy << 21) | iz;
  };
  std::vector<int> agreeing;
  for (size_t ci = 0; ci < cands.size(); ++ci) {
    const Candidate& cd = cands[ci];
    const Eigen::Vector3d X = frame.ToWorld(Eigen::Vector3d(cd.xyz[0], cd.xyz[1], cd.xyz[2]));
    agreeing.clear();
    int disagree = 0;
    for (int k : used) {
      if (k == cd.a || k == cd.b) continue;
      const View& V = views[k];
      const Eigen::Vector3d pc = V.R * (X - V.center);
      if (pc.z() <= 0) continue;
      const Eigen::Vector2d full = V.image->camera.Project(pc);
      if (!full.allFinite() || !V.image->camera.IsInImage(full)) continue;
      const Eigen::Vector2d sc = (full.array() + 0.5) * o.downscale - 0.5;
      const int u = static_cast<int>(std::lround(sc.x())), v = static_cast<int>(std::lround(sc.y()));
      if (u < 0 || v < 0 || u >= V.depth.cols || v >= V.depth.rows) continue;
      const float dk = V.depth.at<float>(v, u);
      if (dk <= 0) continue;
      if (std::fabs(pc.z() - dk) / pc.z() < o.consistency_rel)
        agreeing.push_back(k);
      else
        ++disagree;
    }
    if (disagree > 0 && static_cast<int>(agreeing.size()) < o.min_agreeing_views) {
      ++rep.rejected_inconsistent;
      continue;
    }
    VoxelEntry& e = voxels[key_of(cd.xyz)];
    e.x += cd.xyz[0];
    e.y += cd.xyz[1];
    e.z += cd.xyz[2];
    e.r += cd.rgb[0];
    e.g += cd.rgb[1];
    e.b += cd.rgb[2];
    ++e.count;
    agreeing.push_back(cd.a);
    agreeing.push_back(cd.b);
    for (int k : agreeing)
      if (std::find(e.views.begin(), e.views.end(), k) == e.views.end()) e.views.push_back(k);
  }
  std::vector<std::pair<int64_t, VoxelEntry*>> ordered;
  ordered.reserve(voxels.size());
  for (auto& [k, e] : voxels) ordered.emplace_back(k, &e);
  std::sort(ordered.begin(), ordered.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  PointCloud cloud;
  cloud.Reserve(ordered.size());
  cloud.rgb.reserve(ordered.size());
  cloud.observations.reserve(ordered.size());
  for (const auto& [k, e] : ordered) {
    const Eigen::Vector3d X = frame.ToWorld(Eigen::Vector3d(e->x, e->y, e->z) / e->count);
    std::vector<Observation> obs;
    std::sort(e->views.begin(), e->views.end());
    for (int vi : e->views) {
      const View& V = views[vi];
      const Eigen::Vector3d pc = V.R * (X - V.center);
      if (pc.z() <= 0) continue;
      const Eigen::Vector2d px = V.image->camera.Project(pc);
      if (!px.allFinite() || !V.image->camera.IsInImage(px)) continue;
      obs.push_back({V.image->image_id, static_cast<float>(px.x()), static_cast<float>(px.y())});
    }
    if (obs.size() < 2) continue;
    cloud.xyz.push_back(X);
    cloud.rgb.push_back(Rgb(static_cast<uint8_t>(std::lround(e->r / e->count)),
                            static_cast<uint8_t>(std::lround(e->g / e->count)),
                            static_cast<uint8_t>(std::lround(e->b / e->count))));
    cloud.observations.push_back(std::move(obs));
  }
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
