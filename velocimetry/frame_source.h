// Frame source for PTV: a video file (OpenCV VideoCapture / FFmpeg) or a folder of images, streamed as
// 8-bit grey frames with true timestamps. Never loads a whole clip: a producer thread decodes ahead into a
// small bounded queue while the consumer tracks.
//
// Timestamps: each frame's own CAP_PROP_POS_MSEC (variable frame rate files exist), or index / rate when
// `frame_rate_override_hz` is set (containers that lie) or when the container gives no usable timestamps.
// CAP_PROP_FRAME_COUNT is never trusted: the stream is read until it really ends. A failed read is
// retried (corruption mid-file: PITFALLS), and duplicated frames (a frame identical to its predecessor,
// which would give zero displacement) are detected, counted and skipped.
//
// Lens distortion is NOT removed from frames: tracking runs in the original frames and only track points
// are undistorted later (Camera::PixelToRay).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include "core/options.h"

namespace rivermetry {

struct FrameSourceOptions {
  std::string path;                    // video file, or a folder of images (sorted by name)
  double frame_rate_override_hz = 0;   // > 0: timestamps = (index - first) / rate; 0: from the container
  double folder_frame_rate_hz = 0;     // frame rate of an image folder (required for folders unless override)
  int first_frame = 0;                 // index of the first frame used (frames before are decoded and dropped)
  int max_frames = -1;                 // number of frames delivered at most (-1: to the end of the stream)
  int max_read_retries = 25;           // consecutive failed reads tolerated before the stream counts as ended
  int queue_frames = 6;                // decoded frames buffered by the producer thread
  bool skip_duplicates = true;         // drop a frame identical to its predecessor (counted in the report)
  double duplicate_max_mean_abs_diff = 0.05;  // grey levels: mean |difference| at or below this = duplicate
  bool keep_first_color = true;        // keep the first delivered frame in colour (for the pictures)
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (velocimetry/options.cc).
void DescribeOptions(OptionGroup g, FrameSourceOptions& o);

struct Frame {
  int64_t index = 0;    // index of the frame in the source (0 = first frame of the file/folder)
  double time_s = 0;    // timestamp, seconds from the first delivered frame
  cv::Mat gray;         // CV_8UC1, original (distorted) frame
};

struct FrameSourceReport {
  std::string path;
  bool is_folder = false;
  int width = 0, height = 0;
  double container_frame_rate_hz = 0;   // what the container claims
  int64_t container_frame_count = 0;    // what the container claims (not trusted)
  double effective_frame_rate_hz = 0;   // delivered frames / (last time - first time) * (n-1)/n style
  bool timestamps_from_container = false;
  int64_t frames_read = 0;              // successfully decoded frames (including skipped ones)
  int64_t frames_delivered = 0;
  int64_t frames_skipped_before_first = 0;
  int64_t duplicates_dropped = 0;
  int64_t failed_reads_recovered = 0;   // read() failures followed by a successful read
  int64_t non_monotonic_timestamps = 0; // container timestamps that went backwards (replaced by index/rate)
  double min_frame_gap_s = 0, max_frame_gap_s = 0;
  double decode_seconds = 0;            // producer thread busy time (decode + grey conversion)
};

// Streams frames. Construction opens the source and reads its properties (InputError naming the path for
// a missing/unreadable/empty source or a zero frame rate); Next() delivers frames in order.
class FrameSource {
 public:
  explicit FrameSource(const FrameSourceOptions& options);
  ~FrameSource();
  FrameSource(const FrameSource&) = delete;
  FrameSource& operator=(const FrameSource&) = delete;

  // The next frame; false at the end of the stream (or after max_frames).
  bool Next(Frame* frame);
  int width() const;
  int height() const;
  // First delivered frame in colour (empty before the first Next() or if keep_first_color is false).
  cv::Mat first_color() const;
  // Report so far (complete after Next() returned false).
  FrameSourceReport report() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Lists the image files (png, jpg, jpeg, tif, tiff, bmp) of a folder sorted by name.
std::vector<std::string> ListImageFiles(const std::string& folder);

}  // namespace rivermetry
