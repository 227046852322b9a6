#include "core/profile.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

std::string ErrorOf(const std::string& path, const std::string& id = "") {
  try {
    ReadProfileTable(path).Select(id);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(ProfileTable, RoundTripWithSegments) {
  const std::string path = testing::TempDir("core_profile") + "/p_profile.csv";
  const std::vector<ProfilePoint> pts = {{0.0, {412000.25, 5654000.5, 101.2}},
                                         {1.5, {412001.0, 5654001.75, 100.1234}},
                                         {3.0, {412002.0, 5654003.0, 101.0}}};
  WriteProfileTable(path, pts, {0, 1, 1});
  EXPECT_EQ(ReadFileToString(path).substr(0, 26), "station_m,x,y,z,segment\n0.");
  const ProfileTable t = ReadProfileTable(path);
  EXPECT_TRUE(t.has_stations);
  EXPECT_EQ(t.section_column, "");
  ASSERT_EQ(t.sections.size(), 1u);
  const ProfileTableSection& s = t.Select("");
  ASSERT_EQ(s.points.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(s.points[i].station_m, pts[i].station_m);
    EXPECT_LT((s.points[i].point_in_world - pts[i].point_in_world).norm(), 1e-4);
  }
  EXPECT_EQ(s.segments, (std::vector<int64_t>{0, 1, 1}));
  EXPECT_EQ(s.lines, (std::vector<size_t>{2, 3, 4}));
  WriteProfileTable(path, pts);
  EXPECT_TRUE(ReadProfileTable(path).sections[0].segments.empty());
}

TEST(ProfileTable, SectionsAndOptionalStations) {
  const std::string dir = testing::TempDir("core_profile_sections");
  WriteFileAtomic(dir + "/m.csv", "id,X,Y,Z\nB,0,1,5\nA,0,0,5\nB,2,1,3\nA,1,0,4\n");
  const ProfileTable t = ReadProfileTable(dir + "/m.csv");
  EXPECT_FALSE(t.has_stations);
  EXPECT_EQ(t.section_column, "id");
  ASSERT_EQ(t.sections.size(), 2u);
  EXPECT_EQ(t.sections[0].id, "B");  // order of first appearance
  EXPECT_EQ(t.Select("A").points.size(), 2u);
  EXPECT_TRUE(std::isnan(t.Select("A").points[0].station_m));
  EXPECT_EQ(t.Select("A").points[1].point_in_world.z(), 4.0);
  const std::string e = ErrorOf(dir + "/m.csv");
  EXPECT_NE(e.find("holds 2 sections (column 'id')"), std::string::npos) << e;
  EXPECT_NE(ErrorOf(dir + "/m.csv", "C").find("no section with id 'C'"), std::string::npos);
  WriteFileAtomic(dir + "/s.csv", "station,x,y,z\n0,0,0,5\n");
  EXPECT_NE(ErrorOf(dir + "/s.csv", "A").find("has no 'section' or 'id' column"), std::string::npos);
}

TEST(ProfileTable, BadInputNamesTheFileLineAndColumn) {
  const std::string dir = testing::TempDir("core_profile_bad");
  auto expect = [&](const std::string& name, const std::string& text, const std::string& needle) {
    WriteFileAtomic(dir + "/" + name, text);
    const std::string e = ErrorOf(dir + "/" + name);
    EXPECT_NE(e.find(name), std::string::npos) << e;
    EXPECT_NE(e.find(needle), std::string::npos) << e;
  };
  expect("no_z.csv", "station_m,x,y\n0,1,2\n", "'z'");
  expect("nan.csv", "station_m,x,y,z\n0,1,2,3\n1,1,2,nan\n", ":3");
  expect("text.csv", "station_m,x,y,z\n0,1,abc,3\n", "'y'");
  expect("seg.csv", "station_m,x,y,z,segment\n0,1,2,3,1.5\n", "segment");
  expect("empty.csv", "station_m,x,y,z\n", "no profile points");
  EXPECT_THROW(ReadProfileTable(dir + "/missing.csv"), InputError);
}

}  // namespace
}  // namespace rivermetry
