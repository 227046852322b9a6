#include "sfm/calibration.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <optional>
#include <regex>
#include <set>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/config.h"
#include "core/constants.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/options.h"
#include "core/stats.h"

namespace rivermetry {

std::string DistortionTermsName(DistortionTerms terms) {
  switch (terms) {
    case DistortionTerms::kK1K2: return "k1k2";
    case DistortionTerms::kK1K2P1P2: return "k1k2p1p2";
    case DistortionTerms::kK1K2P1P2K3: return "k1k2p1p2k3";
  }
  return "?";
}

DistortionTerms ParseDistortionTerms(const std::string& name) {
  if (name == "k1k2") return DistortionTerms::kK1K2;
  if (name == "k1k2p1p2") return DistortionTerms::kK1K2P1P2;
  if (name == "k1k2p1p2k3") return DistortionTerms::kK1K2P1P2K3;
  ThrowInput("invalid distortion terms '{}' (expected k1k2, k1k2p1p2 or k1k2p1p2k3)", name);
}

std::string BoardModelName(BoardModel model) {
  return model == BoardModel::kDeformable ? "deformable" : "flat";
}

BoardModel ParseBoardModel(const std::string& name) {
  if (name == "flat") return BoardModel::kFlat;
  if (name == "deformable") return BoardModel::kDeformable;
  ThrowInput("invalid board model '{}' (expected flat or deformable)", name);
}

void CalibrationOptions::Check() const {
  RM_CHECK_OPTION(pattern_cols >= 3 && pattern_cols <= 100, "pattern_cols", pattern_cols);
  RM_CHECK_OPTION(pattern_rows >= 3 && pattern_rows <= 100, "pattern_rows", pattern_rows);
  RM_CHECK_OPTION(std::isfinite(square_size_m) && square_size_m > 0, "square_size_m", square_size_m);
  RM_CHECK_OPTION(frame_step >= 1, "frame_step", frame_step);
  RM_CHECK_OPTION(max_examined_frames >= 0, "max_examined_frames", max_examined_frames);
  RM_CHECK_OPTION(detect_max_side_px == 0 || detect_max_side_px >= 160, "detect_max_side_px", detect_max_side_px);
  RM_CHECK_OPTION(min_relative_sharpness >= 0 && min_relative_sharpness < 1, "min_relative_sharpness",
                  min_relative_sharpness);
  RM_CHECK_OPTION(max_tilt_deg > 0 && max_tilt_deg <= 90, "max_tilt_deg", max_tilt_deg);
  RM_CHECK_OPTION(duplicate_motion_px >= 0, "duplicate_motion_px", duplicate_motion_px);
  RM_CHECK_OPTION(coverage_grid_cols >= 1 && coverage_grid_cols <= 200, "coverage_grid_cols", coverage_grid_cols);
  RM_CHECK_OPTION(coverage_grid_rows >= 1 && coverage_grid_rows <= 200, "coverage_grid_rows", coverage_grid_rows);
  RM_CHECK_OPTION(keep_fraction > 0 && keep_fraction <= 1, "keep_fraction", keep_fraction);
  RM_CHECK_OPTION(min_views >= 3, "min_views", min_views);
  RM_CHECK_OPTION(max_views >= min_views, "max_views", max_views);
  RM_CHECK_OPTION(outlier_view_factor > 1, "outlier_view_factor", outlier_view_factor);
  RM_CHECK_OPTION(outlier_view_min_px >= 0, "outlier_view_min_px", outlier_view_min_px);
  RM_CHECK_OPTION(max_outlier_rounds >= 0, "max_outlier_rounds", max_outlier_rounds);
  RM_CHECK_OPTION(min_normal_spread_deg >= 0 && min_normal_spread_deg < 90, "min_normal_spread_deg",
                  min_normal_spread_deg);
  RM_CHECK_OPTION(max_relative_focal_sigma > 0, "max_relative_focal_sigma", max_relative_focal_sigma);
  RM_CHECK_OPTION(flatness_warning_ratio > 1, "flatness_warning_ratio", flatness_warning_ratio);
  if (board_model == BoardModel::kDeformable && (pattern_cols + pattern_rows) % 2 == 0)
    ThrowInput("board model 'deformable' needs a pattern whose colouring differs under a half turn (inner corners "
               "COLSxROWS with COLS + ROWS odd, e.g. 9x6); {}x{} is symmetric, so corner 0 could be either end of "
               "the board",
               pattern_cols, pattern_rows);
}

void CalibrationOutputOptions::Check() const {
  RM_CHECK_OPTION(std::isfinite(sensor_width_mm) && sensor_width_mm >= 0, "sensor_width_mm", sensor_width_mm);
  RM_CHECK_OPTION(std::isfinite(sensor_height_mm) && sensor_height_mm >= 0, "sensor_height_mm", sensor_height_mm);
  RM_CHECK_OPTION((sensor_width_mm > 0) == (sensor_height_mm > 0), "sensor_height_mm (give both or neither)",
                  sensor_height_mm);
  RM_CHECK_OPTION(std::isfinite(r0_mm) && r0_mm >= 0, "r0_mm", r0_mm);
}

// ------------------------------------------------------------------------------------------ detection
bool DetectChessboard(const cv::Mat& gray, const CalibrationOptions& o, CalibrationView* view) {
  RM_CHECK(gray.type() == CV_8UC1 && !gray.empty());
  const cv::Size pattern(o.pattern_cols, o.pattern_rows);
  const size_t n = size_t(o.pattern_cols) * size_t(o.pattern_rows);
  const int long_side = std::max(gray.cols, gray.rows);
  double scale = 1.0;
  cv::Mat small = gray;
  if (o.detect_max_side_px > 0 && long_side > o.detect_max_side_px) {
    scale = double(o.detect_max_side_px) / long_side;
    cv::resize(gray, small, cv::Size(), scale, scale, cv::INTER_AREA);
  }
  std::vector<cv::Point2f> corners;
  const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK;
  if (!cv::findChessboardCorners(small, pattern, corners, flags) || corners.size() != n) return false;
  if (scale != 1.0) {
    for (auto& c : corners) {  // pixel-centre convention: centre of the top-left pixel is 0 at both scales
      c.x = float((c.x + 0.5) / scale - 0.5);
      c.y = float((c.y + 0.5) / scale - 0.5);
    }
  }
  // Smallest spacing between neighbouring corners: sets the sub-pixel window.
  double min_spacing = std::numeric_limits<double>::infinity();
  for (int r = 0; r < o.pattern_rows; ++r)
    for (int c = 0; c < o.pattern_cols; ++c) {
      const cv::Point2f p = corners[r * o.pattern_cols + c];
      if (c + 1 < o.pattern_cols) min_spacing = std::min(min_spacing, double(cv::norm(corners[r * o.pattern_cols + c + 1] - p)));
      if (r + 1 < o.pattern_rows) min_spacing = std::min(min_spacing, double(cv::norm(corners[(r + 1) * o.pattern_cols + c] - p)));
    }
  if (!(min_spacing >= 6.0)) return false;  // board too small (or degenerate) for reliable corners
  const int half = std::clamp(int(std::floor(0.35 * min_spacing)), 2, 11);
  std::vector<cv::Point2f> refined = corners;
  cv::cornerSubPix(gray, refined, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
  view->corners_px.resize(n);
  double min_x = 1e300, min_y = 1e300, max_x = -1e300, max_y = -1e300;
  for (size_t i = 0; i < n; ++i) {
    const cv::Point2f& p = refined[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || cv::norm(p - corners[i]) > half + 1.0) return false;
    if (p.x < 0 || p.y < 0 || p.x > gray.cols - 1 || p.y > gray.rows - 1) return false;
    view->corners_px[i] = Eigen::Vector2d(p.x, p.y);
    min_x = std::min(min_x, double(p.x)); max_x = std::max(max_x, double(p.x));
    min_y = std::min(min_y, double(p.y)); max_y = std::max(max_y, double(p.y));
  }
  // Sharpness: variance of the Laplacian inside the board's bounding box (grown by one square).
  const cv::Rect box = cv::Rect(cv::Point(int(min_x - min_spacing), int(min_y - min_spacing)),
                                cv::Point(int(max_x + min_spacing) + 1, int(max_y + min_spacing) + 1)) &
                       cv::Rect(0, 0, gray.cols, gray.rows);
  cv::Mat lap;
  cv::Laplacian(gray(box), lap, CV_64F);
  cv::Scalar mean, stddev;
  cv::meanStdDev(lap, mean, stddev);
  view->sharpness = stddev[0] * stddev[0];
  return true;
}

namespace {

// Mean corner distance between two detections, allowing the 180-degree ordering ambiguity.
double MeanCornerMotion(const CalibrationView& a, const CalibrationView& b) {
  const size_t n = a.corners_px.size();
  double same = 0, flipped = 0;
  for (size_t i = 0; i < n; ++i) {
    same += (a.corners_px[i] - b.corners_px[i]).norm();
    flipped += (a.corners_px[i] - b.corners_px[n - 1 - i]).norm();
  }
  return std::min(same, flipped) / double(n);
}

std::vector<cv::Point3f> BoardPoints(const CalibrationOptions& o) {
  std::vector<cv::Point3f> pts;
  for (int r = 0; r < o.pattern_rows; ++r)
    for (int c = 0; c < o.pattern_cols; ++c)
      pts.emplace_back(float(c * o.square_size_m), float(r * o.square_size_m), 0.f);
  return pts;
}

std::vector<cv::Point2f> ToCv(const std::vector<Eigen::Vector2d>& v) {
  std::vector<cv::Point2f> out;
  out.reserve(v.size());
  for (const auto& p : v) out.emplace_back(float(p.x()), float(p.y()));
  return out;
}

Eigen::Vector3d NormalFromRvec(const cv::Mat& rvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  return Eigen::Vector3d(R.at<double>(0, 2), R.at<double>(1, 2), R.at<double>(2, 2)).normalized();
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * kRadToDeg;
}

double MaxPairwiseAngleDeg(const std::vector<Eigen::Vector3d>& normals) {
  double best = 0;
  for (size_t i = 0; i < normals.size(); ++i)
    for (size_t j = i + 1; j < normals.size(); ++j) best = std::max(best, AngleDeg(normals[i], normals[j]));
  return best;
}

std::set<int> CoverageCells(const CalibrationView& v, int w, int h, const CalibrationOptions& o) {
  std::set<int> cells;
  for (const auto& p : v.corners_px) {
    const int cx = std::clamp(int(std::floor((p.x() + 0.5) / w * o.coverage_grid_cols)), 0, o.coverage_grid_cols - 1);
    const int cy = std::clamp(int(std::floor((p.y() + 0.5) / h * o.coverage_grid_rows)), 0, o.coverage_grid_rows - 1);
    cells.insert(cy * o.coverage_grid_cols + cx);
  }
  return cells;
}

struct CalibRun {
  cv::Mat K, D;
  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat std_intrinsics;
  std::vector<cv::Point3f> board;  // the board's corners as fitted (the nominal plane for the flat model)
  std::vector<double> view_rms;
  double rms = 0;
};

int FlagsFor(DistortionTerms t) {
  switch (t) {
    case DistortionTerms::kK1K2: return cv::CALIB_ZERO_TANGENT_DIST | cv::CALIB_FIX_K3;
    case DistortionTerms::kK1K2P1P2: return cv::CALIB_FIX_K3;
    case DistortionTerms::kK1K2P1P2K3: return 0;
  }
  return 0;
}

// `obj` holds the same nominal board for every view. With `board_model` kDeformable the board's shape is
// estimated as well (cv::calibrateCameraRO; the first, the (pattern_cols-1)-th and the last corner are fixed).
CalibRun RunCalibration(const std::vector<std::vector<cv::Point3f>>& obj,
                        const std::vector<std::vector<cv::Point2f>>& img, cv::Size size, DistortionTerms terms,
                        BoardModel board_model, int pattern_cols) {
  CalibRun run;
  cv::Mat std_extr, per_view;
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12);
  try {
    if (board_model == BoardModel::kDeformable) {
      cv::Mat new_obj, std_obj;
      cv::calibrateCameraRO(obj, img, size, pattern_cols - 1, run.K, run.D, run.rvecs, run.tvecs, new_obj,
                            run.std_intrinsics, std_extr, std_obj, per_view, FlagsFor(terms), criteria);
      run.board.assign(new_obj.begin<cv::Point3f>(), new_obj.end<cv::Point3f>());
    } else {
      cv::calibrateCamera(obj, img, size, run.K, run.D, run.rvecs, run.tvecs, run.std_intrinsics, std_extr, per_view,
                          FlagsFor(terms), criteria);
      run.board = obj.front();
    }
  } catch (const cv::Exception& e) {
    ThrowProcessing("cv::calibrateCamera{} failed on {} views: {}", board_model == BoardModel::kDeformable ? "RO" : "",
                    obj.size(), e.what());
  }
  if (run.board.size() != obj.front().size())
    ThrowProcessing("cv::calibrateCameraRO returned {} board points for {}", run.board.size(), obj.front().size());
  // Per-view RMS recomputed here (same definition as the overall RMS: sqrt(mean squared residual)).
  double total_sq = 0;
  size_t total_n = 0;
  run.view_rms.resize(obj.size());
  for (size_t v = 0; v < obj.size(); ++v) {
    std::vector<cv::Point2f> proj;
    cv::projectPoints(run.board, run.rvecs[v], run.tvecs[v], run.K, run.D, proj);
    double sq = 0;
    for (size_t i = 0; i < proj.size(); ++i) {
      const cv::Point2f d = proj[i] - img[v][i];
      sq += double(d.x) * d.x + double(d.y) * d.y;
    }
    total_sq += sq;
    total_n += proj.size();
    run.view_rms[v] = std::sqrt(sq / double(proj.size()));
  }
  run.rms = std::sqrt(total_sq / double(std::max<size_t>(total_n, 1)));
  return run;
}

// Signed distances of the points from their least-squares plane (the sign is arbitrary: only the pattern of the
// bend matters).
Eigen::VectorXd PlaneResiduals(const std::vector<Eigen::Vector3d>& pts) {
  Eigen::MatrixXd m(pts.size(), 3);
  for (size_t i = 0; i < pts.size(); ++i) m.row(i) = pts[i].transpose();
  const Eigen::RowVector3d mean = m.colwise().mean();
  m.rowwise() -= mean;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(m, Eigen::ComputeThinV);
  return m * svd.matrixV().col(2);
}

Camera CameraFromRun(const CalibRun& run, int w, int h) {
  Eigen::Matrix3d K;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) K(r, c) = run.K.at<double>(r, c);
  std::vector<double> d(5, 0.0);
  for (int i = 0; i < std::min<int>(5, int(run.D.total())); ++i) d[i] = run.D.at<double>(i);
  Camera cam = Camera::FromK(K, d, w, h);
  cam.skew = 0;
  return cam;
}

std::string CountsText(const CalibrationReport& c) {
  return fmt::format("{} frames examined, board found in {}, {} near-duplicates merged, {} blurred, {} too oblique, {} poor fit",
                     c.frames_examined, c.boards_detected, c.duplicates_merged, c.views_blurred, c.views_oblique,
                     c.views_poor_fit);
}

}  // namespace

