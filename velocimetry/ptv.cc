#include "velocimetry/ptv.h"

#include <algorithm>
#include <future>
#include <chrono>
#include <deque>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <cmath>
#include <memory>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/constants.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/stats.h"
#include "core/svg_plot.h"
#include "velocimetry/georeference_steps.h"

namespace rivermetry {

namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Per-pixel median (the element at n / 2 of the sorted values) of equally sized CV_8U images: an odd-even
// transposition sorting network run on whole rows (n passes of min / max, vectorised by the compiler).
cv::Mat MedianImage(const std::vector<cv::Mat>& stack) {
  const int n = int(stack.size());
  cv::Mat out(stack[0].size(), CV_8U);
  cv::parallel_for_(cv::Range(0, out.rows), [&](const cv::Range& rr) {
    const int cols = out.cols;
    std::vector<uint8_t> v(size_t(n) * cols);
    for (int r = rr.start; r < rr.end; ++r) {
      for (int i = 0; i < n; ++i) std::copy_n(stack[i].ptr<uint8_t>(r), cols, &v[size_t(i) * cols]);
      for (int pass = 0; pass < n; ++pass)
        for (int i = pass % 2; i + 1 < n; i += 2) {
          uint8_t* a = &v[size_t(i) * cols];
          uint8_t* b = a + cols;
          for (int c = 0; c < cols; ++c) {
            const uint8_t lo = std::min(a[c], b[c]), hi = std::max(a[c], b[c]);
            a[c] = lo;
            b[c] = hi;
          }
        }
      std::copy_n(&v[size_t(n / 2) * cols], cols, out.ptr<uint8_t>(r));
    }
  });
  return out;
}

// Co-registration on a thread of its own, fed through a bounded queue: each frame's registration depends only
// on the frames before it (in order), so it runs decoupled from the tracker and gives the same homographies.
// The reference (the first frame pushed) is set up on that thread too. The worker writes `report`'s
// co-registration fields and `homographies`, which the caller reads after Finish().
class CoregistrationWorker {
 public:
  CoregistrationWorker(const CoregistrationOptions& options, const Camera& camera, const cv::Mat& water_mask,
                       PtvReport* report, std::map<int64_t, Eigen::Matrix3d>* homographies)
      : options_(options), camera_(camera), mask_(water_mask), report_(report), homographies_(homographies) {
    thread_ = std::thread([this] { Run(); });
  }
  ~CoregistrationWorker() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  // Queues a frame (blocks while kQueueFrames wait); rethrows the worker's error.
  void Push(int64_t index, const cv::Mat& gray) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return error_ || int(queue_.size()) < kQueueFrames; });
    if (error_) std::rethrow_exception(error_);
    queue_.emplace_back(index, gray);
    cv_.notify_all();
  }
  // Registers the queued frames, ends the thread, rethrows its error.
  void Finish() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
    if (error_) std::rethrow_exception(error_);
  }
  CoregistrationSummary Summary() const { return coreg_ ? coreg_->Summary() : CoregistrationSummary{}; }

 private:
  static constexpr int kQueueFrames = 8;

  void Run() {
    try {
      while (true) {
        std::pair<int64_t, cv::Mat> item;
        {
          std::unique_lock<std::mutex> lock(mutex_);
          cv_.wait(lock, [&] { return stop_ || done_ || !queue_.empty(); });
          if (stop_ || queue_.empty()) return;
          item = std::move(queue_.front());
          queue_.pop_front();
        }
        cv_.notify_all();
        const auto t0 = std::chrono::steady_clock::now();
        if (!coreg_) coreg_ = std::make_unique<Coregistration>(options_, camera_, item.second, mask_);
        const CoregistrationFrame cf = coreg_->Register(item.first, item.second);
        report_->seconds_coregistration += Seconds(t0);
        if (cf.ok) (*homographies_)[cf.frame_index] = cf.ref_from_frame;
        else report_->coregistration_frames.push_back(cf);
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::current_exception();
      cv_.notify_all();
    }
  }

  const CoregistrationOptions options_;
  const Camera camera_;
  const cv::Mat mask_;
  PtvReport* report_;
  std::map<int64_t, Eigen::Matrix3d>* homographies_;
  std::unique_ptr<Coregistration> coreg_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::pair<int64_t, cv::Mat>> queue_;
  bool stop_ = false, done_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace

void PtvOptions::Check() const {
  frames.Check();
  detection.Check();
  tracker.Check();
  filters.Check();
  coregistration.Check();
  RM_CHECK_OPTION(background == "auto" || background == "on" || background == "off", "background", background);
  RM_CHECK_OPTION(background_frames >= 3 && background_frames <= 200, "background_frames", background_frames);
  RM_CHECK_OPTION(background_step >= 1, "background_step", background_step);
  RM_CHECK_OPTION(background_gain > 0, "background_gain", background_gain);
  RM_CHECK_OPTION(min_registered_fraction >= 0 && min_registered_fraction <= 1, "min_registered_fraction",
                  min_registered_fraction);
  RM_CHECK_OPTION(max_incidence_deg > 0 && max_incidence_deg < 90, "max_incidence_deg", max_incidence_deg);
  RM_CHECK_OPTION(velocity_method == "fit" || velocity_method == "endpoints", "velocity_method", velocity_method);
}

Json PtvReport::ToJson() const {
  Json j;
  j["frames"] = {{"path", frames.path},
                 {"is_folder", frames.is_folder},
                 {"width", frames.width},
                 {"height", frames.height},
                 {"container_frame_rate_hz", frames.container_frame_rate_hz},
                 {"container_frame_count", frames.container_frame_count},
                 {"effective_frame_rate_hz", frames.effective_frame_rate_hz},
                 {"timestamps_from_container", frames.timestamps_from_container},
                 {"frames_read", frames.frames_read},
                 {"frames_delivered", frames.frames_delivered},
                 {"frames_skipped_before_first", frames.frames_skipped_before_first},
                 {"duplicates_dropped", frames.duplicates_dropped},
                 {"failed_reads_recovered", frames.failed_reads_recovered},
                 {"non_monotonic_timestamps", frames.non_monotonic_timestamps},
                 {"min_frame_gap_s", frames.min_frame_gap_s},
                 {"max_frame_gap_s", frames.max_frame_gap_s}};
  Json stops = Json::object();
  for (const auto& [k, v] : tracking.stop_reasons) stops[k] = v;
  j["detection_and_tracking"] = {{"detection_rounds", tracking.detection_rounds},
                                 {"features_detected", tracking.features_detected},
                                 {"features_rejected_dark", tracking.features_dark},
                                 {"features_rejected_glare", tracking.features_glare},
                                 {"tracks_started", tracking.tracks_started},
                                 {"tracking_steps", tracking.matches},
                                 {"track_stop_reasons", stops}};
  j["coregistration"] = {{"frames", coregistration.frames},
                         {"registered", coregistration.registered},
                         {"failed", coregistration.failed},
                         {"keypoints_reference", coregistration.keypoints_reference},
                         {"stable_template_error_mean_px", coregistration.template_error_mean_px},
                         {"stable_template_error_std_px", coregistration.template_error_std_px},
                         {"stable_template_error_max_px", coregistration.template_error_max_px}};
  Json failed = Json::array();
  for (const auto& f : coregistration_frames)
    failed.push_back({{"frame", f.frame_index}, {"reason", f.failure}, {"keypoints", f.keypoints},
                      {"good_matches", f.good_matches}, {"inliers", f.inliers}});
  j["coregistration"]["failed_frames"] = failed;
  Json rej = Json::object();
  for (const auto& [k, v] : rejected_by) rej[k] = v;
  j["filters"] = {{"tracks_total", tracks_total}, {"tracks_kept", tracks_kept}, {"rejected_by", rej},
                  {"points_behind_camera", points_behind}, {"points_grazing", points_grazing},
                  {"points_unregistered", points_unregistered}, {"main_direction_deg", main_direction_deg}};
  j["speed_m_s"] = {{"mean", speed_mean_m_s}, {"median", speed_median_m_s}, {"std", speed_std_m_s},
                    {"p10", speed_p10_m_s}, {"p90", speed_p90_m_s}};
  j["timing_s"] = {{"total", seconds_total}, {"waiting_for_frames", seconds_waiting_for_frames},
                   {"decode_thread_busy", frames.decode_seconds}, {"coregistration", seconds_coregistration},
                   {"detection", seconds_detection}, {"tracking", seconds_tracking},
                   {"georeferencing", seconds_georeferencing}, {"frames_per_second", frames_per_second}};
  return j;
}

std::vector<TrackVelocity> GeoreferenceTracks(const std::vector<Track>& tracks, int total_frames,
                                              const PtvInputs& inputs, const PtvOptions& options,
                                              const std::map<int64_t, Eigen::Matrix3d>& homographies,
                                              PtvReport* report) {
  using namespace ptv_internal;
  const TrackFilterOptions& fo = options.filters;
  const bool moving = !homographies.empty() || !inputs.cam_from_world_per_frame.empty();
  std::vector<TrackVelocity> out(tracks.size());
  for (size_t k = 0; k < tracks.size(); ++k) {
    const Track& t = tracks[k];
    TrackVelocity& v = out[k];
    v.track_id = t.id;
    const int possible = std::min(options.tracker.track_length_frames, total_frames - t.start_seq);
    TrackPointsOnPlane g = GeoreferenceTrackPoints(t, inputs, options.max_incidence_deg, homographies);
    v.points_in_world = std::move(g.points_in_world);
    v.rejected_by = TrackImageFilter(t, v.points_in_world, possible, inputs, moving, fo);
    if (report) {
      report->points_behind += g.behind;
      report->points_grazing += g.grazing;
      report->points_unregistered += g.unregistered;
    }
    const std::vector<Eigen::Vector3d>& xs = g.hits_in_world;
    v.points = int(xs.size());
    if (v.rejected_by.empty() && (g.behind > 0 || g.grazing > 0)) v.rejected_by = "ray_behind_or_grazing";
    if (v.rejected_by.empty() &&
        (xs.size() < 2 || double(xs.size()) < fo.min_tracked_fraction * double(possible)))
      v.rejected_by = "unregistered_frames";
    FitTrackVelocity(g.times_s, xs, options.velocity_method, &v);
  }
  const double main_dir = MainDirectionFilter(fo.max_main_direction_deviation_deg, &out);
  if (report) report->main_direction_deg = main_dir;
  StatisticalFilter(fo.statistical_k, &out);
  if (fo.local_filter) LocalFilter(fo, &out);
  if (report) TrackStatistics(out, report);
  return out;
}

void RequireTracks(const PtvReport& rep) {
  if (rep.tracks_kept > 0) return;
  std::string why, stops;
  for (const auto& [k, v] : rep.rejected_by) why += fmt::format(" {}={}", k, v);
  for (const auto& [k, v] : rep.tracking.stop_reasons) stops += fmt::format(" {}={}", k, v);
  ThrowProcessing("ptv: no track survived the filters ({} tracks from {} frames; rejected:{}; track ends:{})",
                  rep.tracks_total, rep.frames.frames_delivered, why.empty() ? " none detected" : why, stops);
}

PtvResult RunPtv(const PtvInputs& inputs, const PtvOptions& options) {
  options.Check();
  inputs.camera.Check();
  const auto t_start = std::chrono::steady_clock::now();
  PtvResult result;
  PtvReport& rep = result.report;
  if (inputs.search_mask.empty()) ThrowInput("ptv: no search mask given");
  if (inputs.search_mask.cols != inputs.camera.width || inputs.search_mask.rows != inputs.camera.height)
    ThrowInput("ptv: search mask {}x{} differs from the camera's image size {}x{}", inputs.search_mask.cols,
               inputs.search_mask.rows, inputs.camera.width, inputs.camera.height);
  RequireNonEmptyMask(inputs.search_mask, "ptv");
  result.search_mask = inputs.search_mask > 0;

  // The water must lie in front of the camera where the mask is: sample the mask's pixels.
  {
    std::vector<cv::Point> nz;
    cv::findNonZero(result.search_mask, nz);
    const size_t step = std::max<size_t>(1, nz.size() / 500);
    int hit = 0, behind = 0, parallel = 0;
    const Rigid3d world_from_cam = inputs.cam_from_world.Inverse();
    for (size_t i = 0; i < nz.size(); i += step) {
      Ray ray;
      ray.origin = world_from_cam.translation;
      ray.direction = world_from_cam.rotation * inputs.camera.PixelToRay(Eigen::Vector2d(nz[i].x, nz[i].y));
      const RayPlaneHit h =
          IntersectRayPlane(ray, inputs.water_plane_in_world, std::cos(options.max_incidence_deg * kPi / 180));
      hit += h.ok();
      behind += h.status == RayPlaneStatus::kBehind;
      parallel += h.status == RayPlaneStatus::kParallel;
    }
    if (hit == 0)
      ThrowInput("ptv: no ray of the search mask meets the water plane in front of the camera ({} behind, {} grazing "
                 "of {} sampled): the pose puts the water behind the camera or the water level is wrong",
                 behind, parallel, behind + parallel);
    if (behind + parallel > 0)
      LogWarning("ptv: {} of {} sampled mask pixels do not meet the water plane in front of the camera", behind + parallel,
                 hit + behind + parallel);
  }

  const bool moving = options.coregister || !inputs.cam_from_world_per_frame.empty();
  const bool use_background = options.background == "on" || (options.background == "auto" && !moving);
  FrameSource source(options.frames);
  if (source.width() != inputs.camera.width || source.height() != inputs.camera.height)
    ThrowInput("{}: frame size {}x{} differs from the camera's {}x{}", options.frames.path, source.width(),
               source.height(), inputs.camera.width, inputs.camera.height);
  // Frames read ahead for the background are kept and tracked first (no second decode of the clip's start)
  // when they fit in kReplayBudgetBytes and the chain reads at least as many; else a second source reads them.
  constexpr double kReplayBudgetBytes = 512.0 * 1024 * 1024;
  std::deque<Frame> replay;
  if (use_background) {
    const int want = options.background_frames * options.background_step;
    const bool share = (options.frames.max_frames <= 0 || options.frames.max_frames >= want) &&
                       double(want) * source.width() * source.height() <= kReplayBudgetBytes;
    std::vector<cv::Mat> stack;
    Frame f;
    int k = 0;
    if (share) {
      while (int(replay.size()) < want && source.Next(&f)) {
        if (k++ % options.background_step == 0) stack.push_back(f.gray);
        replay.push_back(f);
      }
    } else {
      FrameSourceOptions bo = options.frames;
      bo.max_frames = want;
      bo.keep_first_color = false;
      FrameSource pre(bo);
      while (pre.Next(&f))
        if (k++ % options.background_step == 0) stack.push_back(f.gray);
    }
    if (stack.size() >= 3) {
      result.background = MedianImage(stack);
    } else {
      LogWarning("ptv: only {} frames for the background; background removal is off", stack.size());
    }
  }
  cv::Mat diff16;
  auto next_frame = [&](Frame* f) {
    if (replay.empty()) return source.Next(f);
    *f = std::move(replay.front());
    replay.pop_front();
    return true;
  };
  TrackerOptions tracker_options = options.tracker;
  // A moving camera's jitter changes image displacements by pixels from frame to frame: keep the full search.
  if (moving) tracker_options.predicted_margin_px = tracker_options.search_margin_px;
  ParticleTracker tracker(options.detection, tracker_options, result.search_mask);
  std::map<int64_t, Eigen::Matrix3d> homographies;
  std::unique_ptr<CoregistrationWorker> coreg;
  if (options.coregister)
    coreg = std::make_unique<CoregistrationWorker>(options.coregistration, inputs.camera, result.search_mask, &rep,
                                                   &homographies);
  Frame frame;
  int seq = 0;
  Progress progress("ptv: frames", options.frames.max_frames > 0 ? options.frames.max_frames
                                                                 : source.report().container_frame_count,
                    "frames");
  auto t_wait = std::chrono::steady_clock::now();
  while (next_frame(&frame)) {
    rep.seconds_waiting_for_frames += Seconds(t_wait);
    progress.Update(seq);
    // Co-registration runs on its own thread, a few frames behind or ahead of the tracker (both only read the
    // frame; the tracks need the homographies only when they are georeferenced, after the loop).
    if (coreg) coreg->Push(frame.index, frame.gray);
    if (!result.background.empty()) {
      cv::subtract(frame.gray, result.background, diff16, cv::noArray(), CV_16S);
      cv::Mat enhanced;  // a new buffer per frame: the tracker keeps the previous frame
      diff16.convertTo(enhanced, CV_8U, options.background_gain, 128.0);
      tracker.ProcessFrame(seq, frame.index, frame.time_s, enhanced);
    } else {
      tracker.ProcessFrame(seq, frame.index, frame.time_s, frame.gray);
    }
    ++seq;
    t_wait = std::chrono::steady_clock::now();
  }
  progress.Update(seq);
  progress.Finish();
  if (coreg) coreg->Finish();
  rep.frames = source.report();
  result.first_frame = source.first_color();
  result.tracks = tracker.Finish();
  rep.tracking = tracker.counts();
  rep.seconds_tracking = rep.tracking.track_seconds;
  rep.seconds_detection = rep.tracking.detect_seconds;
  if (seq < 2) ThrowInput("{}: only {} usable frame(s); PTV needs at least 2", options.frames.path, seq);
  if (coreg) {
    rep.coregistration = coreg->Summary();
    const double frac = double(rep.coregistration.registered) / std::max(1, rep.coregistration.frames);
    if (rep.coregistration.failed > 0)
      LogWarning("ptv: co-registration failed on {} of {} frames (first failure: frame {}: {})",
                 rep.coregistration.failed, rep.coregistration.frames, rep.coregistration_frames.front().frame_index,
                 rep.coregistration_frames.front().failure);
    if (frac < options.min_registered_fraction)
      ThrowProcessing("ptv: co-registration failed on {} of {} frames (registered fraction {:.2f} < "
                      "min_registered_fraction = {}); first failure: {}",
                      rep.coregistration.failed, rep.coregistration.frames, frac, options.min_registered_fraction,
                      rep.coregistration_frames.empty() ? "" : rep.coregistration_frames.front().failure);
  }
  const auto t_geo = std::chrono::steady_clock::now();
  result.velocities = GeoreferenceTracks(result.tracks, seq, inputs, options, homographies, &rep);
  rep.seconds_georeferencing = Seconds(t_geo);
  rep.seconds_total = Seconds(t_start);
  rep.frames_per_second = rep.seconds_total > 0 ? seq / rep.seconds_total : 0;
  LogInfo("ptv: {} frames, {} tracks, {} kept, median speed {:.3f} m/s, {:.1f} frames/s", seq, rep.tracks_total,
          rep.tracks_kept, rep.speed_median_m_s, rep.frames_per_second);
  return result;
}

namespace {

std::string F(double v, int digits) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, digits) : std::string(""); }

