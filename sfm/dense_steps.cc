#include "sfm/dense_steps.h"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/stats.h"

namespace rivermetry::dense_internal {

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

namespace {

cv::Mat CvK(const Camera& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, c.skew, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}
cv::Mat CvD(const Camera& c) { return (cv::Mat_<double>(1, 5) << c.k1, c.k2, c.p1, c.p2, c.k3); }

}  // namespace

std::vector<View> MakeViews(const CameraNetwork& network, double downscale) {
  std::vector<View> views(network.images.size());
  for (size_t i = 0; i < views.size(); ++i) {
    View& v = views[i];
    v.image = &network.images[i];
    v.scaled = Scaled(v.image->camera, downscale);
    v.R = v.image->cam_from_world.R();
    v.center = CameraCenterInWorld(v.image->cam_from_world);
  }
  return views;
}

void AddSparsePoints(const ColmapModel& sparse, std::vector<View>* views) {
  std::map<int32_t, int> index_of;
  for (size_t i = 0; i < views->size(); ++i) index_of[(*views)[i].image->image_id] = static_cast<int>(i);
  for (const auto& [pid, p] : sparse.points3d)
    for (const auto& t : p.track) {
      const auto it = index_of.find(static_cast<int32_t>(t.image_id));
      if (it == index_of.end()) continue;
      View& v = (*views)[it->second];
      v.sparse_ids.insert(pid);
      const double z = (v.R * (p.xyz - v.center)).z();
      if (z > 0) v.depths.push_back(z);
    }
  for (auto& v : *views) v.median_depth = v.depths.empty() ? 0.0 : Median(v.depths);
}

SparseStatistics SparseDepthStatistics(const std::vector<View>& views) {
  std::vector<double> gsds, median_depths;
  for (const auto& v : views)
    if (v.median_depth > 0) {
      gsds.push_back(v.median_depth / v.image->camera.fx);
      median_depths.push_back(v.median_depth);
    }
  SparseStatistics s;
  s.median_gsd_m = Median(gsds);
  s.network_depth_m = Median(median_depths);
  return s;
}

double AxisAngleDeg(const View& a, const View& b) {
  const double c = a.R.row(2).dot(b.R.row(2));
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / kPi;
}

std::map<std::pair<int, int>, PairChoice> SelectPairs(const std::vector<View>& views, const DenseOptions& o) {
  const int n = static_cast<int>(views.size());
  std::map<std::pair<int, int>, PairChoice> pairs;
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
      if (ratio <= o.same_direction_max_baseline_ratio &&
          AxisAngleDeg(views[i], views[j]) < o.same_direction_max_angle_deg && shared > std::get<2>(same_direction))
        same_direction = {double(shared), j, shared, ratio};
    }
    std::sort(cand.begin(), cand.end(), [](const auto& a, const auto& b) { return std::get<0>(a) > std::get<0>(b); });
    if (static_cast<int>(cand.size()) > o.pairs_per_image) cand.resize(o.pairs_per_image);
    // An image whose partners all look in other directions (an oblique photo among nadir ones) also gets
    // its best partner looking the same way: only such a pair sees the ground the oblique photos add.
    const bool has_same_direction = std::any_of(cand.begin(), cand.end(), [&](const auto& c) {
      return AxisAngleDeg(views[i], views[std::get<1>(c)]) < o.same_direction_max_angle_deg;
    });
    if (!has_same_direction && std::get<1>(same_direction) >= 0) cand.push_back(same_direction);
    for (const auto& c : cand) {
      const int j = std::get<1>(c);
      pairs.emplace(std::make_pair(std::min(i, j), std::max(i, j)), PairChoice{std::get<2>(c), std::get<3>(c)});
    }
  }
  return pairs;
}

