// Project YAML (apps/project.h ReadProject) and the stage option blocks it carries, each read through its
// stage's option registration (core/options.h) as `rivermetry run` does; the same bytes as a station file
// (apps/station.h ReadStation, whose survey block is a project).
#include <cstdint>
#include <string>

#include "apps/project.h"
#include "apps/station.h"
#include "apps/run_project.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rivermetry;
  const std::string path = fuzz::WriteScratch("_project.yaml", data, size);
  fuzz::ExpectInputErrorOnly("ReadProject", [&] { ValidateProjectOptions(ReadProject(path)); });
  fuzz::ExpectInputErrorOnly("ReadStation", [&] { ValidateProjectOptions(ReadStation(path).survey); });
  return 0;
}
