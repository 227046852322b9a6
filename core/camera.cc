#include "core/camera.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <Eigen/LU>
#include <opencv2/core.hpp>
#include <yaml-cpp/yaml.h>

#include "core/config.h"
#include "core/error.h"
#include "core/file_util.h"

namespace rivermetry {
namespace {
bool Finite(double v) { return std::isfinite(v); }
}  // namespace

void Camera::Check() const {
  const std::pair<const char*, double> fields[] = {{"fx", fx}, {"fy", fy}, {"cx", cx}, {"cy", cy},
                                                   {"skew", skew}, {"k1", k1}, {"k2", k2}, {"k3", k3},
                                                   {"p1", p1}, {"p2", p2}};
  for (const auto& [name, v] : fields)
    if (!Finite(v)) ThrowInput("camera parameter {} = {} is not finite", name, v);
  if (width <= 0 || height <= 0) ThrowInput("camera image size {}x{} must be positive", width, height);
  if (fx <= 0) ThrowInput("camera focal length fx = {} must be positive", fx);
  if (fy <= 0) ThrowInput("camera focal length fy = {} must be positive", fy);
}

Eigen::Vector2d Camera::Distort(const Eigen::Vector2d& n) const {
  const double x = n.x(), y = n.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
          y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y};
}

Eigen::Vector2d Camera::Undistort(const Eigen::Vector2d& d, bool* ok) const {
  if (!HasDistortion()) {
    if (ok) *ok = true;
    return d;
  }
  Eigen::Vector2d n = d;
  double err = (Distort(n) - d).squaredNorm();
  for (int it = 0; it < 100 && err > 1e-30; ++it) {
    const double x = n.x(), y = n.y();
    const double r2 = x * x + y * y;
    const double rad = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double drad = k1 + 2.0 * k2 * r2 + 3.0 * k3 * r2 * r2;
    Eigen::Matrix2d J;
    J(0, 0) = rad + 2.0 * x * x * drad + 2.0 * p1 * y + 6.0 * p2 * x;
    J(0, 1) = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y;
    J(1, 0) = J(0, 1);
    J(1, 1) = rad + 2.0 * y * y * drad + 6.0 * p1 * y + 2.0 * p2 * x;
    const Eigen::Vector2d r = Distort(n) - d;
    Eigen::Vector2d step = J.partialPivLu().solve(r);
    if (!step.allFinite()) break;
    // Damped update: halve the step while it does not reduce the error.
    double scale = 1.0;
    Eigen::Vector2d trial = n - step;
    double trial_err = (Distort(trial) - d).squaredNorm();
    while (trial_err > err && scale > 1e-6) {
      scale *= 0.5;
      trial = n - scale * step;
      trial_err = (Distort(trial) - d).squaredNorm();
    }
    if (trial_err > err) break;
    n = trial;
    err = trial_err;
  }
  if (ok) *ok = err < 1e-20;
  return n;
}

Eigen::Vector2d Camera::NormalizedToPixel(const Eigen::Vector2d& n) const {
  const Eigen::Vector2d d = Distort(n);
  return {fx * d.x() + skew * d.y() + cx, fy * d.y() + cy};
}

Eigen::Vector2d Camera::Project(const Eigen::Vector3d& p) const {
  if (!(p.z() > 0)) return {std::nan(""), std::nan("")};
  return NormalizedToPixel({p.x() / p.z(), p.y() / p.z()});
}

Eigen::Vector2d Camera::PixelToNormalized(const Eigen::Vector2d& pixel, bool* ok) const {
  const double yd = (pixel.y() - cy) / fy;
  const double xd = (pixel.x() - cx - skew * yd) / fx;
  return Undistort({xd, yd}, ok);
}

Eigen::Vector3d Camera::PixelToRay(const Eigen::Vector2d& pixel, bool* ok) const {
  const Eigen::Vector2d n = PixelToNormalized(pixel, ok);
  return Eigen::Vector3d(n.x(), n.y(), 1.0).normalized();
}

Eigen::Vector2d Camera::UndistortPixel(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d n = PixelToNormalized(pixel);
  return {fx * n.x() + skew * n.y() + cx, fy * n.y() + cy};
}

