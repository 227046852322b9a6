// COLMAP sparse models (cameras, images, points3D with tracks): bounded readers and writers for the text
// and the binary formats that round-trip exactly.
//
// Hardening (shared PITFALLS: 5 KB of random bytes as points3D.bin made COLMAP allocate 16.8 GB): a reader
// never trusts a count. Every count is checked against the bytes left in the file before anything is
// allocated, every value is checked to be finite, camera/image/point references are checked to exist,
// and errors name the file, the record and the field.
//
// Values are kept exactly as COLMAP stores them (COLMAP's pixel convention: centre of the top-left pixel at
// (0.5, 0.5)); the conversion to rivermetry's convention happens in ToCamera() and KeypointToPixel().
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/camera.h"
#include "core/geometry.h"

namespace rivermetry {

struct ColmapCamera {
  uint32_t camera_id = 0;
  std::string model;            // COLMAP model name, e.g. "OPENCV"
  uint64_t width = 0, height = 0;
  std::vector<double> params;   // COLMAP's parameter order and pixel convention
  // rivermetry camera (pixel convention shifted by 0.5); throws InputError for unsupported models.
  Camera ToCamera() const;
  static ColmapCamera FromCamera(const Camera& camera, uint32_t camera_id, const std::string& forced_model = "");
};

struct ColmapPoint2D {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();  // COLMAP keypoint coordinates (0.5 convention)
  int64_t point3d_id = -1;                       // -1: not triangulated
};

struct ColmapImage {
  uint32_t image_id = 0;
  uint32_t camera_id = 0;
  std::string name;
  // cam_from_world as stored by COLMAP: qvec (w, x, y, z) and tvec.
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  std::vector<ColmapPoint2D> points2d;
  Rigid3d CamFromWorld() const { return Rigid3d(rotation, translation); }
  void SetCamFromWorld(const Rigid3d& cam_from_world);
};

struct ColmapTrackElement {
  uint32_t image_id = 0;
  uint32_t point2d_idx = 0;
};

struct ColmapPoint3D {
  uint64_t point3d_id = 0;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  uint8_t r = 0, g = 0, b = 0;
  double error = 0.0;  // mean reprojection error (px)
  std::vector<ColmapTrackElement> track;
};

struct ColmapModel {
  std::map<uint32_t, ColmapCamera> cameras;
  std::map<uint32_t, ColmapImage> images;
  std::map<uint64_t, ColmapPoint3D> points3d;

  // Throws InputError (naming `what` and the record) when a reference is dangling or a value non-finite.
  void Validate(const std::string& what) const;
  // Image id by file name (without directory), or -1.
  int64_t FindImage(const std::string& name) const;
  // Applies world_new_from_world_old to points and poses.
  void Transform(const Sim3d& new_from_old);
  // Sets every image's points2d[].point3d_id from the tracks (used after editing points3d).
  void RelinkObservations();
};

// Converts a COLMAP keypoint (0.5 convention) to a rivermetry pixel (0 convention) and back.
inline Eigen::Vector2d KeypointToPixel(const Eigen::Vector2d& colmap_xy) { return colmap_xy - Eigen::Vector2d(0.5, 0.5); }
inline Eigen::Vector2d PixelToKeypoint(const Eigen::Vector2d& pixel) { return pixel + Eigen::Vector2d(0.5, 0.5); }

// COLMAP's model ids (binary files) and parameter counts.
int ColmapModelId(const std::string& model);           // -1 if unknown
std::string ColmapModelName(int model_id);             // "" if unknown
int ColmapModelNumParams(const std::string& model);    // -1 if unknown

// Reads a model folder: binary (cameras.bin, images.bin, points3D.bin) if present, else text (*.txt).
// Throws InputError naming the folder when neither complete set is there.
ColmapModel ReadColmapModel(const std::string& dir);
ColmapModel ReadColmapModelText(const std::string& dir);
ColmapModel ReadColmapModelBinary(const std::string& dir);
// Parsers from bytes in memory (`name` is used in messages; tests and fuzzers use these).
void ParseColmapCamerasText(const std::string& text, const std::string& name, ColmapModel* model);
void ParseColmapImagesText(const std::string& text, const std::string& name, ColmapModel* model);
void ParseColmapPoints3DText(const std::string& text, const std::string& name, ColmapModel* model);
void ParseColmapCamerasBinary(const std::string& bytes, const std::string& name, ColmapModel* model);
void ParseColmapImagesBinary(const std::string& bytes, const std::string& name, ColmapModel* model);
void ParseColmapPoints3DBinary(const std::string& bytes, const std::string& name, ColmapModel* model);

// Writers (atomic files; the folder is created). Text values are written in shortest round-trip form.
void WriteColmapModelText(const ColmapModel& model, const std::string& dir);
void WriteColmapModelBinary(const ColmapModel& model, const std::string& dir);

// Number of registered images in a model folder (reads only images.bin/.txt headers as far as needed).
size_t CountColmapImages(const std::string& dir);

}  // namespace rivermetry
