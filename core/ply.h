// PLY reading and writing: ASCII, binary little- and big-endian (read), float and double, unknown
// elements and properties kept (as scalars) or skipped — without trusting the header.
//
// Hardening (see shared PITFALLS: PCL's reader allocates gigabytes for a 135-byte file): before any
// allocation the header's element counts are checked against the bytes actually present (a binary element
// needs at least its fixed size per item, an ASCII item at least two bytes per property) and against
// `max_elements`; truncation, trailing garbage in ASCII lines, NaN/Inf coordinates and out-of-range face
// indices are errors naming the file, element, item and property.
//
// Point clouds: element "vertex" with x, y, z; optional red/green/blue (uchar), nx/ny/nz, a class property
// ("class", "classification" or CloudCompare's "scalar_Classification"); every other scalar vertex property
// lands in PointCloud::scalars under its name. Observations are an element "observation" with properties
// vertex_index (int), image_id (int), x, y (float) — one item per (point, image) pair; viewers ignore it.
// Meshes: element "face" with a list property "vertex_indices" (or "vertex_index").
#pragma once

#include <cstdint>
#include <string>

#include "core/point_cloud.h"

namespace rivermetry {

struct PlyReadOptions {
  // Upper bound on the items of one element (and on all elements together).
  uint64_t max_elements = uint64_t(1) << 31;
  // Accept NaN/Inf coordinates (legacy files); when false (default) they are an error.
  bool allow_nonfinite = false;
  void Check() const;
};

struct PlyWriteOptions {
  bool binary = true;              // binary_little_endian (default) or ascii
  bool double_coordinates = true;  // x, y, z as double (keeps projected CRS coordinates exact)
  std::string comment;             // written as a "comment" line (e.g. the CRS)
};

PointCloud ReadPlyPointCloud(const std::string& path, const PlyReadOptions& options = {});
TriangleMesh ReadPlyMesh(const std::string& path, const PlyReadOptions& options = {});
// Same, from bytes in memory (`name` is used in messages; the fuzz targets use these).
PointCloud ParsePlyPointCloud(const std::string& bytes, const std::string& name, const PlyReadOptions& options = {});
TriangleMesh ParsePlyMesh(const std::string& bytes, const std::string& name, const PlyReadOptions& options = {});

// Atomic writes (temporary name, then rename). Throws InputError if the cloud is inconsistent.
void WritePlyPointCloud(const std::string& path, const PointCloud& cloud, const PlyWriteOptions& options = {});
void WritePlyMesh(const std::string& path, const TriangleMesh& mesh, const PlyWriteOptions& options = {});

}  // namespace rivermetry
