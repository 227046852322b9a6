#include "velocimetry/frame_source.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <filesystem>
#include <mutex>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "core/log.h"

namespace rivermetry {

void FrameSourceOptions::Check() const {
  RM_CHECK_OPTION(!path.empty(), "frames.path", "''");
  RM_CHECK_OPTION(std::isfinite(frame_rate_override_hz) && frame_rate_override_hz >= 0, "frames.frame_rate_override_hz",
                  frame_rate_override_hz);
  RM_CHECK_OPTION(std::isfinite(folder_frame_rate_hz) && folder_frame_rate_hz >= 0, "frames.folder_frame_rate_hz",
                  folder_frame_rate_hz);
  RM_CHECK_OPTION(first_frame >= 0, "frames.first_frame", first_frame);
  RM_CHECK_OPTION(max_frames == -1 || max_frames >= 2, "frames.max_frames", max_frames);
  RM_CHECK_OPTION(max_read_retries >= 0, "frames.max_read_retries", max_read_retries);
  RM_CHECK_OPTION(queue_frames >= 1 && queue_frames <= 256, "frames.queue_frames", queue_frames);
  RM_CHECK_OPTION(duplicate_max_mean_abs_diff >= 0, "frames.duplicate_max_mean_abs_diff", duplicate_max_mean_abs_diff);
}

std::vector<std::string> ListImageFiles(const std::string& folder) {
  namespace fs = std::filesystem;
  std::vector<std::string> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    if (!e.is_regular_file()) continue;
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tif" || ext == ".tiff" || ext == ".bmp")
      files.push_back(e.path().string());
  }
  if (ec) ThrowInput("{}: cannot list the folder of frames ({})", folder, ec.message());
  std::sort(files.begin(), files.end());
  return files;
}

namespace {

// Mean absolute difference over every 4th row (enough to tell a duplicated frame from a new one).
double MeanAbsDiffSampled(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size()) return 1e9;
  double sum = 0;
  int64_t n = 0;
  for (int r = 0; r < a.rows; r += 4) {
    const uint8_t* pa = a.ptr<uint8_t>(r);
    const uint8_t* pb = b.ptr<uint8_t>(r);
    int s = 0;
    for (int c = 0; c < a.cols; ++c) s += std::abs(int(pa[c]) - int(pb[c]));
    sum += s;
    n += a.cols;
  }
  return n > 0 ? sum / double(n) : 0.0;
}

}  // namespace

struct FrameSource::Impl {
  FrameSourceOptions options;
  FrameSourceReport report;
  cv::VideoCapture capture;
  std::vector<std::string> files;
  double rate_hz = 0;        // frame rate used for index-based timestamps
  bool use_container_time = false;

  std::thread producer;
  std::mutex mutex;
  std::condition_variable cv_not_full, cv_not_empty;
  std::deque<Frame> queue;
  bool producer_done = false;
  bool stop = false;
  std::exception_ptr error;
  cv::Mat first_color;
  int64_t delivered = 0;
  double first_time_raw = NAN;
  double last_time_s = NAN;

  // Reads the next raw frame (colour or grey as decoded); false at the end of the stream.
  bool ReadRaw(int64_t* index, cv::Mat* image, double* raw_time_s, int64_t* next_index, double* last_raw) {
    if (report.is_folder) {
      while (*next_index < int64_t(files.size())) {
        const int64_t i = (*next_index)++;
        *image = cv::imread(files[i], cv::IMREAD_COLOR);
        if (image->empty()) {
          LogWarning("frames: cannot read image {} (skipped)", files[i]);
          continue;
        }
        if (image->cols != report.width || image->rows != report.height)
          ThrowInput("{}: image size {}x{} differs from the first frame's {}x{}", files[i], image->cols, image->rows,
                     report.width, report.height);
        *index = i;
        *raw_time_s = double(i) / rate_hz;
        return true;
      }
      return false;
    }
    int failures = 0;
    while (true) {
      if (capture.read(*image) && !image->empty()) {
        if (failures > 0) report.failed_reads_recovered += failures;
        *index = (*next_index)++;
        double t = double(*index) / rate_hz;
        if (use_container_time) {
          const double ms = capture.get(cv::CAP_PROP_POS_MSEC);
          const double tc = ms / 1000.0;
          if (std::isfinite(tc) && (std::isnan(*last_raw) || tc > *last_raw)) {
            t = tc;
          } else {
            ++report.non_monotonic_timestamps;
            t = (std::isnan(*last_raw) ? 0.0 : *last_raw) + 1.0 / rate_hz;
          }
        }
        *last_raw = t;
        *raw_time_s = t;
        return true;
      }
      if (++failures > options.max_read_retries) return false;
      // A failed read inside a damaged file: the frame is lost but the index still advances.
      ++(*next_index);
    }
  }

