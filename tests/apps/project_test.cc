#include "apps/project.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "apps/run_project.h"
#include "core/error.h"
#include "core/file_util.h"
#include "tests/apps/example_project.h"
#include "tests/test_util.h"

namespace fs = std::filesystem;

namespace rivermetry {
namespace {

using testing::ExampleProject;

TEST(Project, TheDocumentedExampleParsesWithEveryStagesOwnReader) {
  const std::string dir = ExampleProject("project_example");
  const Project p = ReadProject(dir + "/project.yaml");
  EXPECT_EQ(p.crs, "EPSG:32633");
  ASSERT_EQ(p.videos.size(), 2u);
  EXPECT_TRUE(p.videos[1].moving);
  EXPECT_EQ(p.output_dir, (fs::path(dir) / "out").string());
  EXPECT_NO_THROW(ValidateProjectOptions(p));
}

std::string ErrorOf(const std::string& dir, const std::string& from, const std::string& to) {
  std::string y = ReadFileToString(std::string(RIVERMETRY_SOURCE_DIR) + "/examples/project.yaml");
  const size_t k = y.find(from);
  EXPECT_NE(k, std::string::npos) << from;
  y.replace(k, from.size(), to);
  WriteFileAtomic(dir + "/project.yaml", y);
  try {
    ValidateProjectOptions(ReadProject(dir + "/project.yaml"));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Project, BadProjectFilesNameTheKeyAndValue) {
  const std::string dir = ExampleProject("project_bad");
  EXPECT_NE(ErrorOf(dir, "gcps: gcps.csv", "gcps: missing.csv").find("inputs.gcps = 'missing.csv': no such file"),
            std::string::npos);
  EXPECT_NE(ErrorOf(dir, "  station_count: 25", "  station_cuont: 25").find("station_cuont"), std::string::npos);
  EXPECT_NE(ErrorOf(dir, "    cell_size_m: 0.1", "    cell_size_m: fine").find("cell_size_m"), std::string::npos);
  EXPECT_NE(ErrorOf(dir, "  method: multimedia", "  method: magic").find("magic"), std::string::npos);
  EXPECT_NE(ErrorOf(dir, "    constant: 0.85", "    constant: 1.5").find("coefficient.constant"), std::string::npos);
  EXPECT_NE(ErrorOf(dir, "  sections: sections.geojson", "  # no sections").find("inputs.sections"), std::string::npos);
  EXPECT_NE(ErrorOf(dir, "project:", "projcet:").find("unknown key 'projcet'"), std::string::npos);
  // sfm options are checked before any stage runs (not minutes later, when the sfm stage starts)
  EXPECT_NE(ErrorOf(dir, "    downscale: 0.5", "    downscale: 2").find("downscale"), std::string::npos);
  EXPECT_NE(ErrorOf(dir, "    detector: lk", "    detector: surf").find("surf"), std::string::npos);
}

}  // namespace
}  // namespace rivermetry
