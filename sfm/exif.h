// A small bounded EXIF reader for the GPS position of a JPEG (OpenCV does not expose EXIF).
//
// Reads at most the first 256 KiB of the file, walks the JPEG markers to the APP1 "Exif" segment, then the
// TIFF IFD0 -> GPS IFD (tags 1-6: latitude/longitude with their N/S E/W references, altitude with its
// above/below-sea-level reference). Every offset and count is checked against the segment size.
#pragma once

#include <optional>
#include <string>

#include "core/geodesy.h"

namespace rivermetry {

struct ExifGps {
  Geographic position;        // WGS84 latitude/longitude (deg) and altitude (m, as recorded)
  bool has_altitude = false;  // false: the altitude tag is missing (height_m is 0)
};

// The GPS position of a JPEG, or nullopt when it has no EXIF GPS (or no EXIF at all).
// Throws InputError naming the file when the file cannot be read or is not a JPEG, or when the EXIF
// structure is corrupt (offsets out of bounds, invalid rationals).
std::optional<ExifGps> ReadExifGps(const std::string& path);
// Same, from the first bytes of a file already in memory.
std::optional<ExifGps> ParseExifGps(const std::string& bytes, const std::string& name);

}  // namespace rivermetry