void WriteTrackCsv(const std::string& path, const PtvResult& r, bool kept_only) {
  std::vector<std::vector<std::string>> rows;
  for (size_t k = 0; k < r.tracks.size(); ++k) {
    const Track& t = r.tracks[k];
    const TrackVelocity& v = r.velocities[k];
    if (kept_only && !v.rejected_by.empty()) continue;
    for (size_t i = 0; i < t.points.size(); ++i) {
      const auto& p = t.points[i];
      const Eigen::Vector3d w = i < v.points_in_world.size() ? v.points_in_world[i]
                                                              : Eigen::Vector3d::Constant(std::nan(""));
      rows.push_back({std::to_string(t.id), std::to_string(p.frame_index), F(p.time_s, 6), F(p.pixel.x(), 3),
                      F(p.pixel.y(), 3), F(p.score, 3), F(w.x(), 4), F(w.y(), 4), F(w.z(), 4),
                      v.rejected_by.empty() ? "kept" : v.rejected_by});
    }
  }
  WriteCsv(path, {"track_id", "frame", "time_s", "x_px", "y_px", "ncc", "X", "Y", "Z", "status"}, rows);
}

// The jet colour of a speed between lo and hi. `jet`: cv::applyColorMap of the 256 grey levels (made once per
// picture: a colour map call per track took longer than the whole chain on 1080p clips with thousands of tracks).
cv::Scalar SpeedColor(const cv::Mat& jet, double s, double lo, double hi) {
  const double f = hi > lo ? std::clamp((s - lo) / (hi - lo), 0.0, 1.0) : 0.5;
  const cv::Vec3b b = jet.at<cv::Vec3b>(0, int(std::lround(f * 255)));
  return cv::Scalar(b[0], b[1], b[2]);
}

