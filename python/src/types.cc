// The data types with numpy views: Camera, Pose, PointCloud, TriangleMesh, GCPs, tracks and velocities,
// profiles, discharge results. This file holds the array helpers every types_*.cc uses, Camera and Pose;
// types_cloud.cc the clouds and meshes, types_tables.cc the CSV tables (GCPs, observations, tracks, velocities,
// profiles, hydraulic geometry), types_discharge.cc the discharge report.
//
// Views: an attribute backed by a std::vector (PointCloud.xyz, ...) comes back as a numpy array over the C++
// storage with the owning Python object as its base (no copy); writing into it changes the C++ object. Setting
// an attribute copies into the existing storage (same length) or fills an empty one; it never reallocates
// storage that a view may point to (a different length is an InputError: make a new object instead).
#include "python/src/types_util.h"

#include <cmath>

#include "core/camera.h"
#include "core/file_util.h"
#include "core/geometry.h"
#include "velocimetry/ptv_io.h"

namespace rivermetry::python {

void BindCloudTypes(py::module_& m);
void BindTableTypes(py::module_& m);
void BindDischargeTypes(py::module_& m);

py::array ToNumeric(const py::object& obj, const std::string& what, bool integer) {
  py::array a;
  try {
    a = py::array::ensure(obj);
  } catch (...) {
  }
  if (!a) ThrowInput("{}: expected a numeric array, got {}", what, std::string(py::str(py::type::of(obj))));
  const char kind = a.dtype().kind();
  const bool ok = integer ? (kind == 'i' || kind == 'u' || kind == 'b') : (kind == 'i' || kind == 'u' || kind == 'f' || kind == 'b');
  if (!ok)
    ThrowInput("{}: expected a{} array, got dtype {}", what, integer ? "n integer" : " numeric (float64)",
               std::string(py::str(a.dtype())));
  return a;
}

py::array_t<double, py::array::c_style> DoubleRows(const py::object& obj, py::ssize_t cols, const std::string& what) {
  py::array a = ToNumeric(obj, what, false);
  auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
  if (!d) ThrowInput("{}: cannot convert to float64", what);
  if (cols == 0) {
    if (d.ndim() != 1) ThrowInput("{}: expected a 1-D array of N values, got shape {}", what, ShapeString(d));
  } else if (d.ndim() != 2 || d.shape(1) != cols) {
    ThrowInput("{}: expected an N x {} array, got shape {}", what, cols, ShapeString(d));
  }
  return d;
}

py::array_t<int64_t, py::array::c_style> IntRows(const py::object& obj, py::ssize_t cols, const std::string& what,
                                                 int64_t lo, int64_t hi) {
  py::array a = ToNumeric(obj, what, true);
  auto d = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
  if (!d) ThrowInput("{}: cannot convert to int64", what);
  if (cols == 0) {
    if (d.ndim() != 1) ThrowInput("{}: expected a 1-D array of N values, got shape {}", what, ShapeString(d));
  } else if (d.ndim() != 2 || d.shape(1) != cols) {
    ThrowInput("{}: expected an N x {} array, got shape {}", what, cols, ShapeString(d));
  }
  const int64_t* p = d.data();
  for (py::ssize_t i = 0; i < d.size(); ++i)
    if (p[i] < lo || p[i] > hi) ThrowInput("{}: value {} at flat index {} is outside [{}, {}]", what, p[i], i, lo, hi);
  return d;
}

std::string ShapeString(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

std::string PathArg(const py::object& p) { return std::string(py::str(py::module_::import("os").attr("fspath")(p))); }

namespace {

// Applies `f` (in_cols doubles -> out_cols doubles) to every row of an N x in_cols array without the GIL; a single
// row given as a 1-D array of in_cols values gives a 1-D result.
template <typename F>
py::array_t<double> MapRows(const py::object& in, py::ssize_t in_cols, py::ssize_t out_cols, const std::string& what,
                            F&& f) {
  const py::array probe = ToNumeric(in, what, false);
  const bool single = probe.ndim() == 1 && probe.shape(0) == in_cols;
  const auto a = single ? DoubleRows(probe.attr("reshape")(1, in_cols), in_cols, what) : DoubleRows(in, in_cols, what);
  const py::ssize_t n = a.shape(0);
  py::array_t<double> out = single ? py::array_t<double>(out_cols) : py::array_t<double>({n, out_cols});
  const double* src = a.data();
  double* dst = out.mutable_data();
  {
    py::gil_scoped_release release;
    for (py::ssize_t i = 0; i < n; ++i) f(src + i * in_cols, dst + i * out_cols);
  }
  return out;
}

std::string ColmapModelOf(const Camera& c) {
  std::string model;
  std::vector<double> params;
  try {
    CameraToColmap(c, &model, &params);
  } catch (const InputError&) {
    return "BROWN";  // k3 or skew: rivermetry's full pinhole + Brown model, no COLMAP equivalent
  }
  return model;
}

std::string CameraRepr(const Camera& c) {
  return fmt::format("Camera(model='{}', width={}, height={}, fx={:.6g}, fy={:.6g}, cx={:.6g}, cy={:.6g}, k1={:.6g}, "
                     "k2={:.6g}, k3={:.6g}, p1={:.6g}, p2={:.6g}, skew={:.6g})",
                     ColmapModelOf(c), c.width, c.height, c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, c.k3, c.p1, c.p2,
                     c.skew);
}

Eigen::Matrix3d Matrix3(const py::object& obj, const std::string& what) {
  const auto a = DoubleRows(obj, 3, what);
  if (a.shape(0) != 3) ThrowInput("{}: expected a 3 x 3 matrix, got shape {}", what, ShapeString(a));
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = a.at(r, c);
  return m;
}

Eigen::VectorXd Vector(const py::object& obj, py::ssize_t n, const std::string& what) {
  const auto a = DoubleRows(obj, 0, what);
  if (n > 0 && a.shape(0) != n) ThrowInput("{}: expected {} numbers, got shape {}", what, n, ShapeString(a));
  Eigen::VectorXd v(a.shape(0));
  for (py::ssize_t i = 0; i < a.shape(0); ++i) v(i) = a.at(i);
  return v;
}

py::array_t<double> MatrixToArray(const Eigen::MatrixXd& m) {
  py::array_t<double> out({m.rows(), m.cols()});
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) out.mutable_at(r, c) = m(r, c);
  return out;
}

Rigid3d PoseFromMatrix(const py::object& obj) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(ToNumeric(obj, "matrix", false));
  if (!a || a.ndim() != 2)
    ThrowInput("matrix: expected a 3 x 3 rotation, a 3 x 4 [R|t] or a 4 x 4 matrix, got shape {}",
               a ? ShapeString(a) : std::string("?"));
  const py::ssize_t rows = a.shape(0), cols = a.shape(1);
  if (!((rows == 3 && cols == 3) || (rows == 3 && cols == 4) || (rows == 4 && cols == 4)))
    ThrowInput("matrix: expected a 3 x 3 rotation, a 3 x 4 [R|t] or a 4 x 4 matrix, got shape {}", ShapeString(a));
  Eigen::Matrix3d R;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R(r, c) = a.at(r, c);
    if (cols == 4) t(r) = a.at(r, 3);
  }
  if (!R.allFinite() || !t.allFinite()) ThrowInput("matrix: not finite");
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 || R.determinant() < 0)
    ThrowInput("matrix: the 3 x 3 part is not a rotation (R^T R != I or det < 0)");
  return Rigid3d::FromMatrix(R, t);
}

