#include "velocimetry/coregistration.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "core/error.h"
#include "velocimetry/ncc.h"

namespace rivermetry {

void CoregistrationOptions::Check() const {
  RM_CHECK_OPTION(detector == "lk" || detector == "orb" || detector == "sift" || detector == "akaze" ||
                      detector == "harris",
                  "coregistration.detector", detector);
  RM_CHECK_OPTION(lk_max_fb_error_px >= 0, "coregistration.lk_max_fb_error_px", lk_max_fb_error_px);
  RM_CHECK_OPTION(max_keypoints >= 10, "coregistration.max_keypoints", max_keypoints);
  RM_CHECK_OPTION(ratio_test > 0 && ratio_test <= 1, "coregistration.ratio_test", ratio_test);
  RM_CHECK_OPTION(min_good_matches >= 4, "coregistration.min_good_matches", min_good_matches);
  RM_CHECK_OPTION(min_inliers >= 4, "coregistration.min_inliers", min_inliers);
  RM_CHECK_OPTION(min_inlier_ratio >= 0 && min_inlier_ratio <= 1, "coregistration.min_inlier_ratio", min_inlier_ratio);
  RM_CHECK_OPTION(ransac_threshold_px > 0, "coregistration.ransac_threshold_px", ransac_threshold_px);
  RM_CHECK_OPTION(max_condition > 1, "coregistration.max_condition", max_condition);
  RM_CHECK_OPTION(max_area_change > 0 && max_area_change < 1, "coregistration.max_area_change", max_area_change);
  RM_CHECK_OPTION(mask_dilate_px >= 0, "coregistration.mask_dilate_px", mask_dilate_px);
  RM_CHECK_OPTION(num_check_templates >= 0, "coregistration.num_check_templates", num_check_templates);
  RM_CHECK_OPTION(check_template_px >= 5 && check_template_px % 2 == 1, "coregistration.check_template_px",
                  check_template_px);
  RM_CHECK_OPTION(check_search_px >= 1, "coregistration.check_search_px", check_search_px);
  RM_CHECK_OPTION(check_every_n_frames >= 1, "coregistration.check_every_n_frames", check_every_n_frames);
}

Eigen::Vector2d ApplyHomography(const Eigen::Matrix3d& h, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = h * p.homogeneous();
  return q.hnormalized();
}

struct Coregistration::Impl {
  CoregistrationOptions options;
  Camera camera;
  cv::Mat reference;
  cv::Mat stable_mask;  // 255 = stable ground usable for features
  cv::Ptr<cv::Feature2D> feature;
  int norm = cv::NORM_HAMMING;
  std::vector<cv::Point2f> ref_points;  // undistorted
  cv::Mat ref_desc;
  int ref_keypoints = 0;
  // Frame-to-frame chaining state.
  std::vector<cv::Point2f> prev_points;
  cv::Mat prev_desc;
  Eigen::Matrix3d ref_from_prev = Eigen::Matrix3d::Identity();
  // lk: reference corners (distorted pixels), the reference pyramid, the last registered frame_from_ref.
  std::vector<cv::Point2f> ref_corners_raw;
  std::vector<cv::Mat> ref_pyramid;
  Eigen::Matrix3d last_frame_from_ref = Eigen::Matrix3d::Identity();
  static constexpr int kLkWindow = 21, kLkLevels = 3;
  // Accuracy templates.
  std::vector<cv::Point2d> check_centers;  // distorted pixels in the reference
  std::vector<cv::Mat> check_templates;
  std::vector<double> errors;
  int frames = 0, registered = 0, failed = 0;

