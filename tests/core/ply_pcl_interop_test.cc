// Interoperability with PCL 1.13's own PLY writer and reader (the files PCL-based tools exchange).
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <cstring>

#include <gtest/gtest.h>

#include "core/ply.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

pcl::PointCloud<pcl::PointXYZRGB> PclCloud() {
  pcl::PointCloud<pcl::PointXYZRGB> c;
  for (int i = 0; i < 100; ++i) {
    pcl::PointXYZRGB p;
    p.x = 0.5f * i; p.y = -1.25f * i; p.z = 3.0f + 0.01f * i;
    p.r = static_cast<uint8_t>(i); p.g = static_cast<uint8_t>(255 - i); p.b = 17;
    c.push_back(p);
  }
  return c;
}

TEST(PlyPcl, ReadsBinaryAndAsciiFilesWrittenByPcl) {
  const std::string dir = testing::TempDir("ply_pcl_interop");
  const auto src = PclCloud();
  for (bool binary : {true, false}) {
    const std::string f = dir + (binary ? "/pcl_bin.ply" : "/pcl_ascii.ply");
    ASSERT_EQ(pcl::io::savePLYFile(f, src, binary), 0);
    const PointCloud c = ReadPlyPointCloud(f);
    ASSERT_EQ(c.size(), src.size());
    ASSERT_TRUE(c.HasRgb());
    for (size_t i = 0; i < c.size(); ++i) {
      EXPECT_NEAR(c.xyz[i].x(), src[i].x, binary ? 0.0 : 1e-5);
      EXPECT_NEAR(c.xyz[i].y(), src[i].y, binary ? 0.0 : 1e-5);
      EXPECT_EQ(c.rgb[i], Rgb(src[i].r, src[i].g, src[i].b)) << i;
    }
  }
}

TEST(PlyPcl, PclReadsOurFloatAndDoubleFiles) {
  const std::string dir = testing::TempDir("ply_pcl_reads_ours");
  PointCloud c;
  for (int i = 0; i < 20; ++i) {
    c.xyz.emplace_back(1.0 * i, 2.0 * i, 0.5 * i);
    c.rgb.push_back(Rgb(i, 2 * i, 3 * i));
  }
  c.scalars["correction_m"].assign(20, 0.25);
  PlyWriteOptions o;
  o.double_coordinates = false;  // what pcl::PointXYZ* expects (use a LocalFrame for projected coordinates)
  WritePlyPointCloud(dir + "/ours_float.ply", c, o);
  pcl::PointCloud<pcl::PointXYZRGB> back;
  ASSERT_EQ(pcl::io::loadPLYFile(dir + "/ours_float.ply", back), 0);
  ASSERT_EQ(back.size(), c.size());
  EXPECT_FLOAT_EQ(back[7].y, 14.0f);
  EXPECT_EQ(back[7].g, 14);
  // Double coordinates (the default, exact for UTM) load as a generic PCLPointCloud2 with FLOAT64 fields;
  // PCL cannot map them onto its float point types, which is why float APIs get LocalFrame coordinates.
  WritePlyPointCloud(dir + "/ours_double.ply", c);
  pcl::PCLPointCloud2 blob;
  ASSERT_EQ(pcl::io::loadPLYFile(dir + "/ours_double.ply", blob), 0);
  ASSERT_EQ(blob.width * blob.height, c.size());
  bool found_y = false;
  for (const auto& f : blob.fields) {
    if (f.name != "y") continue;
    found_y = true;
    EXPECT_EQ(f.datatype, pcl::PCLPointField::FLOAT64);
    double y7;
    std::memcpy(&y7, &blob.data[7 * blob.point_step + f.offset], sizeof(double));
    EXPECT_DOUBLE_EQ(y7, 14.0);
  }
  EXPECT_TRUE(found_y);
}

}  // namespace
}  // namespace rivermetry
