// Process runner, EXIF GPS, camera network file and GNSS CSV.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/geodesy.h"
#include "sfm/camera_network.h"
#include "sfm/colmap_runner.h"
#include "sfm/exif.h"
#include "sfm/georef.h"
#include "sfm/process.h"
#include "tests/sfm/synthetic_scene.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

TEST(Process, ExitCodesStderrAndTimeout) {
  const std::string dir = testing::TempDir("sfm_process");
  ProcessOptions o;
  o.stderr_path = dir + "/err.log";
  ProcessResult r = RunProcess({"sh", "-c", "echo hello-err 1>&2; exit 3"}, o);
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_FALSE(r.ok());
  EXPECT_NE(FileTail(o.stderr_path).find("hello-err"), std::string::npos);
  try {
    CheckProcessResult("stage x", {"sh"}, r, o.stderr_path);
    FAIL();
  } catch (const ProcessingError& e) {
    EXPECT_NE(std::string(e.what()).find("exited with code 3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("hello-err"), std::string::npos) << e.what();
  }
  r = RunProcess({"true"}, o);
  EXPECT_TRUE(r.ok());
  o.timeout_s = 0.3;
  r = RunProcess({"sleep", "20"}, o);
  EXPECT_TRUE(r.timed_out);
  EXPECT_LT(r.seconds, 8.0);
  o.timeout_s = 10;
  o.extra_env = {{"RM_TEST_VAR", "xyz"}};
  o.stdout_path = dir + "/out.log";
  r = RunProcess({"sh", "-c", "echo $RM_TEST_VAR"}, o);
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(FileTail(o.stdout_path), "xyz");
  EXPECT_THROW(RunProcess({"/nonexistent/program"}, o), ProcessingError);
}

// A minimal JPEG with an APP1 EXIF GPS IFD (little-endian TIFF).
std::string JpegWithGps(double lat, char lat_ref, double lon, char lon_ref, double alt) {
  std::string tiff;
  auto u16 = [&](uint16_t v) { tiff.push_back(char(v & 0xFF)); tiff.push_back(char(v >> 8)); };
  auto u32 = [&](uint32_t v) { for (int k = 0; k < 4; ++k) tiff.push_back(char((v >> (8 * k)) & 0xFF)); };
  tiff += "II";
  u16(42);
  u32(8);
  // IFD0 at 8: one entry (GPS pointer), next IFD 0
  u16(1);
  u16(0x8825); u16(4); u32(1); u32(26);
  u32(0);
  // GPS IFD at 26: 5 entries
  const uint32_t data = 26 + 2 + 5 * 12 + 4;  // 92
  u16(5);
  u16(1); u16(2); u32(2); tiff.push_back(lat_ref); tiff.push_back(0); tiff.push_back(0); tiff.push_back(0);
  u16(2); u16(5); u32(3); u32(data);
  u16(3); u16(2); u32(2); tiff.push_back(lon_ref); tiff.push_back(0); tiff.push_back(0); tiff.push_back(0);
  u16(4); u16(5); u32(3); u32(data + 24);
  u16(6); u16(5); u32(1); u32(data + 48);
  u32(0);
  auto dms = [&](double v) {
    const int d = int(v);
    const int m = int((v - d) * 60);
    const double s = ((v - d) * 60 - m) * 60;
    u32(d); u32(1); u32(m); u32(1); u32(uint32_t(std::lround(s * 10000))); u32(10000);
  };
  dms(lat);
  dms(lon);
  u32(uint32_t(std::lround(alt * 100))); u32(100);
  std::string app1 = std::string("Exif\0\0", 6) + tiff;
  std::string j = "\xFF\xD8";
  j += "\xFF\xE1";
  const size_t len = app1.size() + 2;
  j.push_back(char(len >> 8));
  j.push_back(char(len & 0xFF));
  j += app1;
  j += "\xFF\xD9";
  return j;
}

TEST(Exif, ParsesGpsFromCraftedJpeg) {
  const auto g = ParseExifGps(JpegWithGps(55.7, 'N', 13.195, 'E', 35.5), "x.jpg");
  ASSERT_TRUE(g.has_value());
  EXPECT_NEAR(g->position.latitude_deg, 55.7, 1e-6);
  EXPECT_NEAR(g->position.longitude_deg, 13.195, 1e-6);
  EXPECT_NEAR(g->position.height_m, 35.5, 1e-9);
  const auto w = ParseExifGps(JpegWithGps(33.5, 'S', 70.25, 'W', 10), "y.jpg");
  ASSERT_TRUE(w.has_value());
  EXPECT_NEAR(w->position.latitude_deg, -33.5, 1e-6);
  EXPECT_NEAR(w->position.longitude_deg, -70.25, 1e-6);
}

TEST(Exif, CorruptOrMissingExifIsHandled) {
  EXPECT_FALSE(ParseExifGps(std::string("\xFF\xD8\xFF\xD9", 4), "plain.jpg").has_value());
  EXPECT_THROW(ParseExifGps("not a jpeg", "n.jpg"), InputError);
  std::string j = JpegWithGps(55.7, 'N', 13.195, 'E', 35.5);
  // Corrupt the GPS IFD pointer so it points far outside the segment.
  const size_t pos = j.find(std::string("\x25\x88", 2));
  ASSERT_NE(pos, std::string::npos);
  j[pos + 8] = '\xFF';
  j[pos + 9] = '\xFF';
  EXPECT_THROW(ParseExifGps(j, "bad.jpg"), InputError);
  // Truncated mid-segment: no crash, no GPS.
  EXPECT_NO_THROW(ParseExifGps(JpegWithGps(1, 'N', 1, 'E', 1).substr(0, 30), "t.jpg"));
}

TEST(Exif, RealLundPhotosHaveGps) {
  RM_REQUIRE_SHARED_DATA("lund");
  const auto g = ReadExifGps(shared_data_dir + "/lund/images/01.jpg");
  ASSERT_TRUE(g.has_value());
  EXPECT_NEAR(g->position.latitude_deg, 55.70, 0.01);  // Lund, Sweden
  EXPECT_NEAR(g->position.longitude_deg, 13.19, 0.01);
}

TEST(Exif, PhotosWithoutGpsAreNamedInTheError) {
  const std::string dir = testing::TempDir("sfm_exif_nogps");
  cv::imwrite(dir + "/plain.jpg", cv::Mat(32, 32, CV_8UC3, cv::Scalar(1, 2, 3)));
  WriteFileAtomic(dir + "/gps.jpg", JpegWithGps(51.0, 'N', 13.7, 'E', 120.0));
  int zone = 0;
  bool north = false;
  const auto ok = GnssFromExif(dir, {"gps.jpg"}, -1, &zone, &north);
  ASSERT_EQ(ok.size(), 1u);
  EXPECT_EQ(zone, 33);
  EXPECT_TRUE(north);
  const UtmCoordinate u = GeographicToUtm({51.0, 13.7, 120.0});
  EXPECT_NEAR(ok[0].center_in_world.x(), u.easting_m, 0.05);  // EXIF seconds are rounded to 1e-4"
  EXPECT_NEAR(ok[0].center_in_world.z(), 120.0, 1e-9);
  try {
    GnssFromExif(dir, {"gps.jpg", "plain.jpg"}, -1, nullptr, nullptr);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("plain.jpg has no EXIF GPS"), std::string::npos) << e.what();
  }
}

TEST(CameraNetwork, JsonRoundTripAndErrors) {
  auto s = testing::MakeSyntheticSurvey(50);
  const CameraNetwork n = CameraNetworkFromModel(s.model_true, "EPSG:32633", s.offset);
  const std::string dir = testing::TempDir("sfm_network");
  WriteCameraNetwork(dir + "/cameras.json", n);
  const CameraNetwork r = ReadCameraNetwork(dir + "/cameras.json");
  ASSERT_EQ(r.images.size(), n.images.size());
  EXPECT_EQ(r.crs, "EPSG:32633");
  for (size_t i = 0; i < n.images.size(); ++i) {
    EXPECT_EQ(r.images[i].name, n.images[i].name);
    EXPECT_EQ(r.images[i].camera.fx, n.images[i].camera.fx);
    EXPECT_EQ(r.images[i].camera.k1, n.images[i].camera.k1);
    EXPECT_EQ(r.images[i].cam_from_world.translation, n.images[i].cam_from_world.translation);
    // the true camera projects a true point identically
    const Eigen::Vector2d a = r.images[i].camera.Project(r.images[i].cam_from_world.Apply(s.points[0]));
    const Eigen::Vector2d b = s.camera.Project(s.cam_from_world[i].Apply(s.points[0]));
    if (a.allFinite()) {
      EXPECT_LT((a - b).norm(), 1e-6);
    }
  }
  Json j = CameraNetworkToJson(n);
  j["images"][1]["camera"]["fx"] = -5;
  EXPECT_THROW(CameraNetworkFromJson(j, "bad.json"), InputError);
  j = CameraNetworkToJson(n);
  j["images"][0]["cam_from_world"]["rotation_wxyz"] = Json::array({0, 0, 0, 0});
  EXPECT_THROW(CameraNetworkFromJson(j, "bad.json"), InputError);
  EXPECT_THROW(CameraNetworkFromJson(Json::object(), "bad.json"), InputError);
}

TEST(Gnss, CsvProjectedAndGeographic) {
  const std::string dir = testing::TempDir("sfm_gnss");
  WriteFileAtomic(dir + "/a.csv",
                  "image,latitude_deg,longitude_deg,height_m,easting_m,northing_m,height_utm_m,sigma_xy_m,sigma_z_m\n"
                  "a.jpg,51.0,13.7,120,412003.5,5653997.25,120,0.03,0.05\n");
  auto g = ReadGnssCsv(dir + "/a.csv");
  ASSERT_EQ(g.size(), 1u);
  EXPECT_EQ(g[0].center_in_world, Eigen::Vector3d(412003.5, 5653997.25, 120));
  EXPECT_DOUBLE_EQ(g[0].sigma_xy_m, 0.03);
  WriteFileAtomic(dir + "/b.csv", "image,lat,lon,alt\nb.jpg,51.0,13.7,120\n");
  g = ReadGnssCsv(dir + "/b.csv");
  const UtmCoordinate u = GeographicToUtm({51.0, 13.7, 120});
  EXPECT_NEAR(g[0].center_in_world.x(), u.easting_m, 1e-6);
  WriteFileAtomic(dir + "/c.csv", "image,foo\nb.jpg,1\n");
  EXPECT_THROW(ReadGnssCsv(dir + "/c.csv"), InputError);
  WriteFileAtomic(dir + "/d.csv", "image,X,Y,Z\nb.jpg,1,2,3\nb.jpg,1,2,3\n");
  EXPECT_THROW(ReadGnssCsv(dir + "/d.csv"), InputError);
}

TEST(ColmapRunner, FolderWithoutUsableImagesIsInputError) {
  const std::string dir = testing::TempDir("sfm_noimages");
  EXPECT_THROW(ListUsableImages(dir, nullptr), InputError);
  EXPECT_THROW(ListUsableImages(dir + "/missing", nullptr), InputError);
  // A truncated JPEG and a text file named .jpg are rejected with reasons.
  cv::Mat im(64, 64, CV_8UC3, cv::Scalar(10, 200, 30));
  cv::imwrite(dir + "/good.jpg", im);
  const std::string bytes = ReadFileToString(dir + "/good.jpg");
  WriteFileAtomic(dir + "/cut.jpg", bytes.substr(0, bytes.size() / 3));
  WriteFileAtomic(dir + "/text.jpg", "hello");
  std::vector<std::string> rejected;
  const auto usable = ListUsableImages(dir, &rejected);
  ASSERT_EQ(usable.size(), 1u);
  EXPECT_EQ(usable[0], "good.jpg");
  EXPECT_EQ(rejected.size(), 2u);
  ColmapOptions o;
  o.matcher = "fancy";
  EXPECT_THROW(o.Check(), InputError);
  // Only one usable image: InputError before COLMAP runs.
  EXPECT_THROW(RunColmapReconstruction(dir, testing::TempDir("sfm_noimages_work"), ColmapOptions()), InputError);
}

}  // namespace
}  // namespace rivermetry