void LoadPairImages(const std::set<int>& used, const std::string& images_dir, double downscale,
                    std::vector<View>* views) {
  for (int i : used) {
    View& v = (*views)[i];
    const std::string path = JoinPath(images_dir, v.image->name);
    cv::Mat im = cv::imread(path, cv::IMREAD_COLOR);
    if (im.empty()) ThrowInput("dense: image {} cannot be read", path);
    if (im.cols != v.image->camera.width || im.rows != v.image->camera.height)
      ThrowInput("dense: image {} is {}x{} but its camera is {}x{}", path, im.cols, im.rows, v.image->camera.width,
                 v.image->camera.height);
    if (downscale < 1)
      cv::resize(im, v.colour, cv::Size(v.scaled.width, v.scaled.height), 0, 0, cv::INTER_AREA);
    else
      v.colour = im;
    cv::cvtColor(v.colour, v.grey, cv::COLOR_BGR2GRAY);
    v.depth = cv::Mat::zeros(v.grey.size(), CV_32F);
  }
}

PairGeometry RectifyPairGeometry(const std::vector<View>& views, int ia, int ib) {
  const View& A = views[ia];
  const View& B = views[ib];
  PairGeometry g;
  const Eigen::Matrix3d Rrel = B.R * A.R.transpose();
  const Eigen::Vector3d Trel = B.image->cam_from_world.translation - Rrel * A.image->cam_from_world.translation;
  cv::Mat R, T, Q;
  cv::eigen2cv(Rrel, R);
  cv::eigen2cv(Trel, T);
  g.size = cv::Size(A.scaled.width, A.scaled.height);
  cv::stereoRectify(CvK(A.scaled), CvD(A.scaled), CvK(B.scaled), CvD(B.scaled), g.size, R, T, g.R1, g.R2, g.P1,
                    g.P2, Q, cv::CALIB_ZERO_DISPARITY, 1.0, g.size);
  g.f = g.P1.at<double>(0, 0);
  g.pcx = g.P1.at<double>(0, 2);
  g.pcy = g.P1.at<double>(1, 2);
  const double tx = g.P2.at<double>(0, 3), ty = g.P2.at<double>(1, 3);
  g.vertical = std::fabs(ty) > std::fabs(tx);
  g.standard = g.vertical ? ty < 0 : tx < 0;  // camera A is the "left" (or "upper") image
  // rectified rotations: ray_in_rect = Ri * ray_in_cam
  Eigen::Matrix3d eR1, eR2;
  cv::cv2eigen(g.R1, eR1);
  cv::cv2eigen(g.R2, eR2);
  g.RL = g.standard ? eR1 : eR2;
  g.RR = g.standard ? eR2 : eR1;
  g.il = g.standard ? ia : ib;
  g.ir = g.standard ? ib : ia;
  g.match_width = g.vertical ? g.size.height : g.size.width;
  return g;
}

