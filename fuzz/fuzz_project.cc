// Project YAML (apps/project.h ReadProject) and the stage option blocks it carries.
#include <cstdint>
#include <string>

#include "apps/project.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rivermetry;
  const std::string path = fuzz::WriteScratch("_project.yaml", data, size);
  fuzz::ExpectInputErrorOnly("ReadProject", [&] { ReadProject(path); });
  return 0;
}