  void Detect(const cv::Mat& gray, std::vector<cv::Point2f>* pts, cv::Mat* desc) {
    std::vector<cv::KeyPoint> kps;
    if (options.detector == "harris") {
      std::vector<cv::Point2f> corners;
      cv::goodFeaturesToTrack(gray, corners, options.max_keypoints, 0.005, 7, stable_mask, 5, true, 0.04);
      for (const auto& c : corners) kps.emplace_back(c, 31.f);
      feature->compute(gray, kps, *desc);
    } else {
      feature->detectAndCompute(gray, stable_mask, kps, *desc);
      if (int(kps.size()) > options.max_keypoints && options.detector == "akaze") {
        // Keep the strongest (AKAZE has no cap of its own).
        std::vector<int> order(kps.size());
        for (size_t i = 0; i < order.size(); ++i) order[i] = int(i);
        std::sort(order.begin(), order.end(), [&](int a, int b) { return kps[a].response > kps[b].response; });
        order.resize(options.max_keypoints);
        std::vector<cv::KeyPoint> k2;
        cv::Mat d2;
        for (int i : order) {
          k2.push_back(kps[i]);
          d2.push_back(desc->row(i));
        }
        kps.swap(k2);
        *desc = d2;
      }
    }
    pts->clear();
    for (const auto& k : kps) {
      const Eigen::Vector2d u = camera.UndistortPixel(Eigen::Vector2d(k.pt.x, k.pt.y));
      pts->emplace_back(float(u.x()), float(u.y()));
    }
  }

  // Matches query descriptors to train descriptors; returns index pairs (query, train).
  std::vector<std::pair<int, int>> Match(const cv::Mat& q, const cv::Mat& t) {
    std::vector<std::pair<int, int>> out;
    if (q.empty() || t.rows < 2) return out;
    cv::BFMatcher matcher(norm);
    std::vector<std::vector<cv::DMatch>> knn;
    matcher.knnMatch(q, t, knn, 2);
    std::vector<int> reverse;
    if (options.back_and_forth) {
      std::vector<cv::DMatch> r;
      matcher.match(t, q, r);
      reverse.assign(t.rows, -1);
      for (const auto& m : r) reverse[m.queryIdx] = m.trainIdx;
    }
    for (const auto& k : knn) {
      if (k.size() < 2) continue;
      if (!(k[0].distance < options.ratio_test * k[1].distance)) continue;
      if (options.back_and_forth && reverse[k[0].trainIdx] != k[0].queryIdx) continue;
      out.emplace_back(k[0].queryIdx, k[0].trainIdx);
    }
    return out;
  }