bool Camera::IsInImage(const Eigen::Vector2d& px, double margin) const {
  return px.allFinite() && px.x() >= -0.5 + margin && px.y() >= -0.5 + margin &&
         px.x() <= width - 0.5 - margin && px.y() <= height - 0.5 - margin;
}

Eigen::Matrix3d Camera::K() const {
  Eigen::Matrix3d K;
  K << fx, skew, cx, 0, fy, cy, 0, 0, 1;
  return K;
}

Camera Camera::FromK(const Eigen::Matrix3d& K, const std::vector<double>& dist, int width, int height) {
  Camera c;
  c.width = width;
  c.height = height;
  c.fx = K(0, 0);
  c.skew = K(0, 1);
  c.cx = K(0, 2);
  c.fy = K(1, 1);
  c.cy = K(1, 2);
  if (dist.size() > 0) c.k1 = dist[0];
  if (dist.size() > 1) c.k2 = dist[1];
  if (dist.size() > 2) c.p1 = dist[2];
  if (dist.size() > 3) c.p2 = dist[3];
  if (dist.size() > 4) c.k3 = dist[4];
  return c;
}

// ---------------------------------------------------------------- OpenCV YAML
namespace {
// The file is parsed with yaml-cpp, not cv::FileStorage: FileStorage hung (> 10 s) on a 63-byte garbled file
// found by fuzz_camera, allocated 48 GB for "cols: )" and threw std::length_error on a garbled key.
// Reads an `!!opencv-matrix` mapping (rows, cols, dt, data) after checking the sizes against the data, into
// row-major doubles. An absent node gives an empty vector.
std::vector<double> ReadSmallOpenCvMatrix(const YAML::Node& node, const std::string& path, const char* key,
                                          int* rows_out, int* cols_out) {
  *rows_out = *cols_out = 0;
  if (!node || node.IsNull()) return {};
  if (!node.IsMap()) ThrowInput("{}: '{}' is not an OpenCV matrix (rows, cols, dt, data)", path, key);
  const YAML::Node rows = node["rows"], cols = node["cols"], dt = node["dt"], data = node["data"];
  int r = 0, c = 0;
  try {
    if (!rows || !cols || !rows.IsScalar() || !cols.IsScalar()) throw YAML::Exception(YAML::Mark(), "");
    r = rows.as<int>();
    c = cols.as<int>();
  } catch (const YAML::Exception&) {
    ThrowInput("{}: '{}' needs integer 'rows' and 'cols'", path, key);
  }
  if (r < 1 || r > 16 || c < 1 || c > 16)
    ThrowInput("{}: '{}' has {}x{} elements (expected at most 16x16)", path, key, r, c);
  if (!dt || !dt.IsScalar() || (dt.Scalar() != "d" && dt.Scalar() != "f"))
    ThrowInput("{}: '{}' dt must be 'd' or 'f'", path, key);
  if (!data || !data.IsSequence() || data.size() != size_t(r) * size_t(c))
    ThrowInput("{}: '{}' data must be a list of {} numbers", path, key, r * c);
  std::vector<double> m(size_t(r) * size_t(c));
  for (size_t i = 0; i < m.size(); ++i) {
    const YAML::Node v = data[i];
    if (!v.IsScalar()) ThrowInput("{}: '{}' element {} is not a number", path, key, i);
    m[i] = ParseDouble(v.Scalar(), fmt::format("{}: '{}' element {}", path, key, i));
  }
  *rows_out = r;
  *cols_out = c;
  return m;
}

int ReadImageSize(const YAML::Node& root, const char* key, const std::string& path) {
  const YAML::Node n = root[key];
  if (!n) ThrowInput("{}: missing field 'image_width' or 'image_height'", path);
  if (!n.IsScalar()) ThrowInput("{}: image_width and image_height must be integers", path);
  return static_cast<int>(ParseInt(n.Scalar(), fmt::format("{}: {}", path, key)));
}
}  // namespace

