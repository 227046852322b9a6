#include "velocimetry/video_metadata.h"

#include <cstdlib>

#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/time_util.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

// A short clip written by OpenCV (as the simulator writes them: no creation time), and the same clip remuxed by the
// ffmpeg program with the creation_time a camera writes (the independent writer).
TEST(VideoMetadata, ReadsTheCreationTimeFfmpegWrote) {
  // The ffmpeg program is one of scripts/install_deps.sh's packages: its absence is a broken install, not a skip.
  ASSERT_EQ(std::system("ffmpeg -version > /dev/null 2>&1"), 0) << "the ffmpeg program is missing (install_deps.sh)";
  const std::string dir = testing::TempDir("video_metadata");
  const std::string plain = dir + "/plain.mp4", dated = dir + "/dated.mp4", mkv = dir + "/dated.mkv";
  {
    cv::VideoWriter w(plain, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), 25.0, cv::Size(64, 48));
    ASSERT_TRUE(w.isOpened());
    cv::Mat f(48, 64, CV_8UC3);
    for (int i = 0; i < 10; ++i) {
      f.setTo(cv::Scalar(10 * i, 20, 30));
      w.write(f);
    }
  }
  const VideoContainerInfo p = ReadVideoContainerInfo(plain);
  EXPECT_FALSE(p.creation_time_unix_s.has_value()) << p.creation_time_text;
  EXPECT_NEAR(p.duration_s, 0.4, 0.05);
  EXPECT_NE(p.format.find("mp4"), std::string::npos) << p.format;
  for (const auto& [out, tag] : {std::pair{dated, "2026-06-01T10:30:15.000000Z"}, std::pair{mkv, "2026-06-01T10:30:15Z"}}) {
    const std::string cmd = "ffmpeg -loglevel error -y -i " + plain + " -c copy -metadata creation_time=" + tag + " " + out;
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const VideoContainerInfo d = ReadVideoContainerInfo(out);
    ASSERT_TRUE(d.creation_time_unix_s.has_value()) << out << ": '" << d.creation_time_text << "'";
    EXPECT_EQ(FormatIsoTime(*d.creation_time_unix_s), "2026-06-01T10:30:15Z") << out;
  }
}

TEST(VideoMetadata, NotAVideoIsAnInputErrorNamingTheFile) {
  const std::string dir = testing::TempDir("video_metadata_bad");
  WriteFileAtomic(dir + "/notes.mp4", "this is not a video");
  try {
    ReadVideoContainerInfo(dir + "/notes.mp4");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("notes.mp4: FFmpeg cannot open it"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadVideoContainerInfo(dir + "/missing.mp4"), InputError);
}

}  // namespace
}  // namespace rivermetry