void BindCamera(py::module_& m) {
  py::class_<InteriorOrientation> io_cls(m, "InteriorOrientation",
                                  "Photogrammetric interior orientation in millimetres (Australis / AICON style): "
                                  "principal distance, principal point offset from the image centre (mm, y up), "
                                  "sensor size (mm), image size (px), balanced radial A1..A3 with r0 (mm), "
                                  "decentring B1, B2, affinity C1, C2. Converted exactly to and from Camera.");
  py::class_<Camera> c(m, "Camera",
                       "Camera interior orientation: pinhole with Brown distortion (OpenCV's convention).\n\n"
                       "Pixels: the centre of the top-left pixel is (0, 0), x right, y down (OpenCV; COLMAP's (0.5, 0.5) "
                       "is converted when reading/writing COLMAP lines). Camera frame: x right, y down, z forward.\n"
                       "Fields: width, height (px); fx, fy, cx, cy, skew (px); k1, k2, k3 (radial), p1, p2 "
                       "(tangential), dimensionless on normalised coordinates.\n"
                       "Projection of (X, Y, Z), Z > 0: x = X/Z, y = Y/Z, r2 = x^2 + y^2, "
                       "radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3, xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2), "
                       "yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y, u = fx xd + skew yd + cx, v = fy yd + cy.");
  io_cls.def(py::init<>())
      .def_readwrite("principal_distance_mm", &InteriorOrientation::principal_distance_mm, "principal distance c (mm)")
      .def_readwrite("xp_mm", &InteriorOrientation::xp_mm, "principal point offset x (mm, from the sensor centre)")
      .def_readwrite("yp_mm", &InteriorOrientation::yp_mm, "principal point offset y (mm, from the sensor centre)")
      .def_readwrite("sensor_width_mm", &InteriorOrientation::sensor_width_mm, "sensor width (mm)")
      .def_readwrite("sensor_height_mm", &InteriorOrientation::sensor_height_mm, "sensor height (mm)")
      .def_readwrite("width_px", &InteriorOrientation::width_px, "image width (px)")
      .def_readwrite("height_px", &InteriorOrientation::height_px, "image height (px)")
      .def_readwrite("a1", &InteriorOrientation::a1, "radial distortion A1 (balanced, mm^-2)")
      .def_readwrite("a2", &InteriorOrientation::a2, "radial distortion A2 (mm^-4)")
      .def_readwrite("a3", &InteriorOrientation::a3, "radial distortion A3 (mm^-6)")
      .def_readwrite("r0_mm", &InteriorOrientation::r0_mm, "zero-crossing radius of the balanced radial distortion (mm; 0: unbalanced)")
      .def_readwrite("b1", &InteriorOrientation::b1, "decentring distortion B1 (mm^-1)")
      .def_readwrite("b2", &InteriorOrientation::b2, "decentring distortion B2 (mm^-1)")
      .def_readwrite("c1", &InteriorOrientation::c1, "affinity (scale difference x/y, dimensionless)")
      .def_readwrite("c2", &InteriorOrientation::c2, "shear (dimensionless)")
      .def_static(
          "read", [](const py::object& path) { return ReadInteriorOrientationYaml(PathArg(path)); }, py::arg("path"),
          "Reads an interior-orientation YAML (keys principal_distance_mm, xp_mm, ..., c2). InputError names the file.")
      .def(
          "write", [](const InteriorOrientation& io, const py::object& path) { WriteInteriorOrientationYaml(io, PathArg(path)); },
          py::arg("path"), "Writes the interior-orientation YAML (atomically).")
      .def("to_camera", &CameraFromInteriorOrientation, "The equivalent Camera (pixels, OpenCV convention).")
      .def("__repr__", [](const InteriorOrientation& io) {
        return fmt::format("InteriorOrientation(principal_distance_mm={:.6g}, xp_mm={:.6g}, yp_mm={:.6g}, sensor={:.6g} x "
                           "{:.6g} mm, {} x {} px)",
                           io.principal_distance_mm, io.xp_mm, io.yp_mm, io.sensor_width_mm, io.sensor_height_mm,
                           io.width_px, io.height_px);
      });

  c.def(py::init([](int width, int height, double fx, double fy, double cx, double cy, double k1, double k2, double k3,
                    double p1, double p2, double skew) {
          Camera cam;
          cam.width = width, cam.height = height, cam.fx = fx, cam.fy = fy, cam.cx = cx, cam.cy = cy;
          cam.k1 = k1, cam.k2 = k2, cam.k3 = k3, cam.p1 = p1, cam.p2 = p2, cam.skew = skew;
          cam.Check();
          return cam;
        }),
        py::arg("width"), py::arg("height"), py::arg("fx"), py::arg("fy"), py::arg("cx"), py::arg("cy"),
        py::arg("k1") = 0.0, py::arg("k2") = 0.0, py::arg("k3") = 0.0, py::arg("p1") = 0.0, py::arg("p2") = 0.0,
        py::arg("skew") = 0.0,
        "A camera from its fields (pixels; distortion dimensionless). InputError when unusable (f <= 0, size <= 0, "
        "non-finite).")
      .def_readwrite("width", &Camera::width, "image width (px)")
      .def_readwrite("height", &Camera::height, "image height (px)")
      .def_readwrite("fx", &Camera::fx, "focal length in x (px)")
      .def_readwrite("fy", &Camera::fy, "focal length in y (px)")
      .def_readwrite("cx", &Camera::cx, "principal point x (px, centre of the top-left pixel = 0)")
      .def_readwrite("cy", &Camera::cy, "principal point y (px, centre of the top-left pixel = 0)")
      .def_readwrite("skew", &Camera::skew, "skew (px; non-zero only for interior orientations with affinity C2)")
      .def_readwrite("k1", &Camera::k1, "radial distortion r^2 coefficient")
      .def_readwrite("k2", &Camera::k2, "radial distortion r^4 coefficient")
      .def_readwrite("k3", &Camera::k3, "radial distortion r^6 coefficient")
      .def_readwrite("p1", &Camera::p1, "tangential distortion p1")
      .def_readwrite("p2", &Camera::p2, "tangential distortion p2")
      .def_property_readonly("model", &ColmapModelOf,
                             "The smallest COLMAP model that represents the camera exactly (SIMPLE_PINHOLE, PINHOLE, "
                             "SIMPLE_RADIAL, RADIAL, OPENCV), or 'BROWN' when k3 or skew need rivermetry's full model.")
      .def_property_readonly("K", [](const Camera& cam) { return MatrixToArray(cam.K()); },
                             "3 x 3 camera matrix [[fx, skew, cx], [0, fy, cy], [0, 0, 1]] (px; a copy)")
      .def_property_readonly(
          "distortion", [](const Camera& cam) { return py::array_t<double>(5, cam.OpenCvDistortion().data()); },
          "OpenCV distortion vector (k1, k2, p1, p2, k3) (a copy)")
      .def("has_distortion", &Camera::HasDistortion, "True when any of k1, k2, k3, p1, p2 is non-zero.")
      .def("check", &Camera::Check, "InputError naming the field when the camera is unusable.")
      .def_static(
          "from_K",
          [](const py::object& K, int width, int height, const py::object& dist) {
            const Eigen::VectorXd d = dist.is_none() ? Eigen::VectorXd() : Vector(dist, 0, "dist");
            const Camera cam = Camera::FromK(Matrix3(K, "K"), std::vector<double>(d.data(), d.data() + d.size()),
                                             width, height);
            cam.Check();
            return cam;
          },
          py::arg("K"), py::arg("width"), py::arg("height"), py::arg("dist") = py::none(),
          "Camera from a 3 x 3 matrix K (px) and an OpenCV distortion vector (k1, k2, p1, p2[, k3]).")
      .def_static(
          "from_colmap",
          [](const std::string& model, int width, int height, const std::vector<double>& params) {
            return CameraFromColmap(model, width, height, params);
          },
          py::arg("model"), py::arg("width"), py::arg("height"), py::arg("params"),
          "Camera from a COLMAP model name and its params (COLMAP's order and pixel convention, centre of the "
          "top-left pixel at 0.5, 0.5; converted to (0, 0)). Models: SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, "
          "OPENCV.")
      .def_static(
          "from_colmap_line", [](const std::string& line) { return ParseColmapCameraLine(line); }, py::arg("line"),
          "Camera from one line of COLMAP's cameras.txt: 'CAMERA_ID MODEL WIDTH HEIGHT PARAMS...'.")
      .def(
          "to_colmap",
          [](const Camera& cam, const std::string& model) {
            std::string name;
            std::vector<double> params;
            CameraToColmap(cam, &name, &params, model);
            return py::make_tuple(name, params);
          },
          py::arg("model") = "",
          "(model, params) in COLMAP's order and pixel convention; the smallest exact model unless `model` is given. "
          "InputError when COLMAP cannot represent the camera (k3, skew).")
      .def(
          "colmap_line", [](const Camera& cam, int camera_id) { return FormatColmapCameraLine(cam, camera_id); },
          py::arg("camera_id") = 1, "One line of COLMAP's cameras.txt.")
      .def_static(
          "read", [](const py::object& path) { return ReadCameraFile(PathArg(path)); }, py::arg("path"),
          "Reads any camera file core reads (ReadCameraFile): OpenCV YAML (camera_matrix, distortion_coefficients, "
          "image_width, image_height), interior-orientation YAML (principal_distance_mm, ... in mm) or a one-line "
          "COLMAP cameras.txt (.txt). InputError naming the file.")
      .def(
          "write",
          [](const Camera& cam, const py::object& path_obj, const std::string& format, double sensor_width_mm,
             double sensor_height_mm, double r0_mm, int camera_id) {
            const std::string path = PathArg(path_obj);
            if (format == "opencv") {
              WriteOpenCvCameraYaml(cam, path);
            } else if (format == "colmap") {
              WriteFileAtomic(path, "# CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]\n" + FormatColmapCameraLine(cam, camera_id) + "\n");
            } else if (format == "io") {
              if (!(sensor_width_mm > 0) || !(sensor_height_mm > 0))
                ThrowInput("{}: format='io' needs sensor_width_mm and sensor_height_mm (got {} x {})", path,
                           sensor_width_mm, sensor_height_mm);
              WriteInteriorOrientationYaml(InteriorOrientationFromCamera(cam, sensor_width_mm, sensor_height_mm, r0_mm),
                                           path);
            } else {
              ThrowInput("{}: format '{}' is not one of opencv, colmap, io", path, format);
            }
          },
          py::arg("path"), py::arg("format") = "opencv", py::arg("sensor_width_mm") = 0.0,
          py::arg("sensor_height_mm") = 0.0, py::arg("r0_mm") = 0.0, py::arg("camera_id") = 1,
          "Writes the camera (atomically) as `format`: 'opencv' (OpenCV YAML), 'colmap' (a cameras.txt with one line, "
          "camera_id) or 'io' (interior-orientation YAML in mm: needs sensor_width_mm, sensor_height_mm; r0_mm the "
          "balanced radial zero crossing). The same writers as `rivermetry camera-convert`.")
      .def(
          "to_interior_orientation",
          [](const Camera& cam, double w, double h, double r0) { return InteriorOrientationFromCamera(cam, w, h, r0); },
          py::arg("sensor_width_mm"), py::arg("sensor_height_mm"), py::arg("r0_mm") = 0.0,
          "The interior orientation in mm for a sensor of the given size.")
      .def(
          "project",
          [](const Camera& cam, const py::object& points) {
            return MapRows(points, 3, 2, "project: points_in_cam", [&](const double* s, double* d) {
              const Eigen::Vector2d p = cam.Project(Eigen::Vector3d(s[0], s[1], s[2]));
              d[0] = p.x(), d[1] = p.y();
            });
          },
          py::arg("points_in_cam"),
          "N x 3 points in the camera frame (x right, y down, z forward; any unit) -> N x 2 distorted pixels (centre "
          "of the top-left pixel = (0, 0)). Points with z <= 0 give NaN.")
      .def(
          "unproject",
          [](const Camera& cam, const py::object& pixels, bool normalized) {
            const double nan = std::nan("");
            return MapRows(pixels, 2, 3, "unproject: pixels", [&](const double* s, double* d) {
              bool ok = true;
              if (normalized) {
                const Eigen::Vector2d n = cam.PixelToNormalized(Eigen::Vector2d(s[0], s[1]), &ok);
                d[0] = n.x(), d[1] = n.y(), d[2] = 1.0;
              } else {
                const Eigen::Vector3d r = cam.PixelToRay(Eigen::Vector2d(s[0], s[1]), &ok);
                d[0] = r.x(), d[1] = r.y(), d[2] = r.z();
              }
              if (!ok) d[0] = d[1] = d[2] = nan;
            });
          },
          py::arg("pixels"), py::arg("normalized") = false,
          "N x 2 pixels (distorted, centre of the top-left pixel = (0, 0)) -> N x 3 ray directions in the camera "
          "frame: unit vectors, or (x, y, 1) undistorted normalised coordinates when normalized=True. Rows where the "
          "distortion has no inverse (extreme barrel distortion at the corners) are NaN.")
      .def(
          "undistort",
          [](const Camera& cam, const py::object& pixels) {
            return MapRows(pixels, 2, 2, "undistort: pixels", [&](const double* s, double* d) {
              const Eigen::Vector2d p = cam.UndistortPixel(Eigen::Vector2d(s[0], s[1]));
              d[0] = p.x(), d[1] = p.y();
            });
          },
          py::arg("pixels"),
          "N x 2 distorted pixels -> N x 2 pixels the ideal pinhole camera (same K, no distortion) would have seen.")
      .def(
          "is_in_image",
          [](const Camera& cam, const py::object& pixels, double margin_px) {
            const auto a = DoubleRows(pixels, 2, "is_in_image: pixels");
            py::array_t<bool> out(a.shape(0));
            for (py::ssize_t i = 0; i < a.shape(0); ++i)
              out.mutable_at(i) = cam.IsInImage(Eigen::Vector2d(a.at(i, 0), a.at(i, 1)), margin_px);
            return out;
          },
          py::arg("pixels"), py::arg("margin_px") = 0.0, "N x 2 pixels -> N booleans: inside the image by margin_px.")
      .def("__eq__", [](const Camera& a, const Camera& b) {
        return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy && a.cx == b.cx &&
               a.cy == b.cy && a.skew == b.skew && a.k1 == b.k1 && a.k2 == b.k2 && a.k3 == b.k3 && a.p1 == b.p1 &&
               a.p2 == b.p2;
      })
      .def(py::pickle([](const Camera& c) { return py::make_tuple(c.width, c.height, c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, c.k3, c.p1, c.p2, c.skew); },
                      [](const py::tuple& t) {
                        Camera c;
                        c.width = t[0].cast<int>(), c.height = t[1].cast<int>();
                        double* f[] = {&c.fx, &c.fy, &c.cx, &c.cy, &c.k1, &c.k2, &c.k3, &c.p1, &c.p2, &c.skew};
                        for (int i = 0; i < 10; ++i) *f[i] = t[2 + i].cast<double>();
                        return c;
                      }))
      .def("__repr__", &CameraRepr);
}

