// Shared GoogleTest main: seeds the random generators so every run is reproducible.
#include <cstdlib>

#include <gtest/gtest.h>

#include "core/log.h"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  std::srand(12345);
  rivermetry::SetLogLevel(rivermetry::LogLevel::kWarning);
  return RUN_ALL_TESTS();
}
