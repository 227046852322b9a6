#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "refraction/camera_set.h"
#include "testing/refraction_synthetic.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

TEST(CameraSet, JsonRoundTripAndLookup) {
  SurveyGridOptions g;
  g.k1 = -0.02;
  const CameraSet set(MakeSurveyGrid(g));
  const std::string dir = testing::TempDir("camera_set");
  WriteCameraSetJson(dir + "/cameras.json", set);
  const CameraSet back = ReadCameraSetJson(dir + "/cameras.json");
  ASSERT_EQ(back.size(), set.size());
  for (size_t i = 0; i < set.size(); ++i) {
    EXPECT_EQ(back.image(i).image_id, set.image(i).image_id);
    EXPECT_LT((back.center_in_world(i) - set.center_in_world(i)).norm(), 1e-9);
    EXPECT_EQ(back.image(i).camera.k1, -0.02);
    EXPECT_EQ(back.IndexOf(set.image(i).image_id), static_cast<int>(i));
  }
  EXPECT_EQ(back.IndexOf(9999), -1);
  EXPECT_EQ(back.IndexOf(-3), -1);
}

TEST(CameraSet, ReadsTheQuaternionLayoutWithSharedCameras) {
  const Json j = Json::parse(R"({"cameras": {"1": {"width": 100, "height": 80, "fx": 90, "fy": 90, "cx": 49.5, "cy": 39.5}},
    "images": [{"image_id": 5000000, "name": "a.jpg", "camera_id": 1,
                "cam_from_world": {"qw": 1, "qx": 0, "qy": 0, "qz": 0, "tx": 1, "ty": 2, "tz": 3}},
               {"image_id": 2, "camera_id": "1",
                "cam_from_world": {"qw": 0, "qx": 1, "qy": 0, "qz": 0, "tx": 0, "ty": 0, "tz": 0}}]})");
  const CameraSet s = CameraSetFromJson(j, "test.json");
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s.IndexOf(5000000), 0);
  EXPECT_EQ(s.IndexOf(2), 1);
  EXPECT_LT((s.center_in_world(0) - Eigen::Vector3d(-1, -2, -3)).norm(), 1e-12);
}

TEST(CameraSet, BadInputNamesTheField) {
  auto expect_error = [](const std::string& text, const std::string& needle) {
    try {
      CameraSetFromJson(Json::parse(text), "cams.json");
      ADD_FAILURE() << "no error for " << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const std::string cam = R"("camera": {"width": 100, "height": 80, "fx": 90, "fy": 90, "cx": 49.5, "cy": 39.5})";
  const std::string pose = R"("cam_from_world": {"rotation_wxyz": [1, 0, 0, 0], "translation": [0, 0, 0]})";
  expect_error(R"({"images": []})", "'images' is empty");
  expect_error(R"({})", "missing array 'images'");
  expect_error(R"({"images": [{"id": 1, )" + pose + "}]}", "needs a 'camera'");
  expect_error(R"({"images": [{"id": 1, )" + cam + "}]}", "cam_from_world");
  expect_error(R"({"images": [{"id": 1, )" + cam + R"(, "cam_from_world": {"rotation_wxyz": [2, 0, 0, 0], "translation": [0, 0, 0]}}]})",
               "not unit length");
  expect_error(R"({"images": [{"id": 1, )" + cam + R"(, "cam_from_world": {"rotation_wxyz": [1, 0, 0], "translation": [0, 0, 0]}}]})",
               "rotation_wxyz");
  expect_error(R"({"images": [{"id": 1, "camera": {"width": 100, "height": 80, "fx": "a", "fy": 90, "cx": 1, "cy": 1}, )" + pose + "}]}",
               "'fx'");
  expect_error(R"({"images": [{"id": 1, )" + cam + ", " + pose + R"(}, {"id": 1, )" + cam + ", " + pose + "}]}",
               "duplicate image_id 1");
  expect_error(R"({"images": [{"id": -4, )" + cam + ", " + pose + "}]}", "image_id -4");
  EXPECT_THROW(ReadCameraSetJson("/nonexistent/cameras.json"), InputError);
}

}  // namespace
}  // namespace rivermetry

namespace rivermetry {
namespace {

TEST(CameraSeesPoint, RejectsPointsFoldedBackByDistortion) {
  Camera c;
  c.width = 1000;
  c.height = 800;
  c.fx = c.fy = 500;
  c.cx = 499.5;
  c.cy = 399.5;
  c.k1 = -0.3;  // r·(1 - 0.3 r²) peaks at r = 1.054; beyond it, points fold back towards the centre
  Eigen::Vector2d px;
  EXPECT_TRUE(CameraSeesPoint(c, Eigen::Vector3d(0.5, 0.3, 1.0), 0.0, &px));
  // r = 1.8: Project() lands inside the image (x = 0.8 r... folded), but the lens cannot image it.
  const Eigen::Vector3d far(1.8, 0.0, 1.0);
  const Eigen::Vector2d folded = c.Project(far);
  EXPECT_TRUE(c.IsInImage(folded));
  EXPECT_FALSE(CameraSeesPoint(c, far, 0.0, &px));
  EXPECT_FALSE(CameraSeesPoint(c, Eigen::Vector3d(0, 0, -1), 0.0, &px));
}

}  // namespace
}  // namespace rivermetry
