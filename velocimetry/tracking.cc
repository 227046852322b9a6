#include "velocimetry/tracking.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "core/constants.h"
#include "core/error.h"

namespace rivermetry {

void DetectionOptions::Check() const {
  RM_CHECK_OPTION(detect_every_n_frames >= 1, "detection.detect_every_n_frames", detect_every_n_frames);
  RM_CHECK_OPTION(max_features >= 1, "detection.max_features", max_features);
  RM_CHECK_OPTION(quality_level > 0 && quality_level < 1, "detection.quality_level", quality_level);
  RM_CHECK_OPTION(min_distance_px >= 0, "detection.min_distance_px", min_distance_px);
  RM_CHECK_OPTION(block_size_px >= 3, "detection.block_size_px", block_size_px);
  RM_CHECK_OPTION(grid_cells >= 1 && grid_cells <= 64, "detection.grid_cells", grid_cells);
  RM_CHECK_OPTION(grid_global_quality >= 0 && grid_global_quality < 1, "detection.grid_global_quality",
                  grid_global_quality);
  RM_CHECK_OPTION(min_brightness >= 0 && min_brightness <= 255, "detection.min_brightness", min_brightness);
  RM_CHECK_OPTION(cluster_radius_px > 0, "detection.cluster_radius_px", cluster_radius_px);
  RM_CHECK_OPTION(cluster_max_neighbours >= -1, "detection.cluster_max_neighbours", cluster_max_neighbours);
}

void TrackerOptions::Check() const {
  RM_CHECK_OPTION(method == "ncc" || method == "lk", "tracker.method", method);
  RM_CHECK_OPTION(template_update == "first" || template_update == "previous", "tracker.template_update",
                  template_update);
  RM_CHECK_OPTION(track_length_frames >= 2, "tracker.track_length_frames", track_length_frames);
  RM_CHECK_OPTION(template_size_px >= 5 && template_size_px % 2 == 1 && template_size_px <= 101,
                  "tracker.template_size_px", template_size_px);
  RM_CHECK_OPTION(search_margin_px >= 1 && search_margin_px <= 200, "tracker.search_margin_px", search_margin_px);
  RM_CHECK_OPTION(predicted_margin_px >= 1, "tracker.predicted_margin_px", predicted_margin_px);
  RM_CHECK_OPTION(search_offset_px.allFinite(), "tracker.search_offset_px", "non-finite");
  ParseSubpixelMethod(subpixel);
  RM_CHECK_OPTION(min_score >= -1 && min_score <= 1, "tracker.min_score", min_score);
  RM_CHECK_OPTION(min_template_std >= 0, "tracker.min_template_std", min_template_std);
  RM_CHECK_OPTION(forward_backward_max_px > 0, "tracker.forward_backward_max_px", forward_backward_max_px);
  RM_CHECK_OPTION(lk_window_px >= 5, "tracker.lk_window_px", lk_window_px);
  RM_CHECK_OPTION(lk_levels >= 0 && lk_levels <= 6, "tracker.lk_levels", lk_levels);
}

void TrackFilterOptions::Check() const {
  RM_CHECK_OPTION(min_tracked_fraction >= 0 && min_tracked_fraction <= 1, "filters.min_tracked_fraction",
                  min_tracked_fraction);
  RM_CHECK_OPTION(min_step_px >= 0, "filters.min_step_px", min_step_px);
  RM_CHECK_OPTION(max_step_px > min_step_px, "filters.max_step_px", max_step_px);
  RM_CHECK_OPTION(max_direction_std_deg > 0, "filters.max_direction_std_deg", max_direction_std_deg);
  RM_CHECK_OPTION(max_direction_range_deg > 0, "filters.max_direction_range_deg", max_direction_range_deg);
  RM_CHECK_OPTION(max_main_direction_deviation_deg > 0 && max_main_direction_deviation_deg <= 180,
                  "filters.max_main_direction_deviation_deg", max_main_direction_deviation_deg);
  RM_CHECK_OPTION(statistical_k >= 0, "filters.statistical_k", statistical_k);
  RM_CHECK_OPTION(local_radius_m > 0, "filters.local_radius_m", local_radius_m);
  RM_CHECK_OPTION(local_max_relative_deviation > 0, "filters.local_max_relative_deviation",
                  local_max_relative_deviation);
  RM_CHECK_OPTION(local_min_neighbours >= 1, "filters.local_min_neighbours", local_min_neighbours);
}

namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct StepResult {
  bool ok = false;
  cv::Point2d pos;
  float score = 0;
  const char* reason = "";
};

double WrapDeg(double a) {
  while (a > 180) a -= 360;
  while (a <= -180) a += 360;
  return a;
}

}  // namespace

