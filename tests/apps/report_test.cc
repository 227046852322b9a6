#include "apps/report.h"

#include <gtest/gtest.h>

#include "core/file_util.h"
#include "tests/test_util.h"

namespace rivermetry {
namespace {

TEST(Base64, KnownVectors) {  // RFC 4648 test vectors
  EXPECT_EQ(Base64Encode(""), "");
  EXPECT_EQ(Base64Encode("f"), "Zg==");
  EXPECT_EQ(Base64Encode("fo"), "Zm8=");
  EXPECT_EQ(Base64Encode("foo"), "Zm9v");
  EXPECT_EQ(Base64Encode("foobar"), "Zm9vYmFy");
}

TEST(Report, EmbedsFiguresAndFlagsMissingOnes) {
  const std::string dir = testing::TempDir("report");
  WriteFileAtomic(dir + "/a.svg", "<?xml version=\"1.0\"?><svg xmlns=\"http://www.w3.org/2000/svg\"><circle r=\"3\"/></svg>");
  WriteFileAtomic(dir + "/b.png", "PNGDATA");
  Report r;
  r.title = "Run <1>";
  ReportSection s;
  s.title = "Discharge";
  s.tables.push_back({"Q", {"a", "b"}, {{"1", "2"}}});
  s.figures = {{dir + "/a.svg", "svg fig"}, {dir + "/b.png", "png fig"}, {dir + "/none.png", "gone"}};
  r.sections.push_back(s);
  const std::string h = r.RenderHtml();
  EXPECT_NE(h.find("Run &lt;1&gt;"), std::string::npos);
  EXPECT_NE(h.find("<circle r=\"3\"/>"), std::string::npos);
  EXPECT_EQ(h.find("<?xml"), std::string::npos);
  EXPECT_NE(h.find("data:image/png;base64," + Base64Encode("PNGDATA")), std::string::npos);
  EXPECT_NE(h.find("figure not produced"), std::string::npos);
  EXPECT_NE(h.find("<td>2</td>"), std::string::npos);
}

}  // namespace
}  // namespace rivermetry