  // Homography train_from_query with the checks; fills the counters of `f`.
  bool Estimate(const std::vector<cv::Point2f>& qp, const std::vector<cv::Point2f>& tp,
                const std::vector<std::pair<int, int>>& matches, CoregistrationFrame* f, Eigen::Matrix3d* h_out) {
    f->good_matches = int(matches.size());
    if (f->good_matches < options.min_good_matches) {
      f->failure = fmt::format("{} good matches < coregistration.min_good_matches = {}", f->good_matches,
                               options.min_good_matches);
      return false;
    }
    std::vector<cv::Point2f> a, b;
    for (const auto& [qi, ti] : matches) {
      a.push_back(qp[qi]);
      b.push_back(tp[ti]);
    }
    cv::Mat inl;
    cv::Mat h = cv::findHomography(a, b, cv::RANSAC, options.ransac_threshold_px, inl, 2000, 0.995);
    if (h.empty()) {
      f->failure = "findHomography found no homography (degenerate matches)";
      return false;
    }
    f->inliers = cv::countNonZero(inl);
    f->inlier_ratio = double(f->inliers) / f->good_matches;
    Eigen::Matrix3d H;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) H(r, c) = h.at<double>(r, c);
    if (!H.allFinite() || std::abs(H(2, 2)) < 1e-12) {
      f->failure = "non-finite homography";
      return false;
    }
    H /= H(2, 2);
    const double w = reference.cols, hh = reference.rows;
    Eigen::Matrix3d T;
    T << 2 / w, 0, -1, 0, 2 / hh, -1, 0, 0, 1;
    const Eigen::Matrix3d Hn = T * H * T.inverse();
    const Eigen::Vector3d sv = Hn.jacobiSvd().singularValues();
    f->condition = sv(2) > 0 ? sv(0) / sv(2) : 1e300;
    if (f->inliers < options.min_inliers) {
      f->failure = fmt::format("{} RANSAC inliers < coregistration.min_inliers = {}", f->inliers, options.min_inliers);
      return false;
    }
    if (f->inlier_ratio < options.min_inlier_ratio) {
      f->failure = fmt::format("inlier ratio {:.2f} < coregistration.min_inlier_ratio = {}", f->inlier_ratio,
                               options.min_inlier_ratio);
      return false;
    }
    if (!(f->condition <= options.max_condition)) {
      f->failure = fmt::format("homography condition {:.3g} > coregistration.max_condition = {}", f->condition,
                               options.max_condition);
      return false;
    }
    std::vector<cv::Point2f> outline;
    for (const auto& c : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w - 1, 0), Eigen::Vector2d(w - 1, hh - 1),
                          Eigen::Vector2d(0, hh - 1)}) {
      const Eigen::Vector3d q = H * c.homogeneous();
      if (!(q.z() > 0)) {
        f->failure = "homography maps the frame outline through infinity";
        return false;
      }
      outline.emplace_back(float(q.x() / q.z()), float(q.y() / q.z()));
    }
    const double area = std::abs(cv::contourArea(outline));
    const double area_ratio = area / ((w - 1) * (hh - 1));
    if (!cv::isContourConvex(outline) || std::abs(area_ratio - 1) > options.max_area_change) {
      f->failure = fmt::format("implausible homography (outline convex {}, area ratio {:.2f})",
                               cv::isContourConvex(outline), area_ratio);
      return false;
    }
    *h_out = H;
    return true;
  }

  Eigen::Vector2d Distort(const Eigen::Vector2d& undistorted_px) const {
    const Eigen::Vector3d n3 = camera.K().inverse() * undistorted_px.homogeneous();
    return camera.NormalizedToPixel(n3.hnormalized());
  }

  // lk: follows the reference corners into `gray` and fits the homography (ref_from_frame).
  bool RegisterLk(const cv::Mat& gray, CoregistrationFrame* f, Eigen::Matrix3d* h) {
    std::vector<cv::Point2f> predicted;
    predicted.reserve(ref_corners_raw.size());
    for (size_t i = 0; i < ref_corners_raw.size(); ++i) {
      const Eigen::Vector2d p = Distort(ApplyHomography(last_frame_from_ref, Eigen::Vector2d(ref_points[i].x, ref_points[i].y)));
      predicted.emplace_back(float(p.x()), float(p.y()));
    }
    std::vector<cv::Mat> pyr;
    const bool fb = options.lk_max_fb_error_px > 0;  // the backward pass needs this pyramid's derivatives
    cv::buildOpticalFlowPyramid(gray, pyr, cv::Size(kLkWindow, kLkWindow), kLkLevels, fb);
    std::vector<uchar> st, st_back;
    std::vector<float> err;
    const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
    std::vector<cv::Point2f> found = predicted;
    cv::calcOpticalFlowPyrLK(ref_pyramid, pyr, ref_corners_raw, found, st, err, cv::Size(kLkWindow, kLkWindow),
                             kLkLevels, term, cv::OPTFLOW_USE_INITIAL_FLOW);
    std::vector<cv::Point2f> back = ref_corners_raw;
    if (fb)
      cv::calcOpticalFlowPyrLK(pyr, ref_pyramid, found, back, st_back, err, cv::Size(kLkWindow, kLkWindow), kLkLevels,
                               term, cv::OPTFLOW_USE_INITIAL_FLOW);
    else
      st_back.assign(found.size(), 1);
    std::vector<cv::Point2f> frame_pts;
    std::vector<std::pair<int, int>> matches;
    for (size_t i = 0; i < found.size(); ++i) {
      if (!st[i] || !st_back[i]) continue;
      if (fb && std::hypot(back[i].x - ref_corners_raw[i].x, back[i].y - ref_corners_raw[i].y) >
                    options.lk_max_fb_error_px)
        continue;
      if (found[i].x < 0 || found[i].y < 0 || found[i].x > gray.cols - 1 || found[i].y > gray.rows - 1) continue;
      const Eigen::Vector2d u = camera.UndistortPixel(Eigen::Vector2d(found[i].x, found[i].y));
      matches.emplace_back(int(frame_pts.size()), int(i));
      frame_pts.emplace_back(float(u.x()), float(u.y()));
    }
    f->keypoints = int(found.size());
    return Estimate(frame_pts, ref_points, matches, f, h);
  }

  void MeasureTemplates(const cv::Mat& gray, CoregistrationFrame* f) {
    if (check_templates.empty()) return;
    const Eigen::Matrix3d frame_from_ref = f->ref_from_frame.inverse();
    double sum = 0;
    int n = 0;
    for (size_t i = 0; i < check_centers.size(); ++i) {
      const Eigen::Vector2d ur = camera.UndistortPixel(Eigen::Vector2d(check_centers[i].x, check_centers[i].y));
      const Eigen::Vector2d pd = Distort(ApplyHomography(frame_from_ref, ur));
      const NccMatch m = MatchTemplateNcc(gray, check_templates[i], cv::Point2d(pd.x(), pd.y()),
                                          options.check_search_px, SubpixelMethod::kParabola);
      if (!m.ok || m.score < 0.8) continue;
      sum += std::hypot(m.center.x - pd.x(), m.center.y - pd.y());
      ++n;
    }
    f->templates_used = n;
    if (n > 0) {
      f->template_error_px = sum / n;
      errors.push_back(f->template_error_px);
    }
  }
};

