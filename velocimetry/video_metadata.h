// What a video's container says about it, through FFmpeg's demuxer library (libavformat): the recording time that
// cameras and phones write (`creation_time`, MP4/MOV `mvhd` and stream tags, Matroska `DATE_UTC`...), its duration
// and frame rate. A station batch (apps/batch.h) dates its clips by it when their names carry no time.
#pragma once

#include <optional>
#include <string>

namespace rivermetry {

struct VideoContainerInfo {
  std::optional<double> creation_time_unix_s;  // UTC; nullopt when the container records none
  std::string creation_time_text;              // as the container gives it ("" when none)
  double duration_s = 0;                       // 0 when unknown
  std::string format;                          // demuxer name, e.g. "mov,mp4,m4a,3gp,3g2,mj2"
};

// Opens the container only (no decoding). InputError naming the file when it does not exist or FFmpeg cannot open
// it as a video container; a creation time that is present but not an ISO 8601 time is reported in
// creation_time_text with creation_time_unix_s unset.
VideoContainerInfo ReadVideoContainerInfo(const std::string& path);

}  // namespace rivermetry
