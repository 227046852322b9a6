// COLMAP sparse models (sfm/colmap_model.h), text and binary, from bytes. The first byte selects the file kind.
#include <cstdint>
#include <string>

#include "fuzz/fuzz_util.h"
#include "sfm/colmap_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rivermetry;
  if (size == 0) return 0;
  const uint8_t selector = data[0] % 6;
  const std::string bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  ColmapModel model;
  switch (selector) {
    case 0: fuzz::ExpectInputErrorOnly("ParseColmapCamerasText", [&] { ParseColmapCamerasText(bytes, "cameras.txt", &model); }); break;
    case 1: fuzz::ExpectInputErrorOnly("ParseColmapImagesText", [&] { ParseColmapImagesText(bytes, "images.txt", &model); }); break;
    case 2: fuzz::ExpectInputErrorOnly("ParseColmapPoints3DText", [&] { ParseColmapPoints3DText(bytes, "points3D.txt", &model); }); break;
    case 3: fuzz::ExpectInputErrorOnly("ParseColmapCamerasBinary", [&] { ParseColmapCamerasBinary(bytes, "cameras.bin", &model); }); break;
    case 4: fuzz::ExpectInputErrorOnly("ParseColmapImagesBinary", [&] { ParseColmapImagesBinary(bytes, "images.bin", &model); }); break;
    default: fuzz::ExpectInputErrorOnly("ParseColmapPoints3DBinary", [&] { ParseColmapPoints3DBinary(bytes, "points3D.bin", &model); }); break;
  }
  return 0;
}