RectifiedImages RectifyPairImages(const View& A, const View& B, const PairGeometry& g) {
  cv::Mat m1x, m1y, m2x, m2y, ra, rb, mask1, mask2;
  cv::initUndistortRectifyMap(CvK(A.scaled), CvD(A.scaled), g.R1, g.P1, g.size, CV_32FC1, m1x, m1y);
  cv::initUndistortRectifyMap(CvK(B.scaled), CvD(B.scaled), g.R2, g.P2, g.size, CV_32FC1, m2x, m2y);
  cv::remap(A.grey, ra, m1x, m1y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  cv::remap(B.grey, rb, m2x, m2y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  const cv::Mat ones = cv::Mat(g.size, CV_8U, cv::Scalar(255));
  cv::remap(ones, mask1, m1x, m1y, cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
  cv::remap(ones, mask2, m2x, m2y, cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
  RectifiedImages im;
  im.left = g.standard ? ra : rb;
  im.right = g.standard ? rb : ra;
  im.lmask = g.standard ? mask1 : mask2;
  im.rmask = g.standard ? mask2 : mask1;
  if (g.vertical) {
    cv::transpose(im.left, im.left);
    cv::transpose(im.right, im.right);
    cv::transpose(im.lmask, im.lmask);
    cv::transpose(im.rmask, im.rmask);
  }
  return im;
}

std::vector<Seed> SparseSeeds(const std::vector<View>& views, const PairGeometry& g, const ColmapModel& sparse) {
  const View& L = views[g.il];
  const View& Rv = views[g.ir];
  const View& A = g.standard ? L : Rv;
  const View& B = g.standard ? Rv : L;
  std::vector<Seed> seeds;
  for (uint64_t id : A.sparse_ids) {
    if (!B.sparse_ids.count(id)) continue;
    const Eigen::Vector3d& X = sparse.points3d.at(id).xyz;
    const Eigen::Vector3d pl = g.RL * (L.R * (X - L.center)), pr = g.RR * (Rv.R * (X - Rv.center));
    if (pl.z() <= 0 || pr.z() <= 0) continue;
    const Eigen::Vector2d ul(g.f * pl.x() / pl.z() + g.pcx, g.f * pl.y() / pl.z() + g.pcy);
    const Eigen::Vector2d ur(g.f * pr.x() / pr.z() + g.pcx, g.f * pr.y() / pr.z() + g.pcy);
    const Seed sd = g.vertical ? Seed{ul.y(), ul.x(), ul.y() - ur.y()} : Seed{ul.x(), ul.y(), ul.x() - ur.x()};
    if (sd.d <= 0) continue;
    seeds.push_back(sd);
  }
  return seeds;
}

DisparityRange DisparityRangeOfSeeds(const std::vector<Seed>& seeds, const DenseOptions& o) {
  DisparityRange r;
  std::vector<double> ds;
  for (const auto& sd : seeds) ds.push_back(sd.d);
  // Global disparity range, widened by depth_margin in depth.
  r.dmin = OrderStatistic(ds, 0.02) / (1 + o.depth_margin);
  r.dmax = OrderStatistic(ds, 0.98) / (1 - o.depth_margin);
  // Plane prior: disparity of a plane is affine in the rectified pixel, d = a x + b y + c. In an oblique pair
  // the depth, and so the disparity, changes strongly from the top to the bottom of the image while the
  // ground stays close to a plane: matching the residual to the plane needs a much smaller search range.
  if (!(o.plane_prior && seeds.size() >= 10)) return r;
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
    r.pa = abc.x();
    r.pb = abc.y();
    r.pc = abc.z();
    res.clear();
    for (const Seed* sd : used_seeds) res.push_back(sd->d - (r.pa * sd->x + r.pb * sd->y + r.pc));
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
    r.e_lo = OrderStatistic(res, 0.02) - margin;
    r.e_hi = OrderStatistic(res, 0.98) + margin;
    r.use_plane = o.plane_prior && std::fabs(1 - r.pa) > 0.5 && (r.e_hi - r.e_lo) < 0.5 * (r.dmax - r.dmin);
  }
  return r;
}

bool RunSgbm(int min_disp, int num_disp, const cv::Mat& l, const cv::Mat& r, const DenseOptions& o,
             const std::string& pair_label, cv::Mat* disp) {
  const int bs = o.block_size;
  auto sgbm = cv::StereoSGBM::create(min_disp, num_disp, bs, 8 * bs * bs, 32 * bs * bs, o.disp12_max_diff, 0,
                                     o.uniqueness_ratio, o.speckle_window, 2, cv::StereoSGBM::MODE_SGBM_3WAY);
  try {
    sgbm->compute(l, r, *disp);
    return true;
  } catch (const cv::Exception& e) {
    LogWarning("dense: pair {}: StereoSGBM failed: {}", pair_label, e.what());
    return false;
  }
}

MatchStatus MatchPlaneResidual(const RectifiedImages& im, const DisparityRange& rg, int match_width,
                               const DenseOptions& o, const std::string& pair_label, const MatchSink& sink) {
  // Warp the right image by the plane: W(x, y) = right(x - dp(x, y), y). SGBM then finds the residual e'
  // with left(x) ~ W(x - e'), and the disparity is d = dp(x, y) + e' (1 - a).
  const cv::Mat& right = im.right;
  const double pa = rg.pa, pb = rg.pb, pc = rg.pc;
  const double k = 1 - pa;
  cv::Mat mapx(right.size(), CV_32F), mapy(right.size(), CV_32F);
  for (int y = 0; y < right.rows; ++y)
    for (int x = 0; x < right.cols; ++x) {
      mapx.at<float>(y, x) = static_cast<float>(x - (pa * x + pb * y + pc));
      mapy.at<float>(y, x) = static_cast<float>(y);
    }
  cv::Mat warped;
  cv::remap(right, warped, mapx, mapy, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  const int min_disp = static_cast<int>(std::floor(rg.e_lo / k));
  const int num_disp = std::max(16, static_cast<int>(std::ceil((rg.e_hi - rg.e_lo) / k / 16.0)) * 16);
  // SGBM leaves the first min_disp + num_disp columns without disparity: pad them on the left.
  const int pad = std::max(0, min_disp + num_disp);
  if (num_disp > 16 * 40 || num_disp >= match_width + pad - o.block_size) {
    LogWarning("dense: pair {} skipped: residual disparity range {:.0f}..{:.0f} px does not fit the {} px image",
               pair_label, rg.e_lo, rg.e_hi, match_width);
    return MatchStatus::kRangeTooWide;
  }
  cv::Mat lp, wp, disp16;
  cv::copyMakeBorder(im.left, lp, 0, 0, pad, 0, cv::BORDER_CONSTANT, 0);
  cv::copyMakeBorder(warped, wp, 0, 0, pad, 0, cv::BORDER_CONSTANT, 0);
  if (!RunSgbm(min_disp, num_disp, lp, wp, o, pair_label, &disp16)) return MatchStatus::kSgbmFailed;
  for (int y = 0; y < disp16.rows; ++y) {
    const short* drow = disp16.ptr<short>(y);
    for (int xs = pad; xs < disp16.cols; ++xs) {
      const short d16 = drow[xs];
      if (d16 < min_disp * 16) continue;  // invalid
      const int x = xs - pad;
      sink(x, y, pa * x + pb * y + pc + d16 / 16.0 * k, x);
    }
  }
  return MatchStatus::kMatched;
}

MatchStatus MatchShifted(const RectifiedImages& im, const DisparityRange& rg, int match_width, const DenseOptions& o,
                         const std::string& pair_label, const MatchSink& sink) {
  // The right image is matched shifted by `shift` columns (the smallest expected disparity): SGBM then
  // searches 0..num_disp and leaves only num_disp columns without disparity (filled by the mirrored pass
  // below), so wide-baseline pairs whose overlap is a narrow band of each image can be matched too.
  const int shift = std::clamp(static_cast<int>(std::floor(rg.dmin)), 0, match_width - 1);
  const int num_disp = std::max(16, static_cast<int>(std::ceil((rg.dmax - shift) / 16.0)) * 16);
  const int shifted_width = match_width - shift;
  // OpenCV 4.6 SGBM aborts (an exception thrown during cleanup -> std::terminate) when the disparity range
  // does not fit the image: check the range against the matched dimension first.
  if (num_disp > 16 * 40 || num_disp >= shifted_width - o.block_size) {
    LogWarning("dense: pair {} skipped: disparity range {:.0f}..{:.0f} px does not fit the {} px image", pair_label,
               rg.dmin, rg.dmax, match_width);
    return MatchStatus::kRangeTooWide;
  }
  const cv::Mat left_s = im.left.colRange(shift, match_width).clone();
  const cv::Mat right_s = im.right.colRange(0, shifted_width).clone();
  cv::Mat disp16;  // of left_s: left column x + shift, disparity d + shift
  if (!RunSgbm(0, num_disp, left_s, right_s, o, pair_label, &disp16)) return MatchStatus::kSgbmFailed;
  for (int y = 0; y < disp16.rows; ++y) {
    const short* drow = disp16.ptr<short>(y);
    for (int xs = 0; xs < disp16.cols; ++xs) {
      const short d16 = drow[xs];
      if (d16 < 0) continue;  // invalid (SGBM marks them below the minimum disparity)
      const int x = xs + shift;
      sink(x, y, d16 / 16.0 + shift, x);
    }
  }
  // SGBM leaves the first num_disp columns of the (shifted) left image without disparity; their matches
  // lie in the first columns of the right image. Matching the mirrored pair (right image as the left one)
  // recovers that band, which otherwise is a hole along the edge of every pair's overlap.
  cv::Mat fl, fr, disp_mirror;
  cv::flip(right_s, fl, 1);
  cv::flip(left_s, fr, 1);
  const bool ok = RunSgbm(0, num_disp, fl, fr, o, pair_label, &disp_mirror);
  for (int y = 0; ok && y < disp_mirror.rows; ++y) {
    const short* drow = disp_mirror.ptr<short>(y);
    for (int xm = 0; xm < disp_mirror.cols; ++xm) {
      const short d16 = drow[xm];
      if (d16 < 0) continue;
      const int xr = disp_mirror.cols - 1 - xm;  // right_s column = right column
      const double d = d16 / 16.0 + shift, xl = xr + d;
      if (xl - shift >= num_disp) continue;  // the direct pass has this pixel
      sink(xl, y, d, xr);
    }
  }
  return MatchStatus::kMatched;
}

bool TriangulateMatch(const View& L, const View& Rv, const PairGeometry& g, const Eigen::Vector2d& pl,
                      const Eigen::Vector2d& pr, double min_cos, double max_ray_distance_px, TriangulatedMatch* out) {
  const Eigen::Vector3d rayl_rect((pl.x() - g.pcx) / g.f, (pl.y() - g.pcy) / g.f, 1.0);
  const Eigen::Vector3d rayr_rect((pr.x() - g.pcx) / g.f, (pr.y() - g.pcy) / g.f, 1.0);
  const Eigen::Vector3d rayl_cam = g.RL.transpose() * rayl_rect, rayr_cam = g.RR.transpose() * rayr_rect;
  const Eigen::Vector3d dl = (L.R.transpose() * rayl_cam).normalized(), dr = (Rv.R.transpose() * rayr_cam).normalized();
  const double c = dl.dot(dr);
  if (c > min_cos) return false;
  // closest points of the two rays
  const Eigen::Vector3d w0 = L.center - Rv.center;
  const double bq = dl.dot(dr), dq = dl.dot(w0), eq = dr.dot(w0);
  const double den = 1 - bq * bq;
  if (den < 1e-12) return false;
  const double sl = (bq * eq - dq) / den, sr = (eq - bq * dq) / den;
  if (sl <= 0 || sr <= 0) return false;
  const Eigen::Vector3d ql = L.center + sl * dl, qr = Rv.center + sr * dr;
  const Eigen::Vector3d X = 0.5 * (ql + qr);
  const double zl = (L.R * (X - L.center)).z(), zr = (Rv.R * (X - Rv.center)).z();
  if (zl <= 0 || zr <= 0) return false;
  if ((ql - qr).norm() > max_ray_distance_px * zl / L.scaled.fx) return false;
  const Eigen::Vector2d full_l = L.image->camera.Project(rayl_cam), full_r = Rv.image->camera.Project(rayr_cam);
  if (!full_l.allFinite() || !full_r.allFinite()) return false;
  *out = {X, zl, zr, full_l, full_r};
  return true;
}

void Splat(cv::Mat* depth, const Eigen::Vector2d& px_scaled, float z) {
  const int u = static_cast<int>(std::lround(px_scaled.x())), v = static_cast<int>(std::lround(px_scaled.y()));
  if (u < 0 || v < 0 || u >= depth->cols || v >= depth->rows) return;
  float& d = depth->at<float>(v, u);
  if (d == 0 || z < d) d = z;
}

int CandidateStep(int sample_step_px, double network_depth_m, double depth_m) {
  return std::max(1, static_cast<int>(std::lround(sample_step_px * network_depth_m / depth_m)));
}

void PairMatchCollector::Add(double xl, int y, double d, int sample_x) {
  const PairGeometry& g = *geometry;
  const DenseOptions& o = *options;
  View& L = *left;
  View& Rv = *right;
  const double xr = xl - d;
  if (xl < 0 || xl > g.match_width - 1 || xr < 0 || xr > g.match_width - 1 ||
      !images->lmask.at<uint8_t>(y, static_cast<int>(xl)) || !images->rmask.at<uint8_t>(y, static_cast<int>(xr)))
    return;
  const double x = xl;
  // rectified pixel coordinates (untransposed)
  Eigen::Vector2d pl(x, y), pr(xr, y);
  if (g.vertical) {
    pl = {static_cast<double>(y), static_cast<double>(x)};
    pr = {static_cast<double>(y), xr};
  }
  TriangulatedMatch t;
  if (!TriangulateMatch(L, Rv, g, pl, pr, min_cos, o.max_ray_distance_px, &t)) return;
  const Eigen::Vector2d sc_l = (t.pixel_l.array() + 0.5) * o.downscale - 0.5;
  const Eigen::Vector2d sc_r = (t.pixel_r.array() + 0.5) * o.downscale - 0.5;
  Splat(&L.depth, sc_l, static_cast<float>(t.depth_l));
  Splat(&Rv.depth, sc_r, static_cast<float>(t.depth_r));
  ++matched;
  // Candidates: every sample_step_px-th pixel at the network's typical depth, denser where the ground is
  // farther (the far field of oblique photos, whose pixels each cover several nadir pixels of ground),
  // sparser where it is closer, so that candidates are spread about evenly over the ground.
  const int step = CandidateStep(o.sample_step_px, network_depth_m, t.depth_l);
  if (sample_x % step != 0 || y % step != 0) return;
  Candidate cd;
  const Eigen::Vector3d loc = frame->ToLocal(t.point_in_world);
  for (int k = 0; k < 3; ++k) cd.xyz[k] = static_cast<float>(loc[k]);
  cd.a = g.il;
  cd.b = g.ir;
  cd.pa[0] = static_cast<float>(t.pixel_l.x());
  cd.pa[1] = static_cast<float>(t.pixel_l.y());
  cd.pb[0] = static_cast<float>(t.pixel_r.x());
  cd.pb[1] = static_cast<float>(t.pixel_r.y());
  const int u = std::clamp(static_cast<int>(std::lround(sc_l.x())), 0, L.colour.cols - 1);
  const int v = std::clamp(static_cast<int>(std::lround(sc_l.y())), 0, L.colour.rows - 1);
  const cv::Vec3b bgr = L.colour.at<cv::Vec3b>(v, u);
  cd.rgb[0] = bgr[2];
  cd.rgb[1] = bgr[1];
  cd.rgb[2] = bgr[0];
  candidates->push_back(cd);
}

PairOutcome MatchPair(std::vector<View>* views, int ia, int ib, const ColmapModel& sparse, const LocalFrame& frame,
                      double network_depth_m, const DenseOptions& o, DensePair* dp,
                      std::vector<Candidate>* candidates) {
  View& A = (*views)[ia];
  View& B = (*views)[ib];
  if (B.scaled.width != A.scaled.width || B.scaled.height != A.scaled.height) {
    LogWarning("dense: pair {}-{} skipped: different image sizes", A.image->name, B.image->name);
    return PairOutcome::kDifferentSizes;
  }
  const std::string label = A.image->name + "-" + B.image->name;
  const PairGeometry g = RectifyPairGeometry(*views, ia, ib);
  const RectifiedImages im = RectifyPairImages(A, B, g);
  const std::vector<Seed> seeds = SparseSeeds(*views, g, sparse);
  if (seeds.size() < 3) {
    LogWarning("dense: pair {} skipped: fewer than 3 shared sparse points in front of the cameras", label);
    return PairOutcome::kSkipped;
  }
  const DisparityRange range = DisparityRangeOfSeeds(seeds, o);
  PairMatchCollector c;
  c.left = &(*views)[g.il];
  c.right = &(*views)[g.ir];
  c.geometry = &g;
  c.images = &im;
  c.frame = &frame;
  c.options = &o;
  c.min_cos = std::cos(o.min_ray_angle_deg * kPi / 180.0);
  c.network_depth_m = network_depth_m;
  c.candidates = candidates;
  const MatchSink sink = [&c](double xl, int y, double d, int sample_x) { c.Add(xl, y, d, sample_x); };
  dp->plane_prior = range.use_plane;
  const MatchStatus status = range.use_plane ? MatchPlaneResidual(im, range, g.match_width, o, label, sink)
                                             : MatchShifted(im, range, g.match_width, o, label, sink);
  if (status != MatchStatus::kMatched) return PairOutcome::kSkipped;
  dp->matched_pixels = c.matched;
  return PairOutcome::kMatched;
}

int ThirdViewVotes(const Candidate& cd, const Eigen::Vector3d& X, const std::vector<View>& views,
                   const std::set<int>& used, const DenseOptions& o, std::vector<int>* agreeing) {
  agreeing->clear();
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
      agreeing->push_back(k);
    else
      ++disagree;
  }
  return disagree;
}

int64_t VoxelKey(const float* p, double voxel_m) {
  const int64_t ix = static_cast<int64_t>(std::floor(p[0] / voxel_m)) + (1 << 20);
  const int64_t iy = static_cast<int64_t>(std::floor(p[1] / voxel_m)) + (1 << 20);
  const int64_t iz = static_cast<int64_t>(std::floor(p[2] / voxel_m)) + (1 << 20);
  return (ix << 42) | (iy << 21) | iz;
}

std::unordered_map<int64_t, VoxelEntry> FuseCandidates(const std::vector<Candidate>& cands,
                                                       const std::vector<View>& views, const std::set<int>& used,
                                                       const LocalFrame& frame, double voxel_m,
                                                       const DenseOptions& o, size_t* rejected) {
  std::unordered_map<int64_t, VoxelEntry> voxels;
  voxels.reserve(cands.size() / 4 + 16);
  std::vector<int> agreeing;
  for (size_t ci = 0; ci < cands.size(); ++ci) {
    const Candidate& cd = cands[ci];
    const Eigen::Vector3d X = frame.ToWorld(Eigen::Vector3d(cd.xyz[0], cd.xyz[1], cd.xyz[2]));
    const int disagree = ThirdViewVotes(cd, X, views, used, o, &agreeing);
    if (disagree > 0 && static_cast<int>(agreeing.size()) < o.min_agreeing_views) {
      ++*rejected;
      continue;
    }
    VoxelEntry& e = voxels[VoxelKey(cd.xyz, voxel_m)];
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
  return voxels;
}

PointCloud CloudFromVoxels(std::unordered_map<int64_t, VoxelEntry>* voxels, const std::vector<View>& views,
                           const LocalFrame& frame) {
  std::vector<std::pair<int64_t, VoxelEntry*>> ordered;
  ordered.reserve(voxels->size());
  for (auto& [k, e] : *voxels) ordered.emplace_back(k, &e);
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
  return cloud;
}

}  // namespace rivermetry::dense_internal
