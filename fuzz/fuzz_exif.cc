// EXIF GPS from JPEG bytes (sfm/exif.h ParseExifGps).
#include <cstdint>
#include <string>

#include "fuzz/fuzz_util.h"
#include "sfm/exif.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rivermetry;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  fuzz::ExpectInputErrorOnly("ParseExifGps", [&] { ParseExifGps(bytes, "fuzz.jpg"); });
  return 0;
}