  void Produce() {
    try {
      int64_t next_index = 0;
      double last_raw = NAN;
      cv::Mat image, gray, previous_gray;
      int64_t delivered_local = 0;
      while (true) {
        {
          std::lock_guard<std::mutex> lock(mutex);
          if (stop) break;
        }
        if (options.max_frames > 0 && delivered_local >= options.max_frames) break;
        const auto t0 = std::chrono::steady_clock::now();
        int64_t index = 0;
        double raw_time = 0;
        if (!ReadRaw(&index, &image, &raw_time, &next_index, &last_raw)) break;
        ++report.frames_read;
        if (index < options.first_frame) {
          ++report.frames_skipped_before_first;
          continue;
        }
        gray = cv::Mat();  // a new buffer per frame, handed on without a copy (the consumer keeps frames)
        if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
        else if (image.channels() == 4) cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
        else gray = image.clone();
        if (gray.depth() != CV_8U) ThrowInput("{}: frames must be 8-bit (got depth {})", options.path, gray.depth());
        if (options.skip_duplicates && !previous_gray.empty() &&
            MeanAbsDiffSampled(gray, previous_gray) <= options.duplicate_max_mean_abs_diff) {
          ++report.duplicates_dropped;
          continue;
        }
        Frame f;
        f.index = index;
        if (std::isnan(first_time_raw)) first_time_raw = raw_time;
        f.time_s = raw_time - first_time_raw;
        f.gray = gray;
        previous_gray = f.gray;
        if (delivered_local == 0 && options.keep_first_color) {
          std::lock_guard<std::mutex> lock(mutex);
          first_color = image.channels() == 3 ? image.clone() : cv::Mat();
          if (first_color.empty()) cv::cvtColor(gray, first_color, cv::COLOR_GRAY2BGR);
        }
        report.decode_seconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        ++delivered_local;
        std::unique_lock<std::mutex> lock(mutex);
        cv_not_full.wait(lock, [&] { return stop || int(queue.size()) < options.queue_frames; });
        if (stop) break;
        queue.push_back(std::move(f));
        cv_not_empty.notify_one();
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex);
      error = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(mutex);
    producer_done = true;
    cv_not_empty.notify_all();
  }
};

FrameSource::FrameSource(const FrameSourceOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  Impl& s = *impl_;
  s.options = options;
  s.report.path = options.path;
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(options.path, ec)) ThrowInput("{}: no such video file or folder of frames", options.path);
  if (fs::is_directory(options.path, ec)) {
    s.report.is_folder = true;
    s.files = ListImageFiles(options.path);
    if (s.files.empty()) ThrowInput("{}: the folder holds no image files (png, jpg, tif, bmp)", options.path);
    const cv::Mat first = cv::imread(s.files.front(), cv::IMREAD_UNCHANGED);
    if (first.empty()) ThrowInput("{}: cannot read the first frame", s.files.front());
    s.report.width = first.cols;
    s.report.height = first.rows;
    s.report.container_frame_count = int64_t(s.files.size());
    s.rate_hz = options.frame_rate_override_hz > 0 ? options.frame_rate_override_hz : options.folder_frame_rate_hz;
    if (!(s.rate_hz > 0))
      ThrowInput("{}: a folder of frames needs a frame rate (frames.folder_frame_rate_hz or the override; got 0)",
                 options.path);
  } else {
    if (!s.capture.open(options.path, cv::CAP_FFMPEG) || !s.capture.isOpened())
      ThrowInput("{}: cannot open the video (not a video, unsupported codec, or truncated before its index)",
                 options.path);
    s.report.width = int(s.capture.get(cv::CAP_PROP_FRAME_WIDTH));
    s.report.height = int(s.capture.get(cv::CAP_PROP_FRAME_HEIGHT));
    s.report.container_frame_rate_hz = s.capture.get(cv::CAP_PROP_FPS);
    s.report.container_frame_count = int64_t(s.capture.get(cv::CAP_PROP_FRAME_COUNT));
    if (s.report.width <= 0 || s.report.height <= 0)
      ThrowInput("{}: the video reports no frame size ({}x{})", options.path, s.report.width, s.report.height);
    if (options.frame_rate_override_hz > 0) {
      s.rate_hz = options.frame_rate_override_hz;
    } else {
      const double fps = s.report.container_frame_rate_hz;
      if (!(std::isfinite(fps) && fps > 0 && fps < 10000))
        ThrowInput("{}: the container's frame rate is {} (give frames.frame_rate_override_hz)", options.path, fps);
      s.rate_hz = fps;
      s.use_container_time = true;
    }
  }
  s.report.timestamps_from_container = s.use_container_time;
  s.producer = std::thread([this] { impl_->Produce(); });
}

FrameSource::~FrameSource() {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->stop = true;
    impl_->cv_not_full.notify_all();
  }
  if (impl_->producer.joinable()) impl_->producer.join();
}

bool FrameSource::Next(Frame* frame) {
  Impl& s = *impl_;
  std::unique_lock<std::mutex> lock(s.mutex);
  s.cv_not_empty.wait(lock, [&] { return !s.queue.empty() || s.producer_done; });
  if (s.error) std::rethrow_exception(s.error);
  if (s.queue.empty()) {
    if (s.delivered == 0)
      ThrowInput("{}: no readable frame{} (read {} frames, skipped {} before frames.first_frame = {})", s.options.path,
                 s.report.is_folder ? " in the folder" : " in the video", s.report.frames_read,
                 s.report.frames_skipped_before_first, s.options.first_frame);
    return false;
  }
  *frame = std::move(s.queue.front());
  s.queue.pop_front();
  s.cv_not_full.notify_one();
  if (s.delivered > 0) {
    const double gap = frame->time_s - s.last_time_s;
    if (s.delivered == 1) s.report.min_frame_gap_s = s.report.max_frame_gap_s = gap;
    s.report.min_frame_gap_s = std::min(s.report.min_frame_gap_s, gap);
    s.report.max_frame_gap_s = std::max(s.report.max_frame_gap_s, gap);
  }
  s.last_time_s = frame->time_s;
  ++s.delivered;
  return true;
}

int FrameSource::width() const { return impl_->report.width; }
int FrameSource::height() const { return impl_->report.height; }

cv::Mat FrameSource::first_color() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->first_color;
}

FrameSourceReport FrameSource::report() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  FrameSourceReport r = impl_->report;
  r.frames_delivered = impl_->delivered;
  if (impl_->delivered > 1 && impl_->last_time_s > 0)
    r.effective_frame_rate_hz = double(impl_->delivered - 1) / impl_->last_time_s;
  return r;
}

}  // namespace rivermetry