struct ParticleTracker::Impl {
  DetectionOptions det;
  TrackerOptions trk;
  SubpixelMethod subpixel;
  cv::Mat mask;
  cv::Rect bbox;
  cv::Mat prev;
  std::vector<Track> tracks;
  std::vector<cv::Mat> anchors;  // per track: the template cut at the detection (template_update = first)
  std::vector<double> anchor_std;  // per track: its grey-value std (TemplateStdDev, computed once)
  std::vector<int> active;  // indices into tracks
  TrackingCounts counts;
  bool use_anchor = true;  // template_update == "first"
  int frames = 0;
  int next_id = 0;

  void Close(int ti, const std::string& reason) {
    tracks[ti].stop_reason = reason;
    ++counts.stop_reasons[reason];
  }

  cv::Point2d Predict(const Track& t) const {
    const auto& p = t.points;
    cv::Point2d c(p.back().pixel.x() + trk.search_offset_px.x(), p.back().pixel.y() + trk.search_offset_px.y());
    if (trk.predict && p.size() >= 2) {
      c.x += p.back().pixel.x() - p[p.size() - 2].pixel.x();
      c.y += p.back().pixel.y() - p[p.size() - 2].pixel.y();
    }
    return c;
  }

  StepResult StepNcc(int ti, const cv::Mat& cur) const {
    const Track& t = tracks[ti];
    StepResult r;
    const cv::Point2d p0(t.points.back().pixel.x(), t.points.back().pixel.y());
    cv::Mat templ;
    double templ_std = 0;
    if (use_anchor && !anchors[ti].empty()) {
      templ = anchors[ti];
      templ_std = anchor_std[ti];
    } else if (!ExtractTemplate(prev, p0, trk.template_size_px, &templ)) {
      r.reason = "border";
      return r;
    } else {
      templ_std = TemplateStdDev(templ);
    }
    if (templ_std < trk.min_template_std) {
      r.reason = "low_variance";
      return r;
    }
    const int margin = trk.predict && t.points.size() >= 2 ? std::min(trk.search_margin_px, trk.predicted_margin_px)
                                                           : trk.search_margin_px;
    const NccMatch m = MatchTemplateNcc(cur, templ, Predict(t), margin, subpixel);
    if (!m.ok) {
      r.reason = m.at_border ? "lost" : "border";
      return r;
    }
    if (m.score < trk.min_score) {
      r.reason = "low_score";
      return r;
    }
    if (trk.forward_backward) {
      cv::Mat back_t;
      if (!ExtractTemplate(cur, m.center, trk.template_size_px, &back_t)) {
        r.reason = "border";
        return r;
      }
      const NccMatch b = MatchTemplateNcc(prev, back_t, p0, 2, subpixel);
      if (!b.ok || std::hypot(b.center.x - p0.x, b.center.y - p0.y) > trk.forward_backward_max_px) {
        r.reason = "forward_backward";
        return r;
      }
    }
    r.ok = true;
    r.pos = m.center;
    r.score = float(m.score);
    return r;
  }

  std::vector<StepResult> StepLk(const cv::Mat& cur) const {
    std::vector<StepResult> res(active.size());
    std::vector<cv::Point2f> p0, p1, back;
    for (int ti : active) {
      const Track& t = tracks[ti];
      p0.emplace_back(float(t.points.back().pixel.x()), float(t.points.back().pixel.y()));
      const cv::Point2d c = Predict(t);
      p1.emplace_back(float(c.x), float(c.y));
    }
    std::vector<uchar> st, st_back;
    std::vector<float> err, err_back;
    const cv::Size win(trk.lk_window_px, trk.lk_window_px);
    const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
    cv::calcOpticalFlowPyrLK(prev, cur, p0, p1, st, err, win, trk.lk_levels, crit, cv::OPTFLOW_USE_INITIAL_FLOW);
    if (trk.forward_backward) {
      back = p0;
      cv::calcOpticalFlowPyrLK(cur, prev, p1, back, st_back, err_back, win, trk.lk_levels, crit,
                               cv::OPTFLOW_USE_INITIAL_FLOW);
    }
    const double h = (trk.template_size_px - 1) / 2.0;
    for (size_t i = 0; i < active.size(); ++i) {
      StepResult& r = res[i];
      cv::Mat templ;
      if (!ExtractTemplate(prev, p0[i], trk.template_size_px, &templ)) {
        r.reason = "border";
        continue;
      }
      if (TemplateStdDev(templ) < trk.min_template_std) {
        r.reason = "low_variance";
        continue;
      }
      if (!st[i] || p1[i].x < h || p1[i].y < h || p1[i].x > cur.cols - 1 - h || p1[i].y > cur.rows - 1 - h) {
        r.reason = "lost";
        continue;
      }
      if (trk.forward_backward && (!st_back[i] || std::hypot(back[i].x - p0[i].x, back[i].y - p0[i].y) >
                                                      trk.forward_backward_max_px)) {
        r.reason = "forward_backward";
        continue;
      }
      r.ok = true;
      r.pos = cv::Point2d(p1[i].x, p1[i].y);
      r.score = 1.f;
    }
    return res;
  }

