// PLY point clouds and meshes (ASCII, binary little/big endian) from bytes: core ParsePlyPointCloud/ParsePlyMesh.
#include <cstdint>
#include <string>

#include "core/ply.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rivermetry;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  PlyReadOptions options;
  options.max_elements = uint64_t(1) << 24;  // the cap every reader must respect before allocating
  fuzz::ExpectInputErrorOnly("ParsePlyPointCloud", [&] { ParsePlyPointCloud(bytes, "fuzz.ply", options); });
  fuzz::ExpectInputErrorOnly("ParsePlyMesh", [&] { ParsePlyMesh(bytes, "fuzz.ply", options); });
  options.allow_nonfinite = true;
  fuzz::ExpectInputErrorOnly("ParsePlyPointCloud(allow_nonfinite)", [&] { ParsePlyPointCloud(bytes, "fuzz.ply", options); });
  return 0;
}