void BindPose(py::module_& m) {
  py::class_<Rigid3d>(m, "Pose",
                      "A rigid transform y = R x + t; as a camera pose it is cam_from_world (COLMAP's convention): "
                      "pose.transform(point_in_world) == point_in_cam. Quaternion (w, x, y, z), Hamilton, unit.\n"
                      "Units are those of the world (metres in the project CRS or its local frame).")
      .def(py::init([](const py::object& q, const py::object& t) {
             const Eigen::VectorXd qv = Vector(q, 4, "qvec_wxyz");
             const Eigen::VectorXd tv = Vector(t, 3, "tvec");
             if (!qv.allFinite() || !tv.allFinite()) ThrowInput("Pose: qvec_wxyz and tvec must be finite");
             if (!(std::abs(qv.norm() - 1.0) < 1e-3))
               ThrowInput("Pose: qvec_wxyz has norm {} (must be a unit quaternion)", qv.norm());
             return Rigid3d(Eigen::Quaterniond(qv(0), qv(1), qv(2), qv(3)), tv);
           }),
           py::arg("qvec_wxyz") = std::vector<double>{1, 0, 0, 0}, py::arg("tvec") = std::vector<double>{0, 0, 0},
           "Pose from a unit quaternion (w, x, y, z) and a translation (cam_from_world: t = -R * centre).")
      .def_static("from_matrix", &PoseFromMatrix, py::arg("matrix"),
                  "Pose from a 3 x 3 rotation, a 3 x 4 [R|t] or a 4 x 4 homogeneous matrix.")
      .def_property_readonly(
          "qvec_wxyz",
          [](const Rigid3d& p) {
            const Eigen::Quaterniond& q = p.rotation;
            return py::array_t<double>(4, std::vector<double>{q.w(), q.x(), q.y(), q.z()}.data());
          },
          "unit quaternion (w, x, y, z) of the rotation (a copy)")
      .def_property(
          "tvec", [](const Rigid3d& p) { return py::array_t<double>(3, p.translation.data()); },
          [](Rigid3d& p, const py::object& t) { p.translation = Vector(t, 3, "tvec"); },
          "translation t (world units; a copy; assignable)")
      .def_property_readonly("rotation", [](const Rigid3d& p) { return MatrixToArray(p.R()); }, "3 x 3 rotation matrix R")
      .def_property_readonly("matrix", [](const Rigid3d& p) { return MatrixToArray(p.Matrix()); }, "3 x 4 matrix [R | t]")
      .def_property_readonly(
          "matrix4x4",
          [](const Rigid3d& p) {
            Eigen::Matrix4d h = Eigen::Matrix4d::Identity();
            h.topRows<3>() = p.Matrix();
            return MatrixToArray(h);
          },
          "4 x 4 homogeneous matrix")
      .def_property_readonly(
          "center", [](const Rigid3d& p) { return py::array_t<double>(3, CameraCenterInWorld(p).eval().data()); },
          "camera centre in the world: -R^T t (world units)")
      .def("inverse", &Rigid3d::Inverse, "The inverse transform (world_from_cam for a cam_from_world pose).")
      .def(
          "transform",
          [](const Rigid3d& p, const py::object& points) {
            return MapRows(points, 3, 3, "transform: points", [&](const double* s, double* d) {
              const Eigen::Vector3d y = p.Apply(Eigen::Vector3d(s[0], s[1], s[2]));
              d[0] = y.x(), d[1] = y.y(), d[2] = y.z();
            });
          },
          py::arg("points"), "N x 3 points -> R x + t (point_in_world -> point_in_cam for cam_from_world).")
      .def("__mul__", [](const Rigid3d& a, const Rigid3d& b) { return a * b; },
           "Composition: (a * b).transform(x) == a.transform(b.transform(x)).")
      .def_static(
          "read_json", [](const py::object& path) { return ReadPoseJson(PathArg(path)); }, py::arg("path"),
          "Reads a pose JSON as `rivermetry ptv --pose` does: {\"qvec_wxyz\": [w,x,y,z], \"tvec\": [x,y,z]} "
          "(cam_from_world) at the top level or under \"cam_from_world\" (resection.json). InputError naming the file.")
      .def(
          "write_json", [](const Rigid3d& p, const py::object& path) { WritePoseJson(PathArg(path), p); },
          py::arg("path"),
          "Writes the pose JSON that `rivermetry ptv --pose` reads: {\"cam_from_world\": {\"qvec_wxyz\", \"tvec\"}, "
          "\"center_in_world\"} (atomically).")
      .def_static(
          "read_csv",
          [](const py::object& path) {
            py::dict out;
            for (const auto& [frame, pose] : ReadPosesCsv(PathArg(path))) out[py::int_(frame)] = pose;
            return out;
          },
          py::arg("path"),
          "Per-frame poses CSV (frame,qw,qx,qy,qz,tx,ty,tz; cam_from_world) -> {frame: Pose}, e.g. the virtual "
          "river's truth/video_<view>_poses.csv.")
      .def("__repr__", [](const Rigid3d& p) {
        const Eigen::Quaterniond& q = p.rotation;
        return fmt::format("Pose(qvec_wxyz=[{:.9g}, {:.9g}, {:.9g}, {:.9g}], tvec=[{:.9g}, {:.9g}, {:.9g}])", q.w(),
                           q.x(), q.y(), q.z(), p.translation.x(), p.translation.y(), p.translation.z());
      });
}

}  // namespace

void BindTypes(py::module_& m) {
  BindCamera(m);
  BindPose(m);
  BindCloudTypes(m);
  BindTableTypes(m);
  BindDischargeTypes(m);
}

}  // namespace rivermetry::python
