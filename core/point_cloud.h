// Point clouds and triangle meshes as plain containers (double precision, world or local frame).
//
// Optional per-point attributes are either empty or exactly as long as `xyz`. Observations (the image
// rays a point was triangulated from) are kept per point so the refraction stage can re-triangulate
// underwater points from exactly those rays.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace rivermetry {

using Rgb = Eigen::Matrix<uint8_t, 3, 1>;

// Per-point class codes (ASPRS LAS-like where one exists).
enum class PointClass : uint8_t {
  kUnclassified = 1,
  kGround = 2,          // dry ground / bank
  kWater = 9,           // the water surface itself
  kUnderwater = 40,     // bed seen through water (corrected or not, see the correction attribute)
  kNearSurface = 41,    // within the near-surface band around the water level
  kUncorrected = 42,    // underwater but could not be corrected (no usable camera), flagged
};

// One image observation of a point: image id (as in the camera network) and pixel (rivermetry convention).
struct Observation {
  int32_t image_id = -1;
  float x = 0.f;
  float y = 0.f;
};

struct PointCloud {
  std::vector<Eigen::Vector3d> xyz;
  std::vector<Rgb> rgb;                         // optional
  std::vector<Eigen::Vector3f> normals;         // optional
  std::vector<uint8_t> classification;          // optional, PointClass values
  std::vector<std::vector<Observation>> observations;  // optional
  // Further scalar properties by name (e.g. "correction_m", "residual_m", PLY extras), each |xyz| long.
  std::map<std::string, std::vector<double>> scalars;

  size_t size() const { return xyz.size(); }
  bool empty() const { return xyz.empty(); }
  bool HasRgb() const { return !rgb.empty(); }
  bool HasNormals() const { return !normals.empty(); }
  bool HasClassification() const { return !classification.empty(); }
  bool HasObservations() const { return !observations.empty(); }
  // Throws ProcessingError if an attribute's length differs from xyz.
  void CheckConsistent() const;
  // Throws InputError naming `what` and the first bad index when a coordinate is NaN/Inf.
  void CheckFinite(const std::string& what) const;
  // Keeps the points whose keep[i] is true, in every attribute.
  PointCloud Select(const std::vector<bool>& keep) const;
  void Append(const PointCloud& other);  // attributes present in both are kept
  void Reserve(size_t n);
  // Axis-aligned bounds; returns false for an empty cloud.
  bool Bounds(Eigen::Vector3d* lo, Eigen::Vector3d* hi) const;
};

// Indexed triangle mesh (counter-clockwise faces seen from above for surfaces).
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> faces;
  std::vector<Rgb> vertex_rgb;  // optional
  // Throws InputError when a face index is out of range or a vertex not finite.
  void Check(const std::string& what) const;
};

// Local origin for float APIs (PCL, OpenCV). Projected CRS coordinates (E≈4e5, N≈5.65e6) lose
// ~0.5 m in float; shifting by a rounded origin keeps sub-millimetre precision within a few km.
struct LocalFrame {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d ToLocal(const Eigen::Vector3d& world) const { return world - origin; }
  Eigen::Vector3d ToWorld(const Eigen::Vector3d& local) const { return local + origin; }
  // Origin at the bounding-box centre rounded to `round_m` (default 100 m), so files stay readable.
  static LocalFrame AroundPoints(const std::vector<Eigen::Vector3d>& points, double round_m = 100.0);
};

}  // namespace rivermetry