// ------------------------------------------------------------------------------------------ calibration
CalibrationReport CalibrateFromDetections(std::vector<CalibrationView> detections, int w, int h,
                                          const CalibrationOptions& o, const std::string& input_name,
                                          const CalibrationReport& counts_in) {
  o.Check();
  Timer timer;
  CalibrationReport rep;
  rep.frames_examined = counts_in.frames_examined;
  rep.frames_unreadable = counts_in.frames_unreadable;
  rep.boards_detected = counts_in.boards_detected;
  rep.duplicates_merged = counts_in.duplicates_merged;
  rep.distortion = o.distortion;
  rep.image_width = w;
  rep.image_height = h;
  rep.options = o;
  const size_t n_corners = size_t(o.pattern_cols) * o.pattern_rows;
  for (const auto& v : detections)
    if (v.corners_px.size() != n_corners)
      ThrowInput("{}: view '{}' has {} corners, the {}x{} pattern has {}", input_name, v.source, v.corners_px.size(),
                 o.pattern_cols, o.pattern_rows, n_corners);
  if (detections.empty())
    ThrowInput("{}: no {}x{} chessboard (inner corners) found in any of the {} examined frames; check --pattern "
               "(a board of N+1 x M+1 squares has N x M inner corners) and that the whole board is visible",
               input_name, o.pattern_cols, o.pattern_rows, rep.frames_examined);
  if (w <= 0 || h <= 0) ThrowInput("{}: image size {}x{} is not positive", input_name, w, h);

  // Blur: relative to the median sharpness of the detected views.
  std::vector<double> sharp;
  for (const auto& v : detections) sharp.push_back(v.sharpness);
  const double sharp_thr = sharp.empty() ? 0.0 : o.min_relative_sharpness * Median(sharp);
  std::vector<int> candidates;
  for (size_t i = 0; i < detections.size(); ++i) {
    if (detections[i].sharpness < sharp_thr) {
      detections[i].status = "blurred";
      ++rep.views_blurred;
    } else {
      detections[i].status = "not selected";
      candidates.push_back(int(i));
    }
  }
  auto fail_too_few = [&](size_t usable, const std::string& stage) {
    ThrowInput("{}: too few usable chessboard views {}: {} (need at least {}; {})", input_name, stage, usable,
               o.min_views, CountsText(rep));
  };
  if (int(candidates.size()) < o.min_views) fail_too_few(candidates.size(), "");

  const std::vector<cv::Point3f> board = BoardPoints(o);
  const cv::Size size(w, h);

  // Rough intrinsics and poses for the pose-diversity term of the selection.
  cv::Mat K0;
  {
    std::vector<std::vector<cv::Point3f>> obj(candidates.size(), board);
    std::vector<std::vector<cv::Point2f>> img;
    for (int i : candidates) img.push_back(ToCv(detections[i].corners_px));
    try {
      K0 = cv::initCameraMatrix2D(obj, img, size, 1.0);
    } catch (const cv::Exception&) {
      K0.release();
    }
    const double f_fallback = std::max(w, h);
    if (K0.empty() || !std::isfinite(K0.at<double>(0, 0)) || K0.at<double>(0, 0) < 0.1 * f_fallback ||
        K0.at<double>(0, 0) > 20 * f_fallback) {
      K0 = (cv::Mat_<double>(3, 3) << f_fallback, 0, (w - 1) / 2.0, 0, f_fallback, (h - 1) / 2.0, 0, 0, 1);
    }
  }
  std::vector<Eigen::Vector3d> normal0(detections.size(), Eigen::Vector3d::UnitZ());
  for (int i : candidates) {
    cv::Mat rvec, tvec;
    try {
      cv::solvePnP(board, ToCv(detections[i].corners_px), K0, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_IPPE);
      normal0[i] = NormalFromRvec(rvec);
    } catch (const cv::Exception&) {
    }
  }
  {
    std::vector<int> kept;
    for (int i : candidates) {
      const double tilt = AngleDeg(normal0[i].z() < 0 ? Eigen::Vector3d(-normal0[i]) : normal0[i], Eigen::Vector3d::UnitZ());
      if (tilt > o.max_tilt_deg) {
        detections[i].status = fmt::format("too oblique (tilt {:.0f} deg)", tilt);
        detections[i].tilt_deg = tilt;
        ++rep.views_oblique;
      } else {
        kept.push_back(i);
      }
    }
    candidates = kept;
    if (int(candidates.size()) < o.min_views) fail_too_few(candidates.size(), "");
  }

  // Greedy selection: new coverage cells + pose novelty.
  std::vector<std::set<int>> cells(detections.size());
  for (int i : candidates) cells[i] = CoverageCells(detections[i], w, h, o);
  auto select = [&](const std::vector<int>& pool) {
    std::vector<char> covered(size_t(o.coverage_grid_cols) * o.coverage_grid_rows, 0);
    std::vector<int> chosen;
    std::vector<char> taken(detections.size(), 0);
    constexpr double kPoseCapDeg = 15.0, kPoseWeight = 6.0;
    while (int(chosen.size()) < o.max_views && chosen.size() < pool.size()) {
      int best = -1;
      double best_score = -1;
      for (int i : pool) {
        if (taken[i]) continue;
        int fresh = 0;
        for (int c : cells[i]) fresh += !covered[c];
        double novelty = kPoseCapDeg;
        for (int s : chosen) novelty = std::min(novelty, AngleDeg(normal0[i], normal0[s]));
        const double score = fresh + kPoseWeight * novelty / kPoseCapDeg + 1e-6 * detections[i].sharpness / (1 + sharp_thr);
        if (score > best_score) {
          best_score = score;
          best = i;
        }
      }
      taken[best] = 1;
      chosen.push_back(best);
      for (int c : cells[best]) covered[c] = 1;
    }
    std::sort(chosen.begin(), chosen.end());
    return chosen;
  };
  std::vector<int> selected = select(candidates);

  // Degenerate set, cheap pre-check on the rough poses (the definitive check follows the calibration).
  {
    std::vector<Eigen::Vector3d> ns;
    for (int i : selected) ns.push_back(normal0[i]);
    const double spread = MaxPairwiseAngleDeg(ns);
    if (spread < 0.5 * o.min_normal_spread_deg)
      ThrowInput("{}: degenerate view set: the {} usable chessboard views are nearly parallel (largest angle "
                 "between board normals {:.1f} deg, need at least {:.1f}); film the board tilted in several "
                 "directions",
                 input_name, selected.size(), spread, o.min_normal_spread_deg);
  }

  // Calibrate, drop outlier views, recalibrate.
  auto build = [&](const std::vector<int>& ids, std::vector<std::vector<cv::Point3f>>* obj,
                   std::vector<std::vector<cv::Point2f>>* img) {
    obj->assign(ids.size(), board);
    img->clear();
    for (int i : ids) img->push_back(ToCv(detections[i].corners_px));
  };
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img;
  build(selected, &obj, &img);
  CalibRun run = RunCalibration(obj, img, size, o.distortion, o.board_model, o.pattern_cols);
  // Refinement by consistency: every candidate is re-scored against the first calibration (pose by PnP with
  // the calibrated camera); only the best-fitting `keep_fraction` of them (bent paper boards, motion blur and
  // rolling-shutter skew fit badly) enter a new selection, which is calibrated again.
  if (o.keep_fraction < 1.0 && int(candidates.size()) > o.min_views) {
    std::vector<std::pair<double, int>> fit;
    for (int i : candidates) {
      const std::vector<cv::Point2f> pts = ToCv(detections[i].corners_px);
      double rms = std::numeric_limits<double>::infinity();
      try {
        cv::Mat rvec, tvec;
        cv::solvePnP(run.board, pts, run.K, run.D, rvec, tvec, false, cv::SOLVEPNP_IPPE);
        cv::solvePnP(run.board, pts, run.K, run.D, rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
        std::vector<cv::Point2f> proj;
        cv::projectPoints(run.board, rvec, tvec, run.K, run.D, proj);
        double sq = 0;
        for (size_t k = 0; k < proj.size(); ++k) sq += cv::norm(proj[k] - pts[k]) * cv::norm(proj[k] - pts[k]);
        rms = std::sqrt(sq / double(proj.size()));
      } catch (const cv::Exception&) {
      }
      detections[i].rms_px = rms;
      fit.emplace_back(std::isfinite(rms) ? rms : 1e300, i);
    }
    std::sort(fit.begin(), fit.end());
    const size_t keep = std::max<size_t>(size_t(o.min_views), size_t(std::ceil(o.keep_fraction * fit.size())));
    std::vector<int> pool;
    for (size_t k = 0; k < fit.size(); ++k) {
      if (k < keep) {
        pool.push_back(fit[k].second);
      } else {
        detections[fit[k].second].status = fmt::format("poor fit (rms {:.3f} px)", fit[k].first);
        ++rep.views_poor_fit;
      }
    }
    std::sort(pool.begin(), pool.end());
    selected = select(pool);
    build(selected, &obj, &img);
    run = RunCalibration(obj, img, size, o.distortion, o.board_model, o.pattern_cols);
  }
  for (int round = 0; round < o.max_outlier_rounds; ++round) {
    const double thr = std::max(o.outlier_view_factor * Median(run.view_rms), o.outlier_view_min_px);
    std::vector<int> keep;
    for (size_t k = 0; k < selected.size(); ++k) {
      if (run.view_rms[k] > thr) {
        detections[selected[k]].status = fmt::format("outlier (rms {:.3f} px > {:.3f})", run.view_rms[k], thr);
        detections[selected[k]].rms_px = run.view_rms[k];
        ++rep.views_outliers;
      } else {
        keep.push_back(selected[k]);
      }
    }
    if (keep.size() == selected.size()) break;
    if (int(keep.size()) < o.min_views) fail_too_few(keep.size(), "after removing views with high reprojection error");
    selected = keep;
    build(selected, &obj, &img);
    run = RunCalibration(obj, img, size, o.distortion, o.board_model, o.pattern_cols);
  }

  rep.camera = CameraFromRun(run, w, h);
  rep.rms_px = run.rms;
  rep.board_model = o.board_model;
  const auto sd = [&](int i) { return run.std_intrinsics.empty() ? 0.0 : run.std_intrinsics.at<double>(i); };
  rep.sigmas = CameraSigmas{sd(0), sd(1), sd(2), sd(3), sd(4), sd(5), sd(6), sd(7), sd(8)};
  std::vector<Eigen::Vector3d> normals;
  std::vector<char> used_cells(size_t(o.coverage_grid_cols) * o.coverage_grid_rows, 0);
  for (size_t k = 0; k < selected.size(); ++k) {
    CalibrationView& v = detections[selected[k]];
    v.used = true;
    v.status = "used";
    v.rms_px = run.view_rms[k];
    const Eigen::Vector3d n = NormalFromRvec(run.rvecs[k]);
    normals.push_back(n);
    v.tilt_deg = AngleDeg(n.z() < 0 ? Eigen::Vector3d(-n) : n, Eigen::Vector3d::UnitZ());
    v.distance_m = cv::norm(run.tvecs[k]);
    for (int c : CoverageCells(v, w, h, o)) used_cells[c] = 1;
  }
  rep.views_used = int(selected.size());
  rep.normal_spread_deg = MaxPairwiseAngleDeg(normals);
  rep.coverage_fraction = double(std::count(used_cells.begin(), used_cells.end(), 1)) / double(used_cells.size());

  try {
    rep.camera.Check();
  } catch (const InputError& e) {
    ThrowProcessing("{}: calibration produced an unusable camera: {}", input_name, e.what());
  }
  if (rep.normal_spread_deg < o.min_normal_spread_deg)
    ThrowInput("{}: degenerate view set: the {} calibrated chessboard views (of {} usable) are nearly parallel "
               "(largest angle between board normals {:.1f} deg, need at least {:.1f}); film the board tilted in "
               "several directions",
               input_name, rep.views_used, candidates.size(), rep.normal_spread_deg, o.min_normal_spread_deg);
  const double rel_f_sigma = rep.sigmas.fx / rep.camera.fx;
  if (!(rel_f_sigma <= o.max_relative_focal_sigma))
    ThrowInput("{}: poorly conditioned calibration from {} calibrated views (of {} usable): sigma(fx)/fx = {:.4f} "
               "exceeds {:.4f} (views too similar, too few or too small in the image)",
               input_name, rep.views_used, candidates.size(), rel_f_sigma, o.max_relative_focal_sigma);

  if (o.board_model == BoardModel::kDeformable || o.check_flatness) {
    // The other board model on the same final views: how much the board's shape matters.
    const bool deformable = o.board_model == BoardModel::kDeformable;
    std::optional<CalibRun> other;
    if (!deformable && (o.pattern_cols + o.pattern_rows) % 2 == 0) {
      LogInfo("calibrate: board flatness not checked (the {}x{} pattern is symmetric under a half turn)",
              o.pattern_cols, o.pattern_rows);
    } else {
      try {
        other = RunCalibration(obj, img, size, o.distortion, deformable ? BoardModel::kFlat : BoardModel::kDeformable,
                               o.pattern_cols);
      } catch (const ProcessingError& e) {  // the check is optional: its failure does not fail the calibration
        LogWarning("calibrate: {}: board flatness check failed: {}", input_name, e.what());
      }
    }
    if (other) {
      const CalibRun& flat = deformable ? *other : run;
      const CalibRun& bent = deformable ? run : *other;
      BoardFlatness& f = rep.flatness;
      f.checked = true;
      f.flat_rms_px = flat.rms;
      f.deformable_rms_px = bent.rms;
      for (const auto& p : bent.board) f.board_points_m.emplace_back(p.x, p.y, p.z);
      f.max_deviation_m = PlaneResiduals(f.board_points_m).cwiseAbs().maxCoeff();
      f.flat_camera = CameraFromRun(flat, w, h);
      f.deformable_camera = CameraFromRun(bent, w, h);
      f.warned = !deformable && f.flat_rms_px > o.flatness_warning_ratio * f.deformable_rms_px;
      if (f.warned)
        LogWarning("calibrate: {}: the chessboard is not flat: estimating its shape lowers the RMS from {:.3f} to "
                   "{:.3f} px (corners up to {:.1f} mm off a plane; principal point {:.1f}, {:.1f} instead of "
                   "{:.1f}, {:.1f}). Mount the board on something rigid and flat, or use --board-model deformable",
                   input_name, f.flat_rms_px, f.deformable_rms_px, 1000 * f.max_deviation_m,
                   f.deformable_camera.cx, f.deformable_camera.cy, f.flat_camera.cx, f.flat_camera.cy);
    }
  }
  // COLMAP's OPENCV model has no k3: a companion calibration without it on the same views.
  if (o.distortion == DistortionTerms::kK1K2P1P2K3) {
    const CalibRun r2 = RunCalibration(obj, img, size, DistortionTerms::kK1K2P1P2, o.board_model, o.pattern_cols);
    rep.colmap_camera = CameraFromRun(r2, w, h);
    rep.colmap_camera.k3 = 0;
    rep.colmap_camera_rms_px = r2.rms;
  } else {
    rep.colmap_camera = rep.camera;
    rep.colmap_camera_rms_px = rep.rms_px;
  }
  rep.views = std::move(detections);
  rep.seconds = timer.Seconds() + counts_in.seconds;
  return rep;
}

CalibrationReport CalibrateFromFrames(const CalibrationFrameSource& source, const std::string& input_name,
                                      const CalibrationOptions& o) {
  o.Check();
  Timer timer;
  CalibrationReport counts;
  std::vector<CalibrationView> kept;
  int w = 0, h = 0;
  cv::Mat gray;
  std::string name;
  double t = 0;
  Timer log_timer;
  CalibrationView prev;
  bool prev_found = false;
  while (o.max_examined_frames == 0 || counts.frames_examined < o.max_examined_frames) {
    gray.release();
    if (!source(&gray, &name, &t)) break;
    const int index = counts.frames_examined++;
    if (gray.empty()) {
      ++counts.frames_unreadable;
      continue;
    }
    if (gray.type() != CV_8UC1) ThrowProcessing("{}: frame source gave a non-grey image for {}", input_name, name);
    if (w == 0) {
      w = gray.cols;
      h = gray.rows;
    } else if (gray.cols != w || gray.rows != h) {
      ThrowInput("{}: {} is {}x{} but the first frame was {}x{} (all views must come from one camera setting)",
                 input_name, name, gray.cols, gray.rows, w, h);
    }
    CalibrationView v;
    v.source = name;
    v.frame_index = index;
    v.time_s = t;
    const bool found = DetectChessboard(gray, o, &v);
    if (found && prev_found) v.motion_px = MeanCornerMotion(v, prev);
    prev_found = found;
    if (found) prev = v;
    if (found) {
      ++counts.boards_detected;
      int dup = -1;
      for (size_t k = 0; k < kept.size() && dup < 0; ++k)
        if (MeanCornerMotion(v, kept[k]) < o.duplicate_motion_px) dup = int(k);
      if (dup >= 0) {
        ++counts.duplicates_merged;
        if (v.sharpness > kept[dup].sharpness) kept[dup] = std::move(v);
      } else {
        kept.push_back(std::move(v));
      }
    }
    if (log_timer.Seconds() > 5.0) {
      LogInfo("calibrate: {} frames examined, board found in {}, {} distinct views ({:.1f} frames/s)",
              counts.frames_examined, counts.boards_detected, kept.size(), counts.frames_examined / timer.Seconds());
      log_timer.Restart();
    }
  }
  if (counts.frames_examined == 0 || w == 0)
    ThrowInput("{}: no readable frame ({} examined, {} unreadable)", input_name, counts.frames_examined,
               counts.frames_unreadable);
  LogInfo("calibrate: {} frames examined in {:.1f} s, board found in {}, {} distinct views", counts.frames_examined,
          timer.Seconds(), counts.boards_detected, kept.size());
  std::sort(kept.begin(), kept.end(),
            [](const CalibrationView& a, const CalibrationView& b) { return a.frame_index < b.frame_index; });
  counts.seconds = timer.Seconds();
  CalibrationReport rep = CalibrateFromDetections(std::move(kept), w, h, o, input_name, counts);
  LogInfo("calibrate: {} views used, RMS {:.3f} px, fx {:.2f} fy {:.2f} cx {:.2f} cy {:.2f}", rep.views_used,
          rep.rms_px, rep.camera.fx, rep.camera.fy, rep.camera.cx, rep.camera.cy);
  return rep;
}

CalibrationReport CalibrateFromVideo(const std::string& path, const CalibrationOptions& o) {
  o.Check();
  RequireReadableFile(path);
  cv::VideoCapture cap(path, cv::CAP_FFMPEG);
  if (!cap.isOpened()) ThrowInput("{}: cannot open the video (unsupported, damaged or not a video file)", path);
  int64_t index = -1;
  int failures = 0;
  constexpr int kMaxConsecutiveFailures = 25;  // read() false does not always mean the end (PITFALLS)
  cv::Mat frame;
  auto source = [&](cv::Mat* gray, std::string* name, double* time_s) {
    while (true) {
      if (!cap.grab()) {
        if (++failures >= kMaxConsecutiveFailures) return false;
        continue;
      }
      failures = 0;
      ++index;
      if (index % o.frame_step != 0) continue;
      if (!cap.retrieve(frame) || frame.empty()) {
        gray->release();
      } else if (frame.channels() == 1) {
        frame.convertTo(*gray, CV_8U);
      } else {
        cv::cvtColor(frame, *gray, frame.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
        if (gray->depth() != CV_8U) gray->convertTo(*gray, CV_8U);
      }
      *name = fmt::format("frame {}", index);
      *time_s = cap.get(cv::CAP_PROP_POS_MSEC) / 1000.0;
      return true;
    }
  };
  return CalibrateFromFrames(source, path, o);
}

CalibrationReport CalibrateFromImageDir(const std::string& dir, const CalibrationOptions& o) {
  o.Check();
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) ThrowInput("{}: not a directory", dir);
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file()) continue;
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".tif" || ext == ".tiff" || ext == ".bmp")
      files.push_back(e.path().string());
  }
  if (ec) ThrowInput("{}: cannot list the directory: {}", dir, ec.message());
  if (files.empty()) ThrowInput("{}: no images (.jpg, .jpeg, .png, .tif, .tiff, .bmp) in the directory", dir);
  std::sort(files.begin(), files.end());
  size_t next = 0;
  auto source = [&](cv::Mat* gray, std::string* name, double* time_s) {
    if (next >= files.size()) return false;
    const std::string& f = files[next++];
    *name = fs::path(f).filename().string();
    *time_s = std::numeric_limits<double>::quiet_NaN();
    const std::string bytes = ReadFileToString(f, uint64_t(512) << 20);
    std::string ext = fs::path(f).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".jpg" || ext == ".jpeg") {
      // cv::imread accepts truncated JPEGs (grey rows, a warning only): require the end-of-image marker.
      size_t end = bytes.size();
      while (end > 0 && bytes[end - 1] == '\0') --end;
      if (end < 2 || uint8_t(bytes[end - 2]) != 0xFF || uint8_t(bytes[end - 1]) != 0xD9) {
        LogWarning("calibrate: {} is truncated (no JPEG end marker); skipped", f);
        gray->release();
        return true;
      }
    }
    const cv::Mat buf(1, int(bytes.size()), CV_8U, const_cast<char*>(bytes.data()));
    cv::Mat img = cv::imdecode(buf, cv::IMREAD_GRAYSCALE);
    if (img.empty()) LogWarning("calibrate: {} cannot be decoded; skipped", f);
    if (!img.empty() && img.depth() != CV_8U) img.convertTo(img, CV_8U, 1.0 / 256);
    *gray = img;
    return true;
  };
  return CalibrateFromFrames(source, dir, o);
}