cv::Mat JetColours() {
  cv::Mat ramp(1, 256, CV_8U);
  for (int i = 0; i < 256; ++i) ramp.at<uint8_t>(0, i) = uint8_t(i);
  cv::Mat jet;
  cv::applyColorMap(ramp, jet, cv::COLORMAP_JET);
  return jet;
}

void DrawTracks(const std::string& path, const PtvResult& r, bool kept_only) {
  cv::Mat img = r.first_frame.empty() ? cv::Mat(r.search_mask.size(), CV_8UC3, cv::Scalar(0, 0, 0)) : r.first_frame.clone();
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(r.search_mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  cv::drawContours(img, contours, -1, cv::Scalar(255, 255, 0), 2);
  const double lo = r.report.speed_p10_m_s, hi = r.report.speed_p90_m_s;
  const cv::Mat jet = JetColours();
  for (size_t k = 0; k < r.tracks.size(); ++k) {
    const TrackVelocity& v = r.velocities[k];
    const bool kept = v.rejected_by.empty();
    if (kept_only && !kept) continue;
    std::vector<cv::Point> pl;
    for (const auto& p : r.tracks[k].points) pl.emplace_back(int(std::lround(p.pixel.x())), int(std::lround(p.pixel.y())));
    if (pl.size() < 2) continue;
    const cv::Scalar color = kept_only ? SpeedColor(jet, v.speed_m_s, lo, hi) : (kept ? cv::Scalar(0, 220, 0) : cv::Scalar(0, 0, 255));
    cv::polylines(img, pl, false, color, 1, cv::LINE_AA);
    cv::circle(img, pl.back(), 2, color, cv::FILLED);
  }
  const std::string title = kept_only ? fmt::format("filtered tracks: {} (colour: speed {:.2f}..{:.2f} m/s, blue..red)",
                                                    r.report.tracks_kept, lo, hi)
                                      : fmt::format("raw tracks: {} (green kept, red rejected)", r.report.tracks_total);
  cv::putText(img, title, cv::Point(20, 40), cv::FONT_HERSHEY_SIMPLEX, 1.0, cv::Scalar(0, 0, 0), 4);
  cv::putText(img, title, cv::Point(20, 40), cv::FONT_HERSHEY_SIMPLEX, 1.0, cv::Scalar(255, 255, 255), 2);
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf)) ThrowProcessing("{}: PNG encoding failed", path);
  WriteFileAtomic(path, std::string(buf.begin(), buf.end()));
}

