// Shared GoogleTest main: seeds the random generators so every run is reproducible, and removes the
// temporary folders of test processes that no longer exist (tests/test_util.h TempDir).
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "core/log.h"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  std::srand(12345);
  rivermetry::SetLogLevel(rivermetry::LogLevel::kWarning);
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path tmp = fs::path(RIVERMETRY_BINARY_DIR) / "test_tmp";
  if (fs::is_directory(tmp, ec))
    for (const auto& e : fs::directory_iterator(tmp, ec)) {
      const std::string pid = e.path().filename().string();
      if (pid.find_first_not_of("0123456789") == std::string::npos && !fs::exists("/proc/" + pid, ec))
        fs::remove_all(e.path(), ec);
    }
  return RUN_ALL_TESTS();
}
