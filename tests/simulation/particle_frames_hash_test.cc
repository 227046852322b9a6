// Guards the particle videos bit for bit: the PTV accuracy figures in README.md were measured on them, so
// a change of the renderer that alters a single pixel of the default (particle) content must be deliberate.
// The hashes below were recorded on main before the texture-only content was added (commit ac29464).
#include <cstdint>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "simulation/survey.h"
#include "simulation/video.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

uint64_t Fnv1a(uint64_t h, const cv::Mat& bgr) {
  for (int y = 0; y < bgr.rows; ++y) {
    const uint8_t* p = bgr.ptr<uint8_t>(y);
    for (size_t i = 0; i < size_t(bgr.cols) * bgr.channels(); ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  }
  return h;
}

TEST(ParticleVideo, FramesAreBitForBitUnchanged) {
  const VirtualRiver river{SceneOptions{}};
  const Appearance appearance(river, AppearanceOptions{});
  SurveyOptions so = SurveyPreset("small");
  so.video_width = 320;
  so.video_height = 180;
  so.video_focal_px = 235.0;
  VideoOptions vo = so.video;
  vo.duration_s = 0.2;  // 5 frames per view, with particles and glare (the default content)
  vo.reference_supersampling = 1;
  vo.glare_per_s_m2 = 0.5;
  std::vector<uint64_t> hash(2, 0xcbf29ce484222325ull);
  RenderVideos(river, appearance, DefaultVideoViews(river, so), vo, testing::TempDir("particle_hash"),
               [&](int v, int, const cv::Mat& bgr) { hash[v] = Fnv1a(hash[v], bgr); });
  std::printf("particle frame hashes: fixed %016llx uav %016llx\n", (unsigned long long)hash[0],
              (unsigned long long)hash[1]);
  EXPECT_EQ(hash[0], 0x78a3318ab05c43d5ull);
  EXPECT_EQ(hash[1], 0xd5a739cfdeb38554ull);
}

}  // namespace
}  // namespace rivermetry