// The pictures of a PTV run (see WritePtvOutputs).
void WritePtvPictures(const std::string& dir, const PtvResult& r) {
  DrawTracks(JoinPath(dir, "tracks_raw.png"), r, false);
  DrawTracks(JoinPath(dir, "tracks_filtered.png"), r, true);
  {
    std::vector<uchar> buf;
    cv::imencode(".png", r.search_mask, buf);
    WriteFileAtomic(JoinPath(dir, "search_mask.png"), std::string(buf.begin(), buf.end()));
    if (!r.background.empty()) {
      cv::imencode(".png", r.background, buf);
      WriteFileAtomic(JoinPath(dir, "background.png"), std::string(buf.begin(), buf.end()));
    }
  }
  {
    // Plan view: arrows at the track centres, scaled so the median speed draws as ~1/20 of the extent.
    std::vector<double> x, y, dx, dy;
    double lo_x = 1e300, hi_x = -1e300, lo_y = 1e300, hi_y = -1e300;
    for (const auto& v : r.velocities) {
      if (!v.rejected_by.empty()) continue;
      x.push_back(v.center_in_world.x());
      y.push_back(v.center_in_world.y());
      lo_x = std::min(lo_x, x.back());
      hi_x = std::max(hi_x, x.back());
      lo_y = std::min(lo_y, y.back());
      hi_y = std::max(hi_y, y.back());
    }
    const double extent = std::max(hi_x - lo_x, hi_y - lo_y);
    const double scale_s = r.report.speed_median_m_s > 0 && extent > 0 ? extent / 20 / r.report.speed_median_m_s : 1.0;
    std::vector<double> speed;
    for (const auto& v : r.velocities) {
      if (!v.rejected_by.empty()) continue;
      dx.push_back(v.velocity_m_s.x() * scale_s);
      dy.push_back(v.velocity_m_s.y() * scale_s);
      speed.push_back(v.speed_m_s);
    }
    SvgPlot plot(fmt::format("PTV surface velocities: {} tracks, median {:.3f} m/s (arrow = {:.2f} s of flow)",
                             x.size(), r.report.speed_median_m_s, scale_s),
                 "X (m)", "Y (m)");
    plot.SetEqualAspect(true);
    plot.AddPoints(x, y, "#999999", 1.0);
    plot.AddArrows(x, y, dx, dy, speed, "speed (m/s)");
    plot.Save(JoinPath(dir, "velocity_plan.svg"), 1000, 800);
  }
}

}  // namespace

