#include "core/csv.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

std::string Write(const std::string& name, const std::string& text) {
  const std::string dir = testing::TempDir("csv_" + name);
  WriteFileAtomic(dir + "/" + name, text);
  return dir + "/" + name;
}

std::string ErrorOfGcps(const std::string& text) {
  try {
    ReadGcps(Write("g.csv", text));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Gcps, ParsesIdsCoordinatesSigmasAndCheckFlags) {
  const auto g = ReadGcps(Write("gcps.csv",
                                "# surveyed with RTK\nid,X,Y,Z,sigma_xy,sigma_z,check\n"
                                "G1,412001.123,5654002.5,100.25,0.01,0.015,0\n\"G 2\",412010,5654010,101,0.02,0.03,true\n"));
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g[0].id, "G1");
  EXPECT_DOUBLE_EQ(g[0].point_in_world.x(), 412001.123);
  EXPECT_DOUBLE_EQ(g[0].sigma_z_m, 0.015);
  EXPECT_FALSE(g[0].is_check);
  EXPECT_EQ(g[1].id, "G 2");
  EXPECT_TRUE(g[1].is_check);
}

TEST(Gcps, SemicolonSeparatedAndMinimalColumns) {
  const auto g = ReadGcps(Write("g2.csv", "id;X;Y;Z\r\nA;1;2;3\r\n"));
  ASSERT_EQ(g.size(), 1u);
  EXPECT_DOUBLE_EQ(g[0].point_in_world.z(), 3.0);
  EXPECT_DOUBLE_EQ(g[0].sigma_xy_m, 0.01);
}

TEST(GcpsBadInput, MissingColumnNonNumericDuplicateAndEmpty) {
  std::string e = ErrorOfGcps("id,X,Y\nA,1,2\n");
  EXPECT_NE(e.find("missing column 'Z'"), std::string::npos) << e;
  e = ErrorOfGcps("id,X,Y,Z\nA,1,2,3\nB,1,two,3\n");
  EXPECT_NE(e.find(":3: column 'Y'"), std::string::npos) << e;
  EXPECT_NE(e.find("'two' is not a number"), std::string::npos) << e;
  e = ErrorOfGcps("id,X,Y,Z\nA,1,2,3\nA,4,5,6\n");
  EXPECT_NE(e.find("appears twice"), std::string::npos) << e;
  e = ErrorOfGcps("id,X,Y,Z\nA,1,2\n");
  EXPECT_NE(e.find("3 fields but the header has 4"), std::string::npos) << e;
  e = ErrorOfGcps("id,X,Y,Z\nA,nan,2,3\n");
  EXPECT_NE(e.find("not finite"), std::string::npos) << e;
  e = ErrorOfGcps("");
  EXPECT_NE(e.find("empty"), std::string::npos) << e;
  e = ErrorOfGcps("id,X,Y,Z\n");
  EXPECT_NE(e.find("no GCPs"), std::string::npos) << e;
}

TEST(ImageObservations, RoundTrip) {
  std::vector<ImageObservation> obs = {{"IMG_0001.JPG", "G1", {1234.5, 678.25}}, {"IMG_0002.JPG", "G1", {10, 20}}};
  const std::string dir = testing::TempDir("obs_rt");
  WriteImageObservations(dir + "/o.csv", obs);
  const auto back = ReadImageObservations(dir + "/o.csv");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].image, "IMG_0001.JPG");
  EXPECT_DOUBLE_EQ(back[0].pixel.x(), 1234.5);
}

TEST(ImageObservations, BadCellIsNamed) {
  try {
    ReadImageObservations(Write("o.csv", "image,id,x,y\na.jpg,G1,12,\n"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("column 'y'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace rivermetry