Camera ReadOpenCvCameraYaml(const std::string& path) {
  RequireReadableFile(path);
  std::string text = ReadFileToString(path, uint64_t(1) << 20);
  // OpenCV writes "%YAML:1.0", which is not YAML's directive syntax: drop that first line.
  if (text.rfind("%YAML", 0) == 0) {
    const size_t nl = text.find('\n');
    text = nl == std::string::npos ? std::string() : text.substr(nl + 1);
  }
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    ThrowInput("{}: not a valid OpenCV camera file ({})", path, e.what());
  }
  if (!root.IsMap()) ThrowInput("{}: cannot be parsed as an OpenCV camera file (no mapping of fields)", path);
  std::vector<double> Kv, dist;
  int w = 0, h = 0, kr = 0, kc = 0, dr = 0, dc = 0;
  try {
    Kv = ReadSmallOpenCvMatrix(root["camera_matrix"], path, "camera_matrix", &kr, &kc);
    if (Kv.empty()) ThrowInput("{}: missing field 'camera_matrix'", path);
    if (kr != 3 || kc != 3) ThrowInput("{}: camera_matrix must be 3x3, found {}x{}", path, kr, kc);
    dist = ReadSmallOpenCvMatrix(root["distortion_coefficients"], path, "distortion_coefficients", &dr, &dc);
    if (dist.empty()) dist = ReadSmallOpenCvMatrix(root["dist_coeffs"], path, "dist_coeffs", &dr, &dc);
    w = ReadImageSize(root, "image_width", path);
    h = ReadImageSize(root, "image_height", path);
  } catch (const InputError&) {
    throw;
  } catch (const YAML::Exception& e) {
    ThrowInput("{}: not a valid OpenCV camera file ({})", path, e.what());
  }
  Eigen::Matrix3d Ke;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) Ke(r, c) = Kv[size_t(r) * 3 + c];
  if (!(dist.empty() || dist.size() == 4 || dist.size() == 5 || dist.size() == 8 || dist.size() == 12 ||
        dist.size() == 14))
    ThrowInput("{}: distortion_coefficients has {} values (expected 4, 5, 8, 12 or 14)", path, dist.size());
  for (size_t i = 5; i < dist.size(); ++i)
    if (dist[i] != 0.0)
      ThrowInput("{}: distortion coefficient #{} = {} (rational/thin-prism terms are not supported)", path, i,
                 dist[i]);
  if (Ke(1, 0) != 0 || Ke(2, 0) != 0 || Ke(2, 1) != 0 || Ke(2, 2) != 1)
    ThrowInput("{}: camera_matrix is not of the form [fx s cx; 0 fy cy; 0 0 1]", path);
  Camera cam = Camera::FromK(Ke, dist, w, h);
  try {
    cam.Check();
  } catch (const InputError& e) {
    ThrowInput("{}: {}", path, e.what());
  }
  return cam;
}

void WriteOpenCvCameraYaml(const Camera& camera, const std::string& path) {
  camera.Check();
  AtomicFile out(path);
  {
    cv::FileStorage fs(out.temp_path(), cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) ThrowInput("{}: cannot open for writing", path);
    fs << "image_width" << camera.width << "image_height" << camera.height;
    cv::Mat K(3, 3, CV_64F);
    const Eigen::Matrix3d Ke = camera.K();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) K.at<double>(r, c) = Ke(r, c);
    fs << "camera_matrix" << K;
    cv::Mat D(1, 5, CV_64F);
    const auto d = camera.OpenCvDistortion();
    for (int i = 0; i < 5; ++i) D.at<double>(0, i) = d[i];
    fs << "distortion_coefficients" << D;
  }
  out.Commit();
}