void WritePtvOutputs(const std::string& dir, const Json& effective_options, const PtvResult& r, const std::string& crs,
                     const Json& extra) {
  EnsureDirectory(dir);
  // The pictures (PNG encoding of two 1080p track drawings, the mask, the background, the plan) are written
  // on a second thread while this one writes the tables: on a 10 s clip that halves the ~0.8 s of outputs.
  // get() below rethrows the pictures' error, if any, after the tables are done.
  std::future<void> pictures = std::async(std::launch::async, [&] { WritePtvPictures(dir, r); });
  WriteTrackCsv(JoinPath(dir, "tracks_raw.csv"), r, false);
  WriteTrackCsv(JoinPath(dir, "tracks_filtered.csv"), r, true);
  {
    std::vector<std::vector<std::string>> rows;
    for (size_t k = 0; k < r.tracks.size(); ++k) {
      const Track& t = r.tracks[k];
      const TrackVelocity& v = r.velocities[k];
      rows.push_back({std::to_string(t.id), F(v.center_in_world.x(), 4), F(v.center_in_world.y(), 4),
                      F(v.center_in_world.z(), 4), F(v.velocity_m_s.x(), 5), F(v.velocity_m_s.y(), 5),
                      F(v.speed_m_s, 5), F(v.direction_deg, 2), std::to_string(t.points.size()), std::to_string(v.points),
                      F(v.duration_s, 4), F(t.points.front().pixel.x(), 2), F(t.points.front().pixel.y(), 2),
                      F(t.points.back().pixel.x(), 2), F(t.points.back().pixel.y(), 2), t.stop_reason,
                      v.rejected_by.empty() ? "kept" : v.rejected_by});
    }
    WriteCsv(JoinPath(dir, "velocities.csv"),
             {"track_id", "X", "Y", "Z", "vx_m_s", "vy_m_s", "speed_m_s", "direction_deg", "points", "points_georef",
              "duration_s", "x0_px", "y0_px", "x1_px", "y1_px", "stop_reason", "status"},
             rows);
  }
  {
    Json fc;
    fc["type"] = "FeatureCollection";
    fc["name"] = "ptv_tracks";
    if (!crs.empty()) {
      std::string urn = crs;
      if (crs.rfind("EPSG:", 0) == 0) urn = "urn:ogc:def:crs:EPSG::" + crs.substr(5);
      fc["crs"] = {{"type", "name"}, {"properties", {{"name", urn}}}};
    }
    Json feats = Json::array();
    for (size_t k = 0; k < r.tracks.size(); ++k) {
      const TrackVelocity& v = r.velocities[k];
      if (!v.rejected_by.empty()) continue;
      Json coords = Json::array();
      for (const auto& w : v.points_in_world)
        if (w.allFinite()) coords.push_back({std::round(w.x() * 1e4) / 1e4, std::round(w.y() * 1e4) / 1e4,
                                             std::round(w.z() * 1e4) / 1e4});
      feats.push_back({{"type", "Feature"},
                       {"geometry", {{"type", "LineString"}, {"coordinates", coords}}},
                       {"properties", {{"track_id", v.track_id}, {"speed_m_s", v.speed_m_s},
                                       {"direction_deg", v.direction_deg}, {"vx_m_s", v.velocity_m_s.x()},
                                       {"vy_m_s", v.velocity_m_s.y()}, {"points", v.points},
                                       {"duration_s", v.duration_s}}}});
    }
    fc["features"] = feats;
    WriteFileAtomic(JoinPath(dir, "tracks.geojson"), fc.dump());  // compact: a 10 s clip has ~10^5 points
  }
  Json summary = r.report.ToJson();
  for (auto it = extra.begin(); it != extra.end(); ++it) summary[it.key()] = it.value();
  WriteJsonFile(JoinPath(dir, "summary.json"), summary);
  pictures.get();
  WriteEffectiveOptions(dir, "ptv", effective_options);
}

}  // namespace rivermetry
