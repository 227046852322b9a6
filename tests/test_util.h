// Helpers shared by the module test binaries.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace rivermetry::testing {

// A fresh empty directory under the build tree for one test, unique to this process (test binaries may
// run in parallel); removed when the same test runs again in a process with the same id.
inline std::string TempDir(const std::string& name) {
  const std::string dir = std::string(RIVERMETRY_BINARY_DIR) + "/test_tmp/" + std::to_string(::getpid()) + "/" + name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// Path of the shared real-data folder (../shared/data relative to the repo root), or "" if absent.
inline std::string SharedDataDir() {
  const std::string d = std::string(RIVERMETRY_SOURCE_DIR) + "/../shared/data";
  return std::filesystem::exists(d) ? d : std::string();
}

#define RM_REQUIRE_SHARED_DATA(sub)                                                                   \
  const std::string shared_data_dir = ::rivermetry::testing::SharedDataDir();                         \
  if (shared_data_dir.empty() || !std::filesystem::exists(shared_data_dir + "/" + sub))               \
    GTEST_SKIP() << "../shared/data/" << sub << " is not present; skipping the real-data test";

}  // namespace rivermetry::testing