  void Detect(int seq, int64_t frame_index, double time_s, const cv::Mat& gray) {
    ++counts.detection_rounds;
    std::vector<cv::Point2f> corners;
    const int g = det.grid_cells;
    cv::Mat eig;
    double global_max = 0;
    if (g > 1) {
      cv::cornerMinEigenVal(gray(bbox), eig, det.block_size_px, 3);
      eig.setTo(0, mask(bbox) == 0);
      cv::minMaxLoc(eig, nullptr, &global_max);
    }
    const int per_cell = std::max(1, det.max_features / (g * g));
    // The cells are independent: detected in parallel, concatenated in cell order (row by row).
    std::vector<std::vector<cv::Point2f>> found(size_t(g) * g);
    cv::parallel_for_(cv::Range(0, g * g), [&](const cv::Range& range) {
      for (int k = range.start; k < range.end; ++k) {
        const int cy = k / g, cx = k % g;
        const int x0 = bbox.x + bbox.width * cx / g, x1 = bbox.x + bbox.width * (cx + 1) / g;
        const int y0 = bbox.y + bbox.height * cy / g, y1 = bbox.y + bbox.height * (cy + 1) / g;
        const cv::Rect cell(x0, y0, x1 - x0, y1 - y0);
        if (cell.width < det.block_size_px + 2 || cell.height < det.block_size_px + 2) continue;
        if (cv::countNonZero(mask(cell)) == 0) continue;
        double quality = det.quality_level;
        if (g > 1) {
          double cell_max = 0;
          cv::minMaxLoc(eig(cell - bbox.tl()), nullptr, &cell_max);
          if (!(cell_max > 0) || cell_max < det.grid_global_quality * global_max) continue;
          quality = std::min(0.99, std::max(det.quality_level, det.grid_global_quality * global_max / cell_max));
        }
        std::vector<cv::Point2f> c;
        cv::goodFeaturesToTrack(gray(cell), c, g == 1 ? det.max_features : per_cell, quality, det.min_distance_px,
                                mask(cell), det.block_size_px, false);
        for (auto& p : c) found[k].emplace_back(p.x + float(cell.x), p.y + float(cell.y));
      }
    });
    for (const auto& f : found) corners.insert(corners.end(), f.begin(), f.end());
    counts.features_detected += int64_t(corners.size());
    std::vector<bool> keep(corners.size(), true);
    if (det.min_brightness > 0) {
      for (size_t i = 0; i < corners.size(); ++i) {
        const int v = gray.at<uint8_t>(int(std::lround(corners[i].y)), int(std::lround(corners[i].x)));
        if (v < det.min_brightness) {
          keep[i] = false;
          ++counts.features_dark;
        }
      }
    }
    if (det.cluster_max_neighbours >= 0) {
      const double r2 = det.cluster_radius_px * det.cluster_radius_px;
      for (size_t i = 0; i < corners.size(); ++i) {
        if (!keep[i]) continue;
        int n = 0;
        for (size_t j = 0; j < corners.size(); ++j) {
          if (i == j) continue;
          const double dx = corners[i].x - corners[j].x, dy = corners[i].y - corners[j].y;
          if (dx * dx + dy * dy <= r2) ++n;
        }
        if (n > det.cluster_max_neighbours) {
          keep[i] = false;
          ++counts.features_glare;
        }
      }
    }
    for (size_t i = 0; i < corners.size(); ++i) {
      if (!keep[i]) continue;
      Track t;
      t.id = next_id++;
      t.start_seq = seq;
      TrackPoint p;
      p.frame_index = frame_index;
      p.seq = seq;
      p.time_s = time_s;
      p.pixel = Eigen::Vector2d(corners[i].x, corners[i].y);
      t.points.push_back(p);
      cv::Mat anchor;
      if (ExtractTemplate(gray, cv::Point2d(p.pixel.x(), p.pixel.y()), trk.template_size_px, &anchor))
        anchor = anchor.clone();
      anchors.push_back(anchor);
      anchor_std.push_back(anchor.empty() ? 0.0 : TemplateStdDev(anchor));
      tracks.push_back(std::move(t));
      active.push_back(int(tracks.size()) - 1);
      ++counts.tracks_started;
    }
  }
};

ParticleTracker::ParticleTracker(const DetectionOptions& detection, const TrackerOptions& tracker, const cv::Mat& mask)
    : impl_(std::make_unique<Impl>()) {
  detection.Check();
  tracker.Check();
  impl_->det = detection;
  impl_->trk = tracker;
  impl_->subpixel = ParseSubpixelMethod(tracker.subpixel);
  impl_->use_anchor = tracker.template_update == "first";
  if (mask.empty() || mask.type() != CV_8UC1) ThrowInput("tracking: the search mask must be a non-empty 8-bit image");
  impl_->mask = mask > 0;
  if (cv::countNonZero(impl_->mask) == 0) ThrowInput("tracking: the search mask is empty (no water pixel)");
  impl_->bbox = cv::boundingRect(impl_->mask);
}