// ---------------------------------------------------------------- COLMAP
Camera CameraFromColmap(const std::string& model, int width, int height, const std::vector<double>& p) {
  auto need = [&](size_t n) {
    if (p.size() != n)
      ThrowInput("COLMAP camera model {} needs {} parameters, got {}", model, n, p.size());
  };
  Camera c;
  c.width = width;
  c.height = height;
  if (model == "SIMPLE_PINHOLE") {
    need(3);
    c.fx = c.fy = p[0]; c.cx = p[1]; c.cy = p[2];
  } else if (model == "PINHOLE") {
    need(4);
    c.fx = p[0]; c.fy = p[1]; c.cx = p[2]; c.cy = p[3];
  } else if (model == "SIMPLE_RADIAL") {
    need(4);
    c.fx = c.fy = p[0]; c.cx = p[1]; c.cy = p[2]; c.k1 = p[3];
  } else if (model == "RADIAL") {
    need(5);
    c.fx = c.fy = p[0]; c.cx = p[1]; c.cy = p[2]; c.k1 = p[3]; c.k2 = p[4];
  } else if (model == "OPENCV") {
    need(8);
    c.fx = p[0]; c.fy = p[1]; c.cx = p[2]; c.cy = p[3];
    c.k1 = p[4]; c.k2 = p[5]; c.p1 = p[6]; c.p2 = p[7];
  } else {
    ThrowInput("unsupported COLMAP camera model '{}' (supported: SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, "
               "RADIAL, OPENCV)", model);
  }
  c.cx -= 0.5;  // COLMAP: centre of the top-left pixel at (0.5, 0.5); rivermetry: (0, 0)
  c.cy -= 0.5;
  c.Check();
  return c;
}

void CameraToColmap(const Camera& c, std::string* model, std::vector<double>* params,
                    const std::string& forced) {
  c.Check();
  if (c.skew != 0) ThrowInput("camera has skew {} which no COLMAP model represents", c.skew);
  if (c.k3 != 0 && (forced.empty() || forced != "FULL_OPENCV"))
    ThrowInput("camera has k3 = {} which the supported COLMAP models do not represent", c.k3);
  const double cx = c.cx + 0.5, cy = c.cy + 0.5;
  const bool same_f = c.fx == c.fy;
  const bool tangential = c.p1 != 0 || c.p2 != 0;
  std::string m = forced;
  if (m.empty()) {
    if (tangential || !same_f)
      m = c.HasDistortion() ? "OPENCV" : "PINHOLE";
    else if (c.k2 != 0)
      m = "RADIAL";
    else if (c.k1 != 0)
      m = "SIMPLE_RADIAL";
    else
      m = "SIMPLE_PINHOLE";
  }
  auto fail = [&]() { ThrowInput("camera cannot be represented exactly by COLMAP model {}", m); };
  if (m == "SIMPLE_PINHOLE") {
    if (!same_f || c.HasDistortion()) fail();
    *params = {c.fx, cx, cy};
  } else if (m == "PINHOLE") {
    if (c.HasDistortion()) fail();
    *params = {c.fx, c.fy, cx, cy};
  } else if (m == "SIMPLE_RADIAL") {
    if (!same_f || tangential || c.k2 != 0) fail();
    *params = {c.fx, cx, cy, c.k1};
  } else if (m == "RADIAL") {
    if (!same_f || tangential) fail();
    *params = {c.fx, cx, cy, c.k1, c.k2};
  } else if (m == "OPENCV") {
    *params = {c.fx, c.fy, cx, cy, c.k1, c.k2, c.p1, c.p2};
  } else {
    ThrowInput("unsupported COLMAP camera model '{}'", m);
  }
  *model = m;
}

Camera ParseColmapCameraLine(const std::string& line, int* camera_id) {
  std::istringstream in(line);
  int id = 0, w = 0, h = 0;
  std::string model;
  if (!(in >> id >> model >> w >> h)) ThrowInput("COLMAP camera line '{}' is not 'ID MODEL WIDTH HEIGHT PARAMS'", line);
  std::vector<double> params;
  std::string tok;
  while (in >> tok) params.push_back(ParseDouble(tok, "COLMAP camera parameter"));
  if (camera_id) *camera_id = id;
  return CameraFromColmap(model, w, h, params);
}

std::string FormatColmapCameraLine(const Camera& camera, int camera_id) {
  std::string model;
  std::vector<double> params;
  CameraToColmap(camera, &model, &params);
  std::string s = fmt::format("{} {} {} {}", camera_id, model, camera.width, camera.height);
  for (double v : params) s += fmt::format(" {:.17g}", v);
  return s;
}

