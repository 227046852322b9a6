#include "sfm/colmap_model.h"

#include <fstream>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "tests/sfm/synthetic_scene.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

void ExpectModelsEqual(const ColmapModel& a, const ColmapModel& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  ASSERT_EQ(a.images.size(), b.images.size());
  ASSERT_EQ(a.points3d.size(), b.points3d.size());
  for (const auto& [id, c] : a.cameras) {
    const auto& d = b.cameras.at(id);
    EXPECT_EQ(c.model, d.model);
    EXPECT_EQ(c.width, d.width);
    EXPECT_EQ(c.height, d.height);
    EXPECT_EQ(c.params, d.params);  // bit-exact
  }
  for (const auto& [id, im] : a.images) {
    const auto& jm = b.images.at(id);
    EXPECT_EQ(im.name, jm.name);
    EXPECT_EQ(im.camera_id, jm.camera_id);
    EXPECT_EQ(im.rotation.coeffs(), jm.rotation.coeffs());
    EXPECT_EQ(im.translation, jm.translation);
    ASSERT_EQ(im.points2d.size(), jm.points2d.size());
    for (size_t k = 0; k < im.points2d.size(); ++k) {
      EXPECT_EQ(im.points2d[k].xy, jm.points2d[k].xy);
      EXPECT_EQ(im.points2d[k].point3d_id, jm.points2d[k].point3d_id);
    }
  }
  for (const auto& [id, p] : a.points3d) {
    const auto& q = b.points3d.at(id);
    EXPECT_EQ(p.xyz, q.xyz);
    EXPECT_EQ(p.r, q.r);
    EXPECT_EQ(p.error, q.error);
    ASSERT_EQ(p.track.size(), q.track.size());
    for (size_t k = 0; k < p.track.size(); ++k) {
      EXPECT_EQ(p.track[k].image_id, q.track[k].image_id);
      EXPECT_EQ(p.track[k].point2d_idx, q.track[k].point2d_idx);
    }
  }
}

ColmapModel SmallModel() {
  auto s = testing::MakeSyntheticSurvey(150, 0.09);
  ColmapModel m = testing::ToArbitraryFrame(s.model_true, testing::SomeSimilarity(s.offset));
  m.points3d.begin()->second.error = 0.1234567890123;
  m.images.begin()->second.name = "sub dir/with space.jpg";
  return m;
}

TEST(ColmapModel, TextRoundTripIsExact) {
  const ColmapModel m = SmallModel();
  const std::string dir = testing::TempDir("sfm_model_text");
  WriteColmapModelText(m, dir);
  const ColmapModel r = ReadColmapModel(dir);
  ExpectModelsEqual(m, r);
}

TEST(ColmapModel, BinaryRoundTripIsExact) {
  const ColmapModel m = SmallModel();
  const std::string dir = testing::TempDir("sfm_model_bin");
  WriteColmapModelBinary(m, dir);
  const ColmapModel r = ReadColmapModelBinary(dir);
  ExpectModelsEqual(m, r);
  // text -> binary -> text stays identical too
  const std::string dir2 = testing::TempDir("sfm_model_bin2txt");
  WriteColmapModelText(r, dir2);
  ExpectModelsEqual(m, ReadColmapModelText(dir2));
}

TEST(ColmapModel, CameraConversionShiftsHalfPixel) {
  ColmapCamera c;
  c.camera_id = 1;
  c.model = "PINHOLE";
  c.width = 640;
  c.height = 480;
  c.params = {500, 510, 320, 240};
  const Camera cam = c.ToCamera();
  EXPECT_DOUBLE_EQ(cam.cx, 319.5);
  EXPECT_DOUBLE_EQ(cam.cy, 239.5);
  EXPECT_EQ(KeypointToPixel({0.5, 0.5}), Eigen::Vector2d(0, 0));
}

