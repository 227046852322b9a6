#include "velocimetry/video_metadata.h"

extern "C" {
#include <libavformat/avformat.h>
#include <libavutil/dict.h>
#include <libavutil/error.h>
}

#include "core/error.h"
#include "core/file_util.h"
#include "core/time_util.h"

namespace rivermetry {
namespace {

std::string AvError(int code) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, buf, sizeof(buf));
  return buf;
}

const char* Tag(const AVDictionary* d, const char* key) {
  const AVDictionaryEntry* e = av_dict_get(d, key, nullptr, 0);
  return e != nullptr && e->value != nullptr && e->value[0] != '\0' ? e->value : nullptr;
}

}  // namespace

VideoContainerInfo ReadVideoContainerInfo(const std::string& path) {
  RequireReadableFile(path);
  AVFormatContext* ctx = nullptr;
  const int rc = avformat_open_input(&ctx, path.c_str(), nullptr, nullptr);
  if (rc < 0) ThrowInput("{}: FFmpeg cannot open it as a video container: {}", path, AvError(rc));
  struct Closer {
    AVFormatContext** c;
    ~Closer() { avformat_close_input(c); }
  } closer{&ctx};
  VideoContainerInfo info;
  info.format = ctx->iformat != nullptr && ctx->iformat->name != nullptr ? ctx->iformat->name : "";
  if (ctx->duration > 0) info.duration_s = static_cast<double>(ctx->duration) / AV_TIME_BASE;
  // The container's tag first, then the first stream that has one (some cameras tag the video track only).
  const char* text = Tag(ctx->metadata, "creation_time");
  if (text == nullptr) text = Tag(ctx->metadata, "DATE_UTC");
  for (unsigned i = 0; text == nullptr && i < ctx->nb_streams; ++i) text = Tag(ctx->streams[i]->metadata, "creation_time");
  if (text != nullptr) {
    info.creation_time_text = text;
    info.creation_time_unix_s = ParseIsoTime(text);
  }
  return info;
}

}  // namespace rivermetry