ParticleTracker::~ParticleTracker() = default;

void ParticleTracker::ProcessFrame(int seq, int64_t frame_index, double time_s, const cv::Mat& gray) {
  Impl& s = *impl_;
  if (gray.size() != s.mask.size() || gray.type() != CV_8UC1)
    ThrowInput("tracking: frame {} is {}x{} (type {}), the search mask {}x{}", frame_index, gray.cols, gray.rows,
               gray.type(), s.mask.cols, s.mask.rows);
  ++s.frames;
  auto t0 = std::chrono::steady_clock::now();
  if (!s.prev.empty() && !s.active.empty()) {
    std::vector<StepResult> res;
    if (s.trk.method == "lk") {
      res = s.StepLk(gray);
    } else {
      res.resize(s.active.size());
      cv::parallel_for_(cv::Range(0, int(s.active.size())), [&](const cv::Range& r) {
        for (int i = r.start; i < r.end; ++i) res[i] = s.StepNcc(s.active[i], gray);
      });
    }
    std::vector<int> still;
    for (size_t i = 0; i < s.active.size(); ++i) {
      const int ti = s.active[i];
      if (!res[i].ok) {
        s.Close(ti, res[i].reason);
        continue;
      }
      ++s.counts.matches;
      TrackPoint p;
      p.frame_index = frame_index;
      p.seq = seq;
      p.time_s = time_s;
      p.pixel = Eigen::Vector2d(res[i].pos.x, res[i].pos.y);
      p.score = res[i].score;
      s.tracks[ti].points.push_back(p);
      if (int(s.tracks[ti].points.size()) >= s.trk.track_length_frames) s.Close(ti, "completed");
      else still.push_back(ti);
    }
    s.active.swap(still);
  }
  s.counts.track_seconds += Seconds(t0);
  if (seq % s.det.detect_every_n_frames == 0) {
    t0 = std::chrono::steady_clock::now();
    s.Detect(seq, frame_index, time_s, gray);
    s.counts.detect_seconds += Seconds(t0);
  }
  s.prev = gray;
}

std::vector<Track> ParticleTracker::Finish() {
  Impl& s = *impl_;
  for (int ti : s.active) s.Close(ti, "end_of_video");
  s.active.clear();
  return s.tracks;
}

const TrackingCounts& ParticleTracker::counts() const { return impl_->counts; }
int ParticleTracker::frames_processed() const { return impl_->frames; }

ImageTrackStats ComputeImageTrackStats(const Track& track) {
  ImageTrackStats st;
  const auto& p = track.points;
  st.steps = int(p.size()) - 1;
  if (st.steps < 1) return st;
  std::vector<double> dirs;
  double sum = 0, c = 0, s = 0;
  st.min_step_px = 1e300;
  for (size_t i = 1; i < p.size(); ++i) {
    const Eigen::Vector2d d = p[i].pixel - p[i - 1].pixel;
    const double len = d.norm();
    sum += len;
    st.min_step_px = std::min(st.min_step_px, len);
    st.max_step_px = std::max(st.max_step_px, len);
    const double a = std::atan2(d.y(), d.x());
    dirs.push_back(a * 180 / kPi);
    c += std::cos(a);
    s += std::sin(a);
  }
  st.mean_step_px = sum / st.steps;
  const double R = std::min(1.0, std::hypot(c, s) / st.steps);
  st.direction_std_deg = R > 0 ? std::sqrt(-2 * std::log(std::max(R, 1e-300))) * 180 / kPi : 180.0;
  const double mean = std::atan2(s, c) * 180 / kPi;
  double lo = 0, hi = 0;
  for (double d : dirs) {
    const double w = WrapDeg(d - mean);
    lo = std::min(lo, w);
    hi = std::max(hi, w);
  }
  st.direction_range_deg = hi - lo;
  return st;
}

std::string ImageTrackFilter(const Track& track, int possible_points, const TrackFilterOptions& o) {
  if (track.points.size() < 2 || double(track.points.size()) < o.min_tracked_fraction * possible_points)
    return "min_tracked_fraction";
  const ImageTrackStats st = ComputeImageTrackStats(track);
  if (st.min_step_px < o.min_step_px || st.max_step_px > o.max_step_px) return "step_length";
  if (st.direction_std_deg > o.max_direction_std_deg) return "steadiness";
  if (st.direction_range_deg > o.max_direction_range_deg) return "direction_range";
  return "";
}

}  // namespace rivermetry