// ------------------------------------------------------------------------------------------ outputs
namespace {

std::string EncodePng(const cv::Mat& img) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf)) ThrowProcessing("PNG encoding failed");
  return std::string(buf.begin(), buf.end());
}

cv::Scalar HueColor(double t) {
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(int(std::fmod(t, 1.0) * 179), 220, 255)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

cv::Mat CoverageImage(const CalibrationReport& r, const CalibrationOptions& o) {
  const int w = r.image_width, h = r.image_height;
  const double s = std::min(1.0, 1280.0 / std::max(w, h));
  cv::Mat img(int(std::round(h * s)), int(std::round(w * s)), CV_8UC3, cv::Scalar(40, 40, 40));
  std::vector<char> cells(size_t(o.coverage_grid_cols) * o.coverage_grid_rows, 0);
  for (const auto& v : r.views)
    if (v.used) for (int c : CoverageCells(v, w, h, o)) cells[c] = 1;
  for (int gy = 0; gy < o.coverage_grid_rows; ++gy)
    for (int gx = 0; gx < o.coverage_grid_cols; ++gx) {
      const cv::Point a(int(gx * img.cols / o.coverage_grid_cols), int(gy * img.rows / o.coverage_grid_rows));
      const cv::Point b(int((gx + 1) * img.cols / o.coverage_grid_cols), int((gy + 1) * img.rows / o.coverage_grid_rows));
      if (cells[gy * o.coverage_grid_cols + gx]) cv::rectangle(img, a, b, cv::Scalar(40, 90, 40), cv::FILLED);
      cv::rectangle(img, a, b, cv::Scalar(80, 80, 80), 1);
    }
  auto px = [&](const Eigen::Vector2d& p) { return cv::Point(int(std::lround((p.x() + 0.5) * s - 0.5)), int(std::lround((p.y() + 0.5) * s - 0.5))); };
  for (const auto& v : r.views)
    if (!v.used) for (const auto& p : v.corners_px) cv::circle(img, px(p), 1, cv::Scalar(120, 120, 120), cv::FILLED);
  int k = 0;
  for (const auto& v : r.views) {
    if (!v.used) continue;
    const cv::Scalar col = HueColor(0.618034 * k++);
    const int nc = o.pattern_cols, nr = o.pattern_rows;
    std::vector<cv::Point> outline = {px(v.corners_px[0]), px(v.corners_px[nc - 1]), px(v.corners_px[nr * nc - 1]),
                                      px(v.corners_px[(nr - 1) * nc])};
    cv::polylines(img, outline, true, col, 1, cv::LINE_AA);
    for (const auto& p : v.corners_px) cv::circle(img, px(p), 2, col, cv::FILLED, cv::LINE_AA);
  }
  cv::putText(img,
              fmt::format("{} views used ({} detected), coverage {:.0f}% of {}x{} cells, RMS {:.3f} px", r.views_used,
                          r.views.size(), 100 * r.coverage_fraction, o.coverage_grid_cols, o.coverage_grid_rows,
                          r.rms_px),
              cv::Point(10, 24), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return img;
}

cv::Mat DistortionImage(const Camera& cam) {
  const int w = cam.width, h = cam.height;
  const double s = std::min(1.0, 1280.0 / std::max(w, h));
  const int iw = int(std::round(w * s)), ih = int(std::round(h * s));
  // Magnitude map on a coarse grid, upsampled.
  const int mw = 64, mh = std::max(2, int(std::round(64.0 * h / w)));
  cv::Mat mag(mh, mw, CV_32F);
  double max_mag = 0;
  for (int y = 0; y < mh; ++y)
    for (int x = 0; x < mw; ++x) {
      const Eigen::Vector2d p((x + 0.5) * w / mw - 0.5, (y + 0.5) * h / mh - 0.5);
      const double m = (cam.UndistortPixel(p) - p).norm();
      mag.at<float>(y, x) = std::isfinite(m) ? float(m) : 0.f;
      if (std::isfinite(m)) max_mag = std::max(max_mag, m);
    }
  cv::Mat mag8, color;
  mag.convertTo(mag8, CV_8U, max_mag > 0 ? 255.0 / max_mag : 0.0);
  cv::resize(mag8, mag8, cv::Size(iw, ih), 0, 0, cv::INTER_LINEAR);
  cv::applyColorMap(mag8, color, cv::COLORMAP_VIRIDIS);
  const int gx = 24, gy = std::max(2, int(std::round(24.0 * h / w)));
  const double spacing = double(iw) / gx;
  const double gain = max_mag * s > 0.8 * spacing ? 0.8 * spacing / (max_mag * s) : std::max(1.0, 0.8 * spacing / std::max(max_mag * s, 1e-9));
  for (int y = 0; y <= gy; ++y)
    for (int x = 0; x <= gx; ++x) {
      const Eigen::Vector2d p(double(x) * (w - 1) / gx, double(y) * (h - 1) / gy);
      const Eigen::Vector2d u = cam.UndistortPixel(p);
      if (!u.allFinite()) continue;
      const cv::Point2d a(p.x() * s, p.y() * s);
      const cv::Point2d b = a + cv::Point2d((u - p).x(), (u - p).y()) * s * gain;
      cv::arrowedLine(color, a, b, cv::Scalar(255, 255, 255), 1, cv::LINE_AA, 0, 0.25);
    }
  cv::putText(color,
              fmt::format("distortion field: arrows distorted -> undistorted, x{:.1f}; max {:.1f} px (colour)", gain,
                          max_mag),
              cv::Point(10, 24), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return color;
}

// The estimated board: every corner's distance from the corners' best-fit plane, in colour (blue one side,
// red the other) and in mm.
cv::Mat BoardFlatnessImage(const BoardFlatness& f, const CalibrationOptions& o) {
  const Eigen::VectorXd res = 1000.0 * PlaneResiduals(f.board_points_m);  // mm
  const double range = std::max(res.cwiseAbs().maxCoeff(), 0.05);
  const int cell = 100, margin = 60, top = 95;
  const int iw = (o.pattern_cols - 1) * cell + 2 * margin, ih = (o.pattern_rows - 1) * cell + margin + top;
  cv::Mat grid(o.pattern_rows, o.pattern_cols, CV_32F);
  for (int r = 0; r < o.pattern_rows; ++r)
    for (int c = 0; c < o.pattern_cols; ++c) grid.at<float>(r, c) = float(res(r * o.pattern_cols + c));
  cv::Mat field;
  cv::resize(grid, field, cv::Size((o.pattern_cols - 1) * cell + 1, (o.pattern_rows - 1) * cell + 1), 0, 0,
             cv::INTER_LINEAR);
  cv::Mat field8;
  field.convertTo(field8, CV_8U, 127.5 / range, 127.5);
  cv::Mat colour;
  cv::applyColorMap(field8, colour, cv::COLORMAP_JET);
  cv::Mat img(ih, iw, CV_8UC3, cv::Scalar(255, 255, 255));
  colour.copyTo(img(cv::Rect(margin, top, colour.cols, colour.rows)));
  for (int r = 0; r < o.pattern_rows; ++r)
    for (int c = 0; c < o.pattern_cols; ++c) {
      const cv::Point p(margin + c * cell, top + r * cell);
      cv::circle(img, p, 4, cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_AA);
      const std::string label = fmt::format("{:+.2f}", res(r * o.pattern_cols + c));
      cv::putText(img, label, p + cv::Point(-22, -8), cv::FONT_HERSHEY_SIMPLEX, 0.42, cv::Scalar(255, 255, 255), 3,
                  cv::LINE_AA);
      cv::putText(img, label, p + cv::Point(-22, -8), cv::FONT_HERSHEY_SIMPLEX, 0.42, cv::Scalar(0, 0, 0), 1,
                  cv::LINE_AA);
    }
  cv::putText(img,
              fmt::format("board corners off their best-fit plane (mm), largest {:.2f} mm; colour -{:.2f} .. +{:.2f}",
                          1000 * f.max_deviation_m, range, range),
              cv::Point(10, 24), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img,
              fmt::format("RMS {:.3f} px with a flat board, {:.3f} px with this shape{}", f.flat_rms_px,
                          f.deformable_rms_px, f.warned ? ": the board is not flat" : ""),
              cv::Point(10, 50), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return img;
}

Json CameraJson(const Camera& c) {
  return Json{{"width", c.width}, {"height", c.height}, {"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy},
              {"k1", c.k1}, {"k2", c.k2}, {"p1", c.p1}, {"p2", c.p2}, {"k3", c.k3}};
}

Json FiniteOrNull(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

}  // namespace

std::vector<std::string> WriteCalibrationOutputs(const CalibrationReport& r, const std::string& out_dir,
                                                 const CalibrationOutputOptions& oo) {
  oo.Check();
  r.camera.Check();
  EnsureDirectory(out_dir);
  std::vector<std::string> written;
  auto path = [&](const std::string& name) {
    written.push_back(JoinPath(out_dir, name));
    return written.back();
  };
  WriteOpenCvCameraYaml(r.camera, path("camera.yaml"));
  WriteFileAtomic(path("camera_colmap.txt"),
                  "# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n" +
                      FormatColmapCameraLine(r.colmap_camera, 1) + "\n");
  if (oo.sensor_width_mm > 0)
    WriteInteriorOrientationYaml(InteriorOrientationFromCamera(r.camera, oo.sensor_width_mm, oo.sensor_height_mm,
                                                               oo.r0_mm),
                                 path("interior_orientation.yaml"));
  Json views = Json::array();
  std::vector<std::vector<std::string>> rows;
  for (const auto& v : r.views) {
    views.push_back(Json{{"source", v.source}, {"frame_index", v.frame_index}, {"time_s", FiniteOrNull(v.time_s)},
                         {"used", v.used}, {"status", v.status}, {"rms_px", FiniteOrNull(v.rms_px)},
                         {"sharpness", v.sharpness}, {"tilt_deg", FiniteOrNull(v.tilt_deg)},
                         {"distance_m", FiniteOrNull(v.distance_m)}});
    rows.push_back({v.source, std::to_string(v.frame_index),
                    std::isfinite(v.time_s) ? fmt::format("{:.3f}", v.time_s) : "", v.used ? "1" : "0", v.status,
                    std::isfinite(v.rms_px) ? fmt::format("{:.4f}", v.rms_px) : "",
                    std::isfinite(v.tilt_deg) ? fmt::format("{:.2f}", v.tilt_deg) : "",
                    std::isfinite(v.distance_m) ? fmt::format("{:.4f}", v.distance_m) : ""});
  }
  Json flatness{{"checked", r.flatness.checked}};
  if (r.flatness.checked) {
    const BoardFlatness& f = r.flatness;
    Json pts = Json::array();
    for (const auto& p : f.board_points_m) pts.push_back({p.x(), p.y(), p.z()});
    flatness.update(Json{{"flat_rms_px", f.flat_rms_px}, {"deformable_rms_px", f.deformable_rms_px},
                         {"max_deviation_m", f.max_deviation_m}, {"warned", f.warned},
                         {"flat_camera", CameraJson(f.flat_camera)},
                         {"deformable_camera", CameraJson(f.deformable_camera)}, {"board_points_m", pts}});
  }
  const CameraSigmas& s = r.sigmas;
  Json rep{{"camera", CameraJson(r.camera)},
           {"sigmas", Json{{"fx", s.fx}, {"fy", s.fy}, {"cx", s.cx}, {"cy", s.cy}, {"k1", s.k1}, {"k2", s.k2},
                           {"p1", s.p1}, {"p2", s.p2}, {"k3", s.k3}}},
           {"distortion_terms", DistortionTermsName(r.distortion)},
           {"board_model", BoardModelName(r.board_model)},
           {"rms_px", r.rms_px},
           {"board_flatness", flatness},
           {"colmap_camera", CameraJson(r.colmap_camera)},
           {"colmap_camera_rms_px", r.colmap_camera_rms_px},
           {"frames_examined", r.frames_examined},
           {"frames_unreadable", r.frames_unreadable},
           {"boards_detected", r.boards_detected},
           {"duplicates_merged", r.duplicates_merged},
           {"views_blurred", r.views_blurred},
           {"views_oblique", r.views_oblique},
           {"views_poor_fit", r.views_poor_fit},
           {"views_outliers", r.views_outliers},
           {"views_used", r.views_used},
           {"normal_spread_deg", r.normal_spread_deg},
           {"coverage_fraction", r.coverage_fraction},
           {"seconds", r.seconds},
           {"views", views}};
  WriteJsonFile(path("calibration_report.json"), rep);
  WriteCsv(path("views.csv"), {"source", "frame_index", "time_s", "used", "status", "rms_px", "tilt_deg", "distance_m"},
           rows);
  WriteFileAtomic(path("coverage.png"), EncodePng(CoverageImage(r, r.options)));
  WriteFileAtomic(path("distortion.png"), EncodePng(DistortionImage(r.camera)));
  if (r.flatness.checked)
    WriteFileAtomic(path("board_flatness.png"), EncodePng(BoardFlatnessImage(r.flatness, r.options)));
  return written;
}

CalibrateStageResult RunCalibrateStage(const std::string& video, const std::string& images, const std::string& pattern,
                                       CalibrateStageOptions options, const std::string& out_dir) {
  if (video.empty() == images.empty())
    ThrowInput("calibrate: give exactly one of a video (--video FILE) or a folder of photos (--images DIR)");
  CalibrationOptions& o = options.calibration;
  if (!pattern.empty()) {
    std::smatch m;
    if (!std::regex_match(pattern, m, std::regex(R"((\d+)[xX](\d+))")))
      ThrowInput("calibrate: pattern '{}' is not COLSxROWS (inner corners, e.g. 9x6)", pattern);
    o.pattern_cols = int(ParseInt(m[1].str(), "pattern columns"));
    o.pattern_rows = int(ParseInt(m[2].str(), "pattern rows"));
  }
  o.Check();
  options.output.Check();
  CalibrateStageResult r;
  r.report = video.empty() ? CalibrateFromImageDir(images, o) : CalibrateFromVideo(video, o);
  r.files = WriteCalibrationOutputs(r.report, out_dir, options.output);
  Json effective = OptionsToJson(options);
  effective["inputs"] = {{"video", video}, {"images", images}};
  WriteEffectiveOptions(out_dir, "calibrate", effective);
  return r;
}

}  // namespace rivermetry