// ---------------------------------------------------------------- interior orientation
void InteriorOrientation::Check() const {
  const std::pair<const char*, double> fields[] = {
      {"principal_distance_mm", principal_distance_mm}, {"xp_mm", xp_mm}, {"yp_mm", yp_mm},
      {"sensor_width_mm", sensor_width_mm}, {"sensor_height_mm", sensor_height_mm}, {"a1", a1}, {"a2", a2},
      {"a3", a3}, {"r0_mm", r0_mm}, {"b1", b1}, {"b2", b2}, {"c1", c1}, {"c2", c2}};
  for (const auto& [name, v] : fields)
    if (!Finite(v)) ThrowInput("interior orientation field {} = {} is not finite", name, v);
  RM_CHECK_OPTION(principal_distance_mm > 0, "principal_distance_mm", principal_distance_mm);
  RM_CHECK_OPTION(sensor_width_mm > 0, "sensor_width_mm", sensor_width_mm);
  RM_CHECK_OPTION(sensor_height_mm > 0, "sensor_height_mm", sensor_height_mm);
  RM_CHECK_OPTION(width_px > 0, "width_px", width_px);
  RM_CHECK_OPTION(height_px > 0, "height_px", height_px);
  RM_CHECK_OPTION(r0_mm >= 0, "r0_mm", r0_mm);
}

Camera CameraFromInteriorOrientation(const InteriorOrientation& io) {
  io.Check();
  const double px = io.sensor_width_mm / io.width_px, py = io.sensor_height_mm / io.height_px;
  const double c = io.principal_distance_mm;
  const double r02 = io.r0_mm * io.r0_mm;
  const double s = io.a1 * r02 + io.a2 * r02 * r02 + io.a3 * r02 * r02 * r02;
  const double m = 1.0 - s;
  if (!(m > 0)) ThrowInput("interior orientation: balanced radial distortion at r0 = {} mm gives scale {}", io.r0_mm, m);
  Camera cam;
  cam.width = io.width_px;
  cam.height = io.height_px;
  cam.fx = m * c * (1.0 + io.c1) / px;
  cam.skew = -m * c * io.c2 / px;
  cam.fy = m * c / py;
  cam.cx = 0.5 * (io.width_px - 1) + io.xp_mm / px;
  cam.cy = 0.5 * (io.height_px - 1) - io.yp_mm / py;
  cam.k1 = io.a1 * c * c / m;
  cam.k2 = io.a2 * std::pow(c, 4) / m;
  cam.k3 = io.a3 * std::pow(c, 6) / m;
  cam.p2 = io.b1 * c / m;
  cam.p1 = -io.b2 * c / m;
  cam.Check();
  return cam;
}

InteriorOrientation InteriorOrientationFromCamera(const Camera& cam, double sw, double sh, double r0) {
  cam.Check();
  RM_CHECK_OPTION(sw > 0, "sensor_width_mm", sw);
  RM_CHECK_OPTION(sh > 0, "sensor_height_mm", sh);
  RM_CHECK_OPTION(r0 >= 0, "r0_mm", r0);
  InteriorOrientation io;
  io.width_px = cam.width;
  io.height_px = cam.height;
  io.sensor_width_mm = sw;
  io.sensor_height_mm = sh;
  io.r0_mm = r0;
  const double px = sw / cam.width, py = sh / cam.height;
  const double M = cam.fy * py;  // m * c
  // Solve q = k1 (r0/c)^2 + k2 (r0/c)^4 + k3 (r0/c)^6 with c = M (1 + q) by fixed-point iteration.
  double q = 0;
  for (int it = 0; it < 200 && r0 > 0; ++it) {
    const double c = M * (1.0 + q);
    const double t = (r0 / c) * (r0 / c);
    const double qn = cam.k1 * t + cam.k2 * t * t + cam.k3 * t * t * t;
    if (std::abs(qn - q) < 1e-17) { q = qn; break; }
    q = qn;
  }
  const double m = 1.0 / (1.0 + q);
  const double c = M / m;
  io.principal_distance_mm = c;
  io.c1 = cam.fx * px / M - 1.0;
  io.c2 = -cam.skew * px / M;
  io.a1 = cam.k1 * m / (c * c);
  io.a2 = cam.k2 * m / std::pow(c, 4);
  io.a3 = cam.k3 * m / std::pow(c, 6);
  io.b1 = cam.p2 * m / c;
  io.b2 = -cam.p1 * m / c;
  io.xp_mm = (cam.cx - 0.5 * (cam.width - 1)) * px;
  io.yp_mm = -(cam.cy - 0.5 * (cam.height - 1)) * py;
  return io;
}