Coregistration::Coregistration(const CoregistrationOptions& options, const Camera& camera,
                               const cv::Mat& reference_gray, const cv::Mat& water_mask)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  Impl& s = *impl_;
  s.options = options;
  s.camera = camera;
  if (reference_gray.empty() || reference_gray.type() != CV_8UC1)
    ThrowInput("coregistration: the reference frame must be a non-empty 8-bit grey image");
  s.reference = reference_gray;
  s.stable_mask = cv::Mat(reference_gray.size(), CV_8U, cv::Scalar(255));
  if (!water_mask.empty()) {
    if (water_mask.size() != reference_gray.size())
      ThrowInput("coregistration: water mask size {}x{} differs from the frame size {}x{}", water_mask.cols,
                 water_mask.rows, reference_gray.cols, reference_gray.rows);
    cv::Mat water = water_mask > 0;
    if (options.mask_dilate_px > 0)
      cv::dilate(water, water,
                 cv::getStructuringElement(cv::MORPH_ELLIPSE,
                                           cv::Size(2 * options.mask_dilate_px + 1, 2 * options.mask_dilate_px + 1)));
    s.stable_mask.setTo(0, water);
  }
  if (options.detector == "lk") {
    // Corners spread over the stable ground: the minimum distance lets max_keypoints fill the area.
    const double area = cv::countNonZero(s.stable_mask);
    const double spacing = std::clamp(0.5 * std::sqrt(area / options.max_keypoints), 5.0, 60.0);
    cv::goodFeaturesToTrack(reference_gray, s.ref_corners_raw, options.max_keypoints, 0.005, spacing, s.stable_mask, 7);
    if (!s.ref_corners_raw.empty())
      cv::cornerSubPix(reference_gray, s.ref_corners_raw, cv::Size(5, 5), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.01));
    for (const auto& c : s.ref_corners_raw) {
      const Eigen::Vector2d u = camera.UndistortPixel(Eigen::Vector2d(c.x, c.y));
      s.ref_points.emplace_back(float(u.x()), float(u.y()));
    }
    cv::buildOpticalFlowPyramid(reference_gray, s.ref_pyramid, cv::Size(Impl::kLkWindow, Impl::kLkWindow),
                                Impl::kLkLevels);
  } else if (options.detector == "orb" || options.detector == "harris") {
    s.feature = cv::ORB::create(options.max_keypoints);
    s.norm = cv::NORM_HAMMING;
  } else if (options.detector == "sift") {
    s.feature = cv::SIFT::create(options.max_keypoints);
    s.norm = cv::NORM_L2;
  } else {
    s.feature = cv::AKAZE::create();
    s.norm = cv::NORM_HAMMING;
  }
  if (options.detector != "lk") s.Detect(reference_gray, &s.ref_points, &s.ref_desc);
  s.ref_keypoints = int(s.ref_points.size());
  if (s.ref_keypoints < options.min_good_matches)
    ThrowProcessing("coregistration: only {} keypoints on stable ground in the reference frame (need >= {}); "
                    "is the water mask covering nearly the whole frame?",
                    s.ref_keypoints, options.min_good_matches);
  s.prev_points = s.ref_points;
  s.prev_desc = s.ref_desc;
  if (options.num_check_templates > 0) {
    cv::Mat m = s.stable_mask.clone();
    const int b = options.check_template_px / 2 + options.check_search_px + 2;
    m(cv::Rect(0, 0, m.cols, b)).setTo(0);
    m(cv::Rect(0, m.rows - b, m.cols, b)).setTo(0);
    m(cv::Rect(0, 0, b, m.rows)).setTo(0);
    m(cv::Rect(m.cols - b, 0, b, m.rows)).setTo(0);
    cv::erode(m, m, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(options.check_template_px, options.check_template_px)));
    std::vector<cv::Point2f> corners;
    cv::goodFeaturesToTrack(reference_gray, corners, options.num_check_templates, 0.01, 4.0 * options.check_template_px,
                            m, 7);
    for (const auto& c : corners) {
      cv::Mat t;
      const cv::Point2d cc(std::round(c.x), std::round(c.y));
      if (!ExtractTemplate(reference_gray, cc, options.check_template_px, &t) || TemplateStdDev(t) < 5) continue;
      s.check_centers.push_back(cc);
      s.check_templates.push_back(t);
    }
  }
}