TEST(ColmapModel, RandomBytesAsPoints3DFailFastWithoutHugeAllocation) {
  std::mt19937 rng(1);
  std::string bytes(5000, '\0');
  for (auto& c : bytes) c = static_cast<char>(rng());
  ColmapModel m;
  try {
    ParseColmapPoints3DBinary(bytes, "random.bin", &m);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("random.bin"), std::string::npos) << e.what();
  }
}

TEST(ColmapModel, PatchedCountsAndTruncationAreErrors) {
  const ColmapModel m = SmallModel();
  const std::string dir = testing::TempDir("sfm_model_corrupt");
  WriteColmapModelBinary(m, dir);
  std::string images = ReadFileToString(dir + "/images.bin");
  std::string patched = images;
  const uint64_t huge = uint64_t(1) << 40;
  std::memcpy(patched.data(), &huge, 8);
  ColmapModel out;
  EXPECT_THROW(ParseColmapImagesBinary(patched, "images.bin", &out), InputError);
  out = ColmapModel();
  EXPECT_THROW(ParseColmapImagesBinary(images.substr(0, images.size() / 2), "images.bin", &out), InputError);
  std::string cams = ReadFileToString(dir + "/cameras.bin");
  out = ColmapModel();
  EXPECT_THROW(ParseColmapCamerasBinary(cams.substr(0, cams.size() - 3), "cameras.bin", &out), InputError);
  // NaN focal length
  std::string nan_cam = cams;
  const double nan = std::nan("");
  std::memcpy(nan_cam.data() + 8 + 4 + 4 + 8 + 8, &nan, 8);
  out = ColmapModel();
  EXPECT_THROW(ParseColmapCamerasBinary(nan_cam, "cameras.bin", &out), InputError);
  // trailing garbage
  out = ColmapModel();
  EXPECT_THROW(ParseColmapCamerasBinary(cams + "xx", "cameras.bin", &out), InputError);
}

TEST(ColmapModel, TextErrorsNameFileAndLine) {
  ColmapModel m;
  try {
    ParseColmapCamerasText("# c\n1 PINHOLE 640 480 500 nan 320 240\n", "cameras.txt", &m);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cameras.txt:2"), std::string::npos) << e.what();
  }
  m = ColmapModel();
  EXPECT_THROW(ParseColmapCamerasText("1 NOPE 640 480 500\n", "c.txt", &m), InputError);
  m = ColmapModel();
  EXPECT_THROW(ParseColmapImagesText("1 1 0 0 0 0 0 0 1 a.jpg\n1.0 2.0\n", "i.txt", &m), InputError);
  m = ColmapModel();
  EXPECT_THROW(ParseColmapImagesText("1 0 0 0 0 0 0 0 1 a.jpg\n\n", "i.txt", &m), InputError);  // zero quaternion
  m = ColmapModel();
  EXPECT_THROW(ParseColmapPoints3DText("1 0 0 0 300 0 0 0.5\n", "p.txt", &m), InputError);
}

TEST(ColmapModel, DanglingReferencesAreErrors) {
  ColmapModel m = SmallModel();
  m.points3d.begin()->second.track.push_back({999, 0});
  EXPECT_THROW(m.Validate("model"), InputError);
  m = SmallModel();
  m.images.begin()->second.camera_id = 42;
  EXPECT_THROW(m.Validate("model"), InputError);
}

TEST(ColmapModel, TransformMovesPosesAndPointsConsistently) {
  auto s = testing::MakeSyntheticSurvey(50);
  const Sim3d sim = testing::SomeSimilarity(s.offset);
  const ColmapModel m = testing::ToArbitraryFrame(s.model_true, sim);
  const Camera cam = s.camera;
  for (const auto& [pid, p] : m.points3d)
    for (const auto& t : p.track) {
      const auto& im = m.images.at(t.image_id);
      const Eigen::Vector2d uv = cam.Project(im.CamFromWorld().Apply(p.xyz));
      EXPECT_LT((uv - KeypointToPixel(im.points2d[t.point2d_idx].xy)).norm(), 1e-6);
    }
}

}  // namespace
}  // namespace rivermetry