InteriorOrientation ReadInteriorOrientationYaml(const std::string& path) {
  YAML::Node root = LoadYamlFile(path);
  InteriorOrientation io;
  YamlReader r(root, path);
  io.principal_distance_mm = r.Required<double>("principal_distance_mm");
  io.xp_mm = r.Optional<double>("xp_mm", 0.0);
  io.yp_mm = r.Optional<double>("yp_mm", 0.0);
  io.sensor_width_mm = r.Required<double>("sensor_width_mm");
  io.sensor_height_mm = r.Required<double>("sensor_height_mm");
  io.width_px = r.Required<int>("width_px");
  io.height_px = r.Required<int>("height_px");
  io.a1 = r.Optional<double>("a1", 0.0);
  io.a2 = r.Optional<double>("a2", 0.0);
  io.a3 = r.Optional<double>("a3", 0.0);
  io.r0_mm = r.Optional<double>("r0_mm", 0.0);
  io.b1 = r.Optional<double>("b1", 0.0);
  io.b2 = r.Optional<double>("b2", 0.0);
  io.c1 = r.Optional<double>("c1", 0.0);
  io.c2 = r.Optional<double>("c2", 0.0);
  try {
    io.Check();
  } catch (const InputError& e) {
    ThrowInput("{}: {}", path, e.what());
  }
  return io;
}

void WriteInteriorOrientationYaml(const InteriorOrientation& io, const std::string& path) {
  io.Check();
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  e << YAML::Comment("rivermetry interior orientation (mm, y up, forward distortion; see core/camera.h)");
  e << YAML::BeginMap;
  e << YAML::Key << "principal_distance_mm" << YAML::Value << io.principal_distance_mm;
  e << YAML::Key << "xp_mm" << YAML::Value << io.xp_mm << YAML::Key << "yp_mm" << YAML::Value << io.yp_mm;
  e << YAML::Key << "sensor_width_mm" << YAML::Value << io.sensor_width_mm;
  e << YAML::Key << "sensor_height_mm" << YAML::Value << io.sensor_height_mm;
  e << YAML::Key << "width_px" << YAML::Value << io.width_px;
  e << YAML::Key << "height_px" << YAML::Value << io.height_px;
  e << YAML::Key << "a1" << YAML::Value << io.a1 << YAML::Key << "a2" << YAML::Value << io.a2;
  e << YAML::Key << "a3" << YAML::Value << io.a3 << YAML::Key << "r0_mm" << YAML::Value << io.r0_mm;
  e << YAML::Key << "b1" << YAML::Value << io.b1 << YAML::Key << "b2" << YAML::Value << io.b2;
  e << YAML::Key << "c1" << YAML::Value << io.c1 << YAML::Key << "c2" << YAML::Value << io.c2;
  e << YAML::EndMap;
  WriteFileAtomic(path, std::string(e.c_str()) + "\n");
}

Camera ReadCameraFile(const std::string& path) {
  const std::string text = ReadFileToString(path, 1 << 20);
  if (text.find("camera_matrix") != std::string::npos) return ReadOpenCvCameraYaml(path);
  if (text.find("principal_distance_mm") != std::string::npos)
    return CameraFromInteriorOrientation(ReadInteriorOrientationYaml(path));
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    try {
      return ParseColmapCameraLine(line);
    } catch (const InputError& e) {
      ThrowInput("{}: {}", path, e.what());
    }
  }
  ThrowInput("{}: not a camera file (expected OpenCV YAML with camera_matrix, an interior orientation YAML "
             "with principal_distance_mm, or a COLMAP cameras.txt line)", path);
}

}  // namespace rivermetry
