#include "core/camera_network.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

CameraNetwork SmallNetwork() {
  CameraNetwork n;
  n.crs = "EPSG:32633";
  n.local_origin = {412000, 5654000, 100};
  for (int k = 0; k < 3; ++k) {
    NetworkImage im;
    im.image_id = 10 + k;
    im.name = "img_" + std::to_string(k) + ".jpg";
    im.camera.width = 4000;
    im.camera.height = 3000;
    im.camera.fx = im.camera.fy = 3000 + k;
    im.camera.cx = 1999.5;
    im.camera.cy = 1499.5;
    im.camera.k1 = -0.03;
    im.camera.p2 = 1e-4;
    im.cam_from_world = Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * k + 3.0, Eigen::Vector3d(1, 0.2, 0).normalized())),
                                Eigen::Vector3d(-412000 + k, 5654000, 125.35));
    n.images.push_back(im);
  }
  return n;
}

std::string ErrorOf(const std::string& text) {
  try {
    CameraNetworkFromJson(Json::parse(text), "cams.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(CameraNetworkFile, RoundTripKeepsEveryField) {
  const CameraNetwork n = SmallNetwork();
  const std::string path = testing::TempDir("core_camera_network") + "/cameras.json";
  WriteCameraNetwork(path, n);
  const CameraNetwork r = ReadCameraNetwork(path);
  EXPECT_EQ(r.crs, n.crs);
  EXPECT_EQ(r.local_origin, n.local_origin);
  ASSERT_EQ(r.images.size(), n.images.size());
  for (size_t i = 0; i < n.images.size(); ++i) {
    const NetworkImage &a = n.images[i], &b = r.images[i];
    EXPECT_EQ(a.image_id, b.image_id);
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.camera.fx, b.camera.fx);
    EXPECT_EQ(a.camera.k1, b.camera.k1);
    EXPECT_EQ(a.camera.p2, b.camera.p2);
    EXPECT_EQ(a.cam_from_world.translation, b.cam_from_world.translation);
    EXPECT_LT(a.cam_from_world.rotation.angularDistance(b.cam_from_world.rotation), 1e-12);
  }
  EXPECT_EQ(r.Find(11)->name, "img_1.jpg");
  EXPECT_EQ(r.FindByName("img_2.jpg")->image_id, 12);
  EXPECT_EQ(r.Find(99), nullptr);
  EXPECT_EQ(CameraNetworkToJson(r)["format"], "rivermetry.cameras/1");
}

TEST(CameraNetworkFile, ReadsTheHandMadeVariants) {
  const CameraNetwork n = CameraNetworkFromJson(Json::parse(R"({
    "cameras": {"1": {"width": 100, "height": 80, "fx": 90, "fy": 90, "cx": 49.5, "cy": 39.5}},
    "images": [{"image_id": 7, "camera_id": 1,
                "cam_from_world": {"qw": 1, "qx": 0, "qy": 0, "qz": 0, "tx": 1, "ty": 2, "tz": 3}}]})"),
                                                "cams.json");
  ASSERT_EQ(n.images.size(), 1u);
  EXPECT_EQ(n.images[0].image_id, 7);
  EXPECT_EQ(n.images[0].name, "");
  EXPECT_EQ(n.images[0].camera.width, 100);
  EXPECT_EQ(n.crs, "");
  EXPECT_LT((CameraCenterInWorld(n.images[0].cam_from_world) - Eigen::Vector3d(-1, -2, -3)).norm(), 1e-12);
}

TEST(CameraNetworkFile, BadInputNamesTheFileAndField) {
  const std::string cam = R"("camera": {"width": 100, "height": 80, "fx": 90, "fy": 90, "cx": 49.5, "cy": 39.5})";
  const std::string pose = R"("cam_from_world": {"rotation_wxyz": [1, 0, 0, 0], "translation": [0, 0, 0]})";
  auto expect = [](const std::string& err, const std::string& needle) {
    EXPECT_NE(err.find("cams.json"), std::string::npos) << err;
    EXPECT_NE(err.find(needle), std::string::npos) << err;
  };
  expect(ErrorOf(R"({"format": "other/2", "images": []})"), "'format'");
  expect(ErrorOf(R"([1, 2])"), "JSON object");
  expect(ErrorOf(R"({})"), "missing array 'images'");
  expect(ErrorOf(R"({"images": []})"), "'images' is empty");
  expect(ErrorOf(R"({"images": [{)" + cam + ", " + pose + "}]}"), "images[0]: missing key 'image_id'");
  expect(ErrorOf(R"({"images": [{"id": 1.5, )" + cam + ", " + pose + "}]}"), "image_id 1.5");
  expect(ErrorOf(R"({"images": [{"id": 1, )" + cam + ", " + pose + R"(}, {"id": 1, )" + cam + ", " + pose + "}]}"),
         "images[1]: duplicate image_id 1");
  expect(ErrorOf(R"({"images": [{"id": 1, "name": 3, )" + cam + ", " + pose + "}]}"), "'name'");
  expect(ErrorOf(R"({"images": [{"id": 1, )" + pose + "}]}"), "needs a 'camera'");
  expect(ErrorOf(R"({"images": [{"id": 1, "camera": {"width": 100, "height": 80, "fx": "a", "fy": 90, "cx": 1, "cy": 1}, )" +
                 pose + "}]}"),
         "images[0].camera: key 'fx'");
  expect(ErrorOf(R"({"images": [{"id": 1, "camera": {"width": 100.5, "height": 80, "fx": 9, "fy": 90, "cx": 1, "cy": 1}, )" +
                 pose + "}]}"),
         "image size 100.5");
  expect(ErrorOf(R"({"images": [{"id": 1, )" + cam + "}]}"), "missing object 'cam_from_world'");
  expect(ErrorOf(R"({"images": [{"id": 1, )" + cam +
                 R"(, "cam_from_world": {"rotation_wxyz": [2, 0, 0, 0], "translation": [0, 0, 0]}}]})"),
         "images[0].cam_from_world: quaternion is not unit length");
  expect(ErrorOf(R"({"images": [{"id": 1, )" + cam +
                 R"(, "cam_from_world": {"rotation_wxyz": [1, 0, 0, 0], "translation": [0, "x", 0]}}]})"),
         "translation[1]");
  expect(ErrorOf(R"({"images": [{"id": 1, "camera_id": 4, )" + pose + "}]}"), "camera_id 4");
  try {
    ReadCameraNetwork("/nonexistent/cameras.json");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/cameras.json"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace rivermetry