Coregistration::~Coregistration() = default;

CoregistrationFrame Coregistration::Register(int64_t frame_index, const cv::Mat& gray) {
  Impl& s = *impl_;
  CoregistrationFrame f;
  f.frame_index = frame_index;
  ++s.frames;
  std::vector<cv::Point2f> pts;
  cv::Mat desc;
  Eigen::Matrix3d h;
  if (s.options.detector == "lk") {
    if (s.RegisterLk(gray, &f, &h)) {
      f.ok = true;
      f.ref_from_frame = h;
      s.last_frame_from_ref = h.inverse();
    }
  } else if (s.options.frame_to_frame) {
    s.Detect(gray, &pts, &desc);
    f.keypoints = int(pts.size());
    const auto matches = s.Match(desc, s.prev_desc);
    if (s.Estimate(pts, s.prev_points, matches, &f, &h)) {
      f.ok = true;
      f.ref_from_frame = s.ref_from_prev * h;
      s.ref_from_prev = f.ref_from_frame;
      s.prev_points = pts;
      s.prev_desc = desc;
    }
  } else {
    s.Detect(gray, &pts, &desc);
    f.keypoints = int(pts.size());
    const auto matches = s.Match(desc, s.ref_desc);
    if (s.Estimate(pts, s.ref_points, matches, &f, &h)) {
      f.ok = true;
      f.ref_from_frame = h;
    }
  }
  if (f.ok) {
    if (s.registered % s.options.check_every_n_frames == 0) s.MeasureTemplates(gray, &f);
    ++s.registered;
  } else {
    ++s.failed;
  }
  return f;
}

CoregistrationSummary Coregistration::Summary() const {
  const Impl& s = *impl_;
  CoregistrationSummary r;
  r.frames = s.frames;
  r.registered = s.registered;
  r.failed = s.failed;
  r.keypoints_reference = s.ref_keypoints;
  if (!s.errors.empty()) {
    double sum = 0, sq = 0, mx = 0;
    for (double e : s.errors) {
      sum += e;
      sq += e * e;
      mx = std::max(mx, e);
    }
    r.template_error_mean_px = sum / s.errors.size();
    r.template_error_std_px = std::sqrt(std::max(0.0, sq / s.errors.size() - r.template_error_mean_px * r.template_error_mean_px));
    r.template_error_max_px = mx;
  }
  return r;
}

}  // namespace rivermetry
