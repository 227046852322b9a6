// Camera interior orientation: pinhole with Brown distortion (OpenCV's convention).
//
// PIXEL CONVENTION (used everywhere in rivermetry): the centre of the top-left pixel is (0, 0), x to the
// right, y down — OpenCV's convention. COLMAP puts that centre at (0.5, 0.5); the COLMAP conversions below
// (and sfm/'s model I/O) shift by 0.5 so that nothing else needs to care.
//
// Camera frame: x right, y down, z forward (viewing direction), as in OpenCV and COLMAP.
//
// Projection of point_in_cam = (X, Y, Z), Z > 0:
//   x = X/Z, y = Y/Z, r2 = x^2 + y^2
//   radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
//   xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
//   yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
//   u = fx xd + skew yd + cx,  v = fy yd + cy
// `skew` is zero for every model except the photogrammetric interior orientation with affinity C2.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace rivermetry {

struct Camera {
  int width = 0;   // image size in pixels
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0, skew = 0;
  double k1 = 0, k2 = 0, k3 = 0, p1 = 0, p2 = 0;

  // Throws InputError naming the field if the camera is unusable (non-finite, f <= 0, size <= 0).
  void Check() const;
  bool HasDistortion() const { return k1 != 0 || k2 != 0 || k3 != 0 || p1 != 0 || p2 != 0; }

  // Normalised (undistorted) image coordinates -> distorted normalised coordinates.
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalized) const;
  // Inverse of Distort by Gauss-Newton (converges to ~1e-12 for realistic lenses); `ok` false when it did not.
  Eigen::Vector2d Undistort(const Eigen::Vector2d& distorted, bool* ok = nullptr) const;

  // point_in_cam -> pixel. Points at or behind the camera (Z <= 0) give NaN.
  Eigen::Vector2d Project(const Eigen::Vector3d& point_in_cam) const;
  // Pixel -> undistorted normalised coordinates (x, y) with z = 1 implied. `ok` (optional) is false where
  // the distortion model has no inverse (strong barrel distortion whose radial polynomial stops increasing
  // before the image corner, e.g. k1 = -0.36, k2 = 0.05): such pixels cannot be turned into rays.
  Eigen::Vector2d PixelToNormalized(const Eigen::Vector2d& pixel, bool* ok = nullptr) const;
  Eigen::Vector2d NormalizedToPixel(const Eigen::Vector2d& normalized) const;
  // Pixel -> unit ray direction in the camera frame.
  Eigen::Vector3d PixelToRay(const Eigen::Vector2d& pixel, bool* ok = nullptr) const;
  // Removes lens distortion from pixel coordinates: the pixel the ideal pinhole camera would have seen.
  Eigen::Vector2d UndistortPixel(const Eigen::Vector2d& pixel) const;
  bool IsInImage(const Eigen::Vector2d& pixel, double margin_px = 0.0) const;

  // 3x3 camera matrix K and the OpenCV distortion vector (k1, k2, p1, p2, k3).
  Eigen::Matrix3d K() const;
  std::vector<double> OpenCvDistortion() const { return {k1, k2, p1, p2, k3}; }
  static Camera FromK(const Eigen::Matrix3d& K, const std::vector<double>& dist, int width, int height);
};

// ---- OpenCV camera YAML (cv::FileStorage layout: camera_matrix, distortion_coefficients, image_width,
// image_height; also accepts `dist_coeffs`). Distortion vectors of length 4, 5, 8, 12 or 14 are read; terms
// beyond k3 must be zero (rational/thin-prism models are not supported) or an error names them.
Camera ReadOpenCvCameraYaml(const std::string& path);
void WriteOpenCvCameraYaml(const Camera& camera, const std::string& path);

// ---- COLMAP camera models. `params` in COLMAP's order and pixel convention (centre of top-left pixel at
// 0.5, 0.5). Supported: SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV.
Camera CameraFromColmap(const std::string& model, int width, int height, const std::vector<double>& params);
// Chooses the smallest of the models above that represents the camera exactly (or `model` if given);
// throws InputError when the camera cannot be represented (e.g. k3 or skew in a COLMAP model).
void CameraToColmap(const Camera& camera, std::string* model, std::vector<double>* params,
                    const std::string& forced_model = "");
// One line of COLMAP's cameras.txt: "CAMERA_ID MODEL WIDTH HEIGHT PARAMS..." -> Camera.
Camera ParseColmapCameraLine(const std::string& line, int* camera_id = nullptr);
std::string FormatColmapCameraLine(const Camera& camera, int camera_id);

// ---- Photogrammetric interior orientation, in millimetres, as used by close-range packages
// (Australis, AICON, PhotoModeler style). Image coordinates in mm relative to the principal point, x right,
// y UP. Applied in the forward direction (ideal -> distorted), like OpenCV:
//   r^2 = x^2 + y^2
//   dr  = A1 r (r^2 - r0^2) + A2 r (r^4 - r0^4) + A3 r (r^6 - r0^6)       (balanced radial, r0 in mm)
//   x'  = x + x dr/r + B1 (r^2 + 2 x^2) + 2 B2 x y
//   y'  = y + y dr/r + B2 (r^2 + 2 y^2) + 2 B1 x y
//   x'' = x' + C1 x' + C2 y'   (affinity: scale difference and shear),   y'' = y'
// with x = c X/Z, y = -c Y/Z for the principal distance c. Pixel pitch = sensor size / resolution;
// the principal point offset (xp, yp) is from the image centre, in mm, y up.
// Conversion to and from Camera is exact (the balanced radial term becomes a principal distance scale).
struct InteriorOrientation {
  double principal_distance_mm = 0;
  double xp_mm = 0, yp_mm = 0;
  double sensor_width_mm = 0, sensor_height_mm = 0;
  int width_px = 0, height_px = 0;
  double a1 = 0, a2 = 0, a3 = 0, r0_mm = 0;
  double b1 = 0, b2 = 0;
  double c1 = 0, c2 = 0;
  void Check() const;
};
Camera CameraFromInteriorOrientation(const InteriorOrientation& io);
// `r0_mm` of the result is the given value (0: unbalanced); the sensor size must be given.
InteriorOrientation InteriorOrientationFromCamera(const Camera& camera, double sensor_width_mm,
                                                  double sensor_height_mm, double r0_mm = 0.0);
// YAML file with the keys above (principal_distance_mm, xp_mm, ..., c2).
InteriorOrientation ReadInteriorOrientationYaml(const std::string& path);
void WriteInteriorOrientationYaml(const InteriorOrientation& io, const std::string& path);

// Reads any supported camera file: OpenCV YAML (has camera_matrix), interior orientation YAML (has
// principal_distance_mm), or a one-line COLMAP cameras.txt (.txt). Throws InputError naming the file.
Camera ReadCameraFile(const std::string& path);

}  // namespace rivermetry
