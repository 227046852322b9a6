// The CSV tables of the data contract with numpy views: GCPs and image observations (core/csv.h), surface tracks
// (discharge/tracks.h), velocities.csv and tracks_filtered.csv (the velocimetry stages' tables, read through
// core's CsvTable), profiles (core/profile.h) and the hydraulic geometry of a section (bathymetry/section.h).
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <map>
#include <optional>
#include <set>

#include "bathymetry/section.h"
#include "core/csv.h"
#include "core/profile.h"
#include "discharge/tracks.h"
#include "python/src/types_util.h"

namespace rivermetry::python {
namespace {

std::vector<std::string> Strings(const py::object& obj, size_t n, const std::string& what) {
  if (py::isinstance<py::str>(obj)) return std::vector<std::string>(n, obj.cast<std::string>());
  std::vector<std::string> out;
  try {
    for (const auto& v : obj) out.push_back(py::str(v));
  } catch (const py::error_already_set&) {
    ThrowInput("{}: expected a sequence of strings", what);
  }
  if (out.size() != n) ThrowInput("{}: expected {} values, got {}", what, n, out.size());
  return out;
}

py::list ToList(const std::vector<std::string>& v) {
  py::list l;
  for (const auto& s : v) l.append(s);
  return l;
}

// ---- a CSV table by columns (velocities.csv, tracks_filtered.csv) ------------------------------------------------

// Columns whose every non-empty cell is a number are float64 (empty cells NaN); the others are text.
struct ColumnTable {
  std::string path;
  std::vector<std::string> names;
  std::map<std::string, std::vector<double>> numbers;
  std::map<std::string, std::vector<std::string>> text;
  size_t rows = 0;

  static bool ParseNumber(const std::string& s, double* v) {
    if (s.empty()) {
      *v = std::nan("");
      return true;
    }
    char* end = nullptr;
    errno = 0;
    *v = std::strtod(s.c_str(), &end);
    return end == s.c_str() + s.size();
  }

  void Read(const std::string& file, const std::vector<std::string>& required) {
    const CsvTable t = CsvTable::Read(file);
    path = file;
    for (const auto& r : required) t.Column(r);  // InputError naming the file and the missing column
    rows = t.rows();
    names = t.header();
    for (int c = 0; c < int(names.size()); ++c) {
      std::vector<double> v(rows);
      bool numeric = true;
      for (size_t r = 0; r < rows && numeric; ++r) numeric = ParseNumber(t.Cell(r, c), &v[r]);
      if (numeric) {
        numbers[names[c]] = std::move(v);
      } else {
        std::vector<std::string> s(rows);
        for (size_t r = 0; r < rows; ++r) s[r] = t.Cell(r, c);
        text[names[c]] = std::move(s);
      }
    }
  }

  void Write(const std::string& file) const {
    std::vector<std::vector<std::string>> out(rows, std::vector<std::string>(names.size()));
    for (size_t c = 0; c < names.size(); ++c) {
      auto it = numbers.find(names[c]);
      for (size_t r = 0; r < rows; ++r) {
        if (it != numbers.end()) {
          const double v = it->second[r];
          out[r][c] = std::isnan(v) ? "" : (v == std::floor(v) && std::abs(v) < 1e15 ? fmt::format("{}", int64_t(v))
                                                                                     : fmt::format("{}", v));
        } else {
          out[r][c] = text.at(names[c])[r];
        }
      }
    }
    WriteCsv(file, names, out);
  }

  py::object Column(const py::object& self, const std::string& name) const {
    if (auto it = numbers.find(name); it != numbers.end())
      return View(it->second.data(), rows, 0, sizeof(double), self);
    if (auto it = text.find(name); it != text.end()) return ToList(it->second);
    throw py::key_error(fmt::format("{}: no column '{}' (have: {})", path.empty() ? "table" : path, name,
                                    fmt::join(names, ", ")));
  }

  void Set(const std::string& name, const py::object& values) {
    const bool is_new = !numbers.count(name) && !text.count(name);
    if (is_new && names.empty()) {
      // the first column fixes the row count
      try {
        rows = size_t(py::len(values));
      } catch (const py::error_already_set&) {
        ThrowInput("table column '{}': expected a sequence", name);
      }
    }
    py::array a;
    try {
      a = py::array::ensure(values);
    } catch (...) {
    }
    const char kind = a ? a.dtype().kind() : 'O';
    if (kind == 'i' || kind == 'u' || kind == 'f' || kind == 'b') {
      const auto d = DoubleRows(values, 0, "table column '" + name + "'");
      if (size_t(d.shape(0)) != rows) ThrowInput("table column '{}': expected {} rows, got {}", name, rows, d.shape(0));
      auto& v = numbers[name];
      if (v.empty()) v.resize(rows);
      std::copy(d.data(), d.data() + rows, v.begin());
      text.erase(name);
    } else {
      if (numbers.count(name)) ThrowInput("table column '{}' is numeric: assign numbers", name);
      text[name] = Strings(values, rows, "table column '" + name + "'");
    }
    if (is_new) names.push_back(name);
  }

  const std::vector<double>& Numbers(const std::string& name) const {
    auto it = numbers.find(name);
    if (it == numbers.end()) ThrowInput("{}: column '{}' is missing or not numeric", path, name);
    return it->second;
  }
};

// velocities.csv: the contract columns every velocimetry method writes.
const std::vector<std::string> kVelocityColumns = {"track_id", "X",         "Y",           "Z",     "vx_m_s",
                                                   "vy_m_s",   "speed_m_s", "direction_deg", "status"};
// tracks_filtered.csv / tracks_raw.csv: one row per point of a track.
const std::vector<std::string> kTrackPointColumns = {"track_id", "frame", "time_s", "x_px", "y_px", "X", "Y", "Z"};

struct VelocityTable : ColumnTable {};
struct TrackPointTable : ColumnTable {};

template <typename Cls>
void BindColumnTable(Cls& c, const std::vector<std::string>& required, const char* read_doc) {
  using T = typename Cls::type;
  c.def_static(
          "read",
          [required](const py::object& path) {
            T t;
            t.Read(PathArg(path), required);
            return t;
          },
          py::arg("path"), read_doc)
      .def(py::init([required](const py::object& columns) {
             T t;
             if (columns.is_none()) return t;
             for (const auto& [k, v] : columns.cast<py::dict>()) t.Set(py::str(k), py::reinterpret_borrow<py::object>(v));
             for (const auto& r : required)
               if (!t.numbers.count(r) && !t.text.count(r)) ThrowInput("table: missing column '{}'", r);
             return t;
           }),
           py::arg("columns") = py::none(),
           "A table from {column name: array or list of strings} (copied in; the contract's columns required), or "
           "an empty one.");
}

// ---- profile ------------------------------------------------------------------------------------------------------

py::array Stations(const py::object& self) {
  auto& s = self.cast<ProfileTableSection&>();
  return View(s.points.empty() ? nullptr : &s.points[0].station_m, s.points.size(), 0, sizeof(ProfilePoint), self);
}

}  // namespace

void BindTableTypes(py::module_& m) {
  // ---- GCPs
  py::class_<GcpList>(m, "Gcps",
                               "Ground control points (core ReadGcps / WriteGcps): id,X,Y,Z[,sigma_xy,sigma_z][,check], "
                               "X = easting, Y = northing, Z = height in metres (project CRS). Views (no copy, strided "
                               "over the C++ records): xyz (N x 3 float64, m), sigma_xy_m, sigma_z_m (N float64, m), "
                               "check (N bool: check points, left out of adjustments); ids a list of str.")
      .def(py::init([](const py::object& ids, const py::object& xyz, const py::object& sigma_xy_m,
                       const py::object& sigma_z_m, const py::object& check) {
             const auto p = DoubleRows(xyz, 3, "Gcps: xyz");
             const size_t n = size_t(p.shape(0));
             const auto id = Strings(ids, n, "Gcps: ids");
             std::vector<Gcp> g(n);
             std::optional<py::array_t<double, py::array::c_style>> sxy, sz;
             std::optional<py::array_t<int64_t, py::array::c_style>> chk;
             auto col = [&](const py::object& o, const std::string& what) {
               py::array_t<double, py::array::c_style> a;
               if (o.is_none()) return std::optional<py::array_t<double, py::array::c_style>>();
               a = py::isinstance<py::float_>(o) || py::isinstance<py::int_>(o)
                       ? py::array_t<double, py::array::c_style>(std::vector<py::ssize_t>{py::ssize_t(n)})
                       : DoubleRows(o, 0, what);
               if (py::isinstance<py::float_>(o) || py::isinstance<py::int_>(o))
                 for (size_t i = 0; i < n; ++i) a.mutable_data()[i] = o.cast<double>();
               if (size_t(a.shape(0)) != n) ThrowInput("{}: expected {} values, got {}", what, n, a.shape(0));
               return std::optional<py::array_t<double, py::array::c_style>>(a);
             };
             sxy = col(sigma_xy_m, "Gcps: sigma_xy_m");
             sz = col(sigma_z_m, "Gcps: sigma_z_m");
             if (py::isinstance<py::bool_>(check)) {
               chk.emplace(std::vector<py::ssize_t>{py::ssize_t(n)});
               for (size_t i = 0; i < n; ++i) chk->mutable_data()[i] = check.cast<bool>();
             } else if (!check.is_none()) {
               chk = IntRows(check, 0, "Gcps: check", 0, 1);
               if (size_t(chk->shape(0)) != n) ThrowInput("Gcps: check: expected {} values, got {}", n, chk->shape(0));
             }
             for (size_t i = 0; i < n; ++i) {
               g[i].id = id[i];
               g[i].point_in_world = Eigen::Vector3d(p.at(i, 0), p.at(i, 1), p.at(i, 2));
               if (!g[i].point_in_world.allFinite()) ThrowInput("Gcps: xyz row {} is not finite", i);
               if (sxy) g[i].sigma_xy_m = sxy->at(i);
               if (sz) g[i].sigma_z_m = sz->at(i);
               if (chk) g[i].is_check = chk->at(i) != 0;
             }
             return GcpList{std::move(g)};
           }),
           py::arg("ids"), py::arg("xyz"), py::arg("sigma_xy_m") = py::none(), py::arg("sigma_z_m") = py::none(),
           py::arg("check") = py::none(),
           "GCPs from ids (N str) and xyz (N x 3, m); sigma_xy_m, sigma_z_m (m; default 0.01, 0.02) and check (N "
           "bool) optional, each a scalar or N values.")
      .def_static(
          "read", [](const py::object& path) { return GcpList{ReadGcps(PathArg(path))}; }, py::arg("path"),
          "Reads a GCP CSV with core's reader (the one sfm and ptv use). InputError naming the file, line and column.")
      .def(
          "write", [](const GcpList& gl, const py::object& path) { const auto& g = gl.items; WriteGcps(PathArg(path), g); },
          py::arg("path"), "Writes the GCP CSV (id,X,Y,Z,sigma_xy,sigma_z,check; coordinates with 4 decimals, mm).")
      .def("__len__", [](const GcpList& gl) { const auto& g = gl.items; return g.size(); })
      .def_property_readonly(
          "ids",
          [](const GcpList& gl) { const auto& g = gl.items;
            py::list l;
            for (const auto& x : g) l.append(x.id);
            return l;
          },
          "list of the N ids (a copy)")
      .def_property_readonly(
          "xyz",
          [](const py::object& self) {
            auto& g = self.cast<GcpList&>().items;
            return View(g.empty() ? nullptr : g[0].point_in_world.data(), g.size(), 3, sizeof(Gcp), self);
          },
          "N x 3 float64 view (E, N, Z in m)")
      .def_property_readonly(
          "sigma_xy_m",
          [](const py::object& self) {
            auto& g = self.cast<GcpList&>().items;
            return View(g.empty() ? nullptr : &g[0].sigma_xy_m, g.size(), 0, sizeof(Gcp), self);
          },
          "N float64 view: horizontal standard deviation (m)")
      .def_property_readonly(
          "sigma_z_m",
          [](const py::object& self) {
            auto& g = self.cast<GcpList&>().items;
            return View(g.empty() ? nullptr : &g[0].sigma_z_m, g.size(), 0, sizeof(Gcp), self);
          },
          "N float64 view: vertical standard deviation (m)")
      .def_property_readonly(
          "check",
          [](const py::object& self) {
            auto& g = self.cast<GcpList&>().items;
            return View(g.empty() ? nullptr : &g[0].is_check, g.size(), 0, sizeof(Gcp), self);
          },
          "N bool view: true for check points")
      .def("__repr__", [](const GcpList& gl) { const auto& g = gl.items;
        int checks = 0;
        for (const auto& x : g) checks += x.is_check;
        return fmt::format("Gcps({} points, {} check points)", g.size(), checks);
      });

  // ---- image observations
  py::class_<ObservationList>(
      m, "ImageObservations",
      "Pixel observations image,id,x,y (core ReadImageObservations / WriteImageObservations): GCPs, water-line points. "
      "Pixels in the rivermetry convention (centre of the top-left pixel = (0, 0), x right, y down). pixels is an "
      "N x 2 float64 view (no copy); images and ids are lists of str.")
      .def(py::init([](const py::object& images, const py::object& ids, const py::object& pixels) {
             const auto p = DoubleRows(pixels, 2, "ImageObservations: pixels");
             const size_t n = size_t(p.shape(0));
             const auto im = Strings(images, n, "ImageObservations: images");
             const auto id = Strings(ids, n, "ImageObservations: ids");
             std::vector<ImageObservation> o(n);
             for (size_t i = 0; i < n; ++i) {
               o[i].image = im[i], o[i].id = id[i];
               o[i].pixel = Eigen::Vector2d(p.at(i, 0), p.at(i, 1));
               if (!o[i].pixel.allFinite()) ThrowInput("ImageObservations: pixels row {} is not finite", i);
             }
             return ObservationList{std::move(o)};
           }),
           py::arg("images"), py::arg("ids"), py::arg("pixels"),
           "Observations from images (N str or one str for all), ids (N str) and pixels (N x 2, px).")
      .def_static(
          "read", [](const py::object& path) { return ObservationList{ReadImageObservations(PathArg(path))}; }, py::arg("path"),
          "Reads an image,id,x,y CSV with core's reader. InputError naming the file, line and column.")
      .def(
          "write",
          [](const ObservationList& ol, const py::object& path) { const auto& o = ol.items; WriteImageObservations(PathArg(path), o); },
          py::arg("path"), "Writes the image,id,x,y CSV.")
      .def("__len__", [](const ObservationList& ol) { const auto& o = ol.items; return o.size(); })
      .def_property_readonly(
          "images",
          [](const ObservationList& ol) { const auto& o = ol.items;
            py::list l;
            for (const auto& x : o) l.append(x.image);
            return l;
          },
          "list of the N image names")
      .def_property_readonly(
          "ids",
          [](const ObservationList& ol) { const auto& o = ol.items;
            py::list l;
            for (const auto& x : o) l.append(x.id);
            return l;
          },
          "list of the N point ids")
      .def_property_readonly(
          "pixels",
          [](const py::object& self) {
            auto& o = self.cast<ObservationList&>().items;
            return View(o.empty() ? nullptr : o[0].pixel.data(), o.size(), 2, sizeof(ImageObservation), self);
          },
          "N x 2 float64 view (px, centre of the top-left pixel = (0, 0))")
      .def("__repr__", [](const ObservationList& ol) { const auto& o = ol.items;
        std::set<std::string> images;
        for (const auto& x : o) images.insert(x.image);
        return fmt::format("ImageObservations({} observations in {} images)", o.size(), images.size());
      });

  // ---- surface tracks (what discharge reads)
  py::class_<TrackList>(
      m, "SurfaceTracks",
      "Surface velocities on the water plane as the discharge stage reads them (discharge ReadTracksCsv): "
      "x,y,vx_m_s,vy_m_s, or a velocimetry velocities.csv (rows with status 'kept' only). Views (no copy): position "
      "(N x 2 float64, E, N in m, project CRS), velocity (N x 2 float64, vE, vN in m/s).")
      .def(py::init([](const py::object& position, const py::object& velocity) {
             const auto p = DoubleRows(position, 2, "SurfaceTracks: position");
             const auto v = DoubleRows(velocity, 2, "SurfaceTracks: velocity");
             if (p.shape(0) != v.shape(0))
               ThrowInput("SurfaceTracks: position has {} rows, velocity {}", p.shape(0), v.shape(0));
             std::vector<discharge::SurfaceTrack> t(size_t(p.shape(0)));
             for (size_t i = 0; i < t.size(); ++i) {
               t[i].position_in_world = Eigen::Vector2d(p.at(i, 0), p.at(i, 1));
               t[i].velocity_m_s = Eigen::Vector2d(v.at(i, 0), v.at(i, 1));
             }
             return TrackList{std::move(t)};
           }),
           py::arg("position"), py::arg("velocity"), "Tracks from positions (N x 2, m) and velocities (N x 2, m/s).")
      .def_static(
          "read",
          [](const py::object& path) {
            int skipped = 0;
            auto t = discharge::ReadTracksCsv(PathArg(path), &skipped);
            return TrackList{std::move(t), skipped};
          },
          py::arg("path"),
          "Reads tracks with the discharge stage's reader; `skipped_rows` on the result counts the rows left out "
          "(status not 'kept'). InputError naming the file and line.")
      .def(
          "write",
          [](const TrackList& tl, const py::object& path) { const auto& t = tl.items;
            discharge::WriteTracksCsv(PathArg(path), t);
          },
          py::arg("path"), "Writes x,y,vx_m_s,vy_m_s (discharge WriteTracksCsv).")
      .def_readonly("skipped_rows", &TrackList::skipped_rows, "rows of the file left out by read() (status not 'kept')")
      .def("__len__", [](const TrackList& tl) { const auto& t = tl.items; return t.size(); })
      .def_property_readonly(
          "position",
          [](const py::object& self) {
            auto& t = self.cast<TrackList&>().items;
            return View(t.empty() ? nullptr : t[0].position_in_world.data(), t.size(), 2, sizeof(discharge::SurfaceTrack), self);
          },
          "N x 2 float64 view (E, N in m)")
      .def_property_readonly(
          "velocity",
          [](const py::object& self) {
            auto& t = self.cast<TrackList&>().items;
            return View(t.empty() ? nullptr : t[0].velocity_m_s.data(), t.size(), 2, sizeof(discharge::SurfaceTrack), self);
          },
          "N x 2 float64 view (vE, vN in m/s)")
      .def("__repr__", [](const TrackList& tl) { const auto& t = tl.items;
        return fmt::format("SurfaceTracks({} tracks)", t.size());
      });

  // ---- column tables
  py::class_<ColumnTable> table(m, "Table",
                          "A CSV table by columns, read with core's CSV reader (',' ';' or tab, '#' comments, quoted "
                          "fields). A column whose every non-empty cell is a number is a float64 view (empty cells NaN, "
                          "no copy); the others are lists of str. table['name'] gets a column, table['name'] = values "
                          "sets one (copied in, N rows).");
  table
      .def_readonly("path", &ColumnTable::path, "the file it was read from ('' when built in Python)")
      .def_readonly("columns", &ColumnTable::names, "column names in file order")
      .def("__len__", [](const ColumnTable& t) { return t.rows; })
      .def("__getitem__", [](const py::object& self, const std::string& name) { return self.cast<ColumnTable&>().Column(self, name); })
      .def("__setitem__", &ColumnTable::Set)
      .def("__contains__", [](const ColumnTable& t, const std::string& n) { return t.numbers.count(n) || t.text.count(n); })
      .def(
          "write", [](const ColumnTable& t, const py::object& path) { t.Write(PathArg(path)); }, py::arg("path"),
          "Writes the table as CSV (atomically; numbers with the shortest representation that reads back exactly).")
      .def("__repr__", [](const ColumnTable& t) {
        return fmt::format("Table({} rows; {})", t.rows, fmt::join(t.names, ", "));
      });
  BindColumnTable(table, {}, "Reads any CSV table (core CSV reader): e.g. the virtual river's truth/section_*.csv.");

  py::class_<VelocityTable, ColumnTable> vel(
      m, "Velocities",
      "A velocimetry velocities.csv (PTV, LSPIV and STIV all write it; discharge reads it): one row per velocity, the "
      "contract columns track_id (PTV track, LSPIV window, STIV line), X, Y, Z (position on the water, m, project "
      "CRS), vx_m_s, vy_m_s (east, north, m/s), speed_m_s, direction_deg (clockwise from north), status ('kept' or the "
      "reason), plus each method's own columns (PTV: points, duration_s, x0_px..y1_px, stop_reason; LSPIV: col, row, "
      "dx_px, dy_px, peak_ratio, ...; STIV: station_m, along_m_s, coherence, ...). Numeric columns are float64 views.");
  BindColumnTable(vel, kVelocityColumns,
                  "Reads a velocities.csv (core CSV reader); InputError naming the file when a contract column is missing.");
  vel.def_property_readonly(
         "xyz",
         [](const VelocityTable& t) {
           py::array_t<double> out({py::ssize_t(t.rows), py::ssize_t(3)});
           const auto &x = t.Numbers("X"), &y = t.Numbers("Y"), &z = t.Numbers("Z");
           for (size_t i = 0; i < t.rows; ++i) out.mutable_at(i, 0) = x[i], out.mutable_at(i, 1) = y[i], out.mutable_at(i, 2) = z[i];
           return out;
         },
         "N x 3 positions on the water (X, Y, Z in m; a copy: the columns are stored separately)")
      .def_property_readonly(
          "velocity",
          [](const VelocityTable& t) {
            py::array_t<double> out({py::ssize_t(t.rows), py::ssize_t(2)});
            const auto &x = t.Numbers("vx_m_s"), &y = t.Numbers("vy_m_s");
            for (size_t i = 0; i < t.rows; ++i) out.mutable_at(i, 0) = x[i], out.mutable_at(i, 1) = y[i];
            return out;
          },
          "N x 2 velocities (vE, vN in m/s; a copy)")
      .def_property_readonly(
          "kept",
          [](const VelocityTable& t) {
            py::array_t<bool> out(py::ssize_t(t.rows));
            auto it = t.text.find("status");
            for (size_t i = 0; i < t.rows; ++i) out.mutable_at(i) = it != t.text.end() && it->second[i] == "kept";
            return out;
          },
          "N bool: status == 'kept' (the rows discharge uses)")
      .def("__repr__", [](const VelocityTable& t) {
        size_t kept = 0;
        if (auto it = t.text.find("status"); it != t.text.end())
          for (const auto& s : it->second) kept += s == "kept";
        return fmt::format("Velocities({} rows, {} kept; columns {})", t.rows, kept, fmt::join(t.names, ", "));
      });

  py::class_<TrackPointTable, ColumnTable> tp(
      m, "TrackPoints",
      "A PTV tracks_filtered.csv / tracks_raw.csv: one row per point of a track, track_id, frame, time_s (s), x_px, "
      "y_px (px, centre of the top-left pixel = (0, 0)), ncc, X, Y, Z (on the water, m, project CRS; empty = NaN "
      "where not georeferenced), status. Numeric columns are float64 views.");
  BindColumnTable(tp, kTrackPointColumns, "Reads a PTV tracks CSV; InputError naming the file when a column is missing.");
  tp.def("__repr__", [](const TrackPointTable& t) {
    size_t tracks = 0;
    if (auto it = t.numbers.find("track_id"); it != t.numbers.end())
      tracks = std::set<double>(it->second.begin(), it->second.end()).size();
    return fmt::format("TrackPoints({} points of {} tracks)", t.rows, tracks);
  });

  // ---- profiles
  py::class_<ProfileTableSection>(
      m, "ProfileSection",
      "One section's rows of a profile CSV (core/profile.h): station_m (N float64 view, distance along the section "
      "line, m; NaN when the file has no station column), xyz (N x 3 float64 view: E, N, bed elevation Z in m, "
      "project CRS), segment (N int64 view; a new value starts after a gap in the surface; 0 rows without the column).")
      .def(py::init([](const py::object& station_m, const py::object& xyz, const py::object& segment, const std::string& id) {
             const auto s = DoubleRows(station_m, 0, "ProfileSection: station_m");
             const auto p = DoubleRows(xyz, 3, "ProfileSection: xyz");
             if (s.shape(0) != p.shape(0))
               ThrowInput("ProfileSection: station_m has {} values, xyz {} rows", s.shape(0), p.shape(0));
             ProfileTableSection sec;
             sec.id = id;
             for (py::ssize_t i = 0; i < s.shape(0); ++i)
               sec.points.push_back({s.at(i), Eigen::Vector3d(p.at(i, 0), p.at(i, 1), p.at(i, 2))});
             if (!segment.is_none()) {
               const auto g = IntRows(segment, 0, "ProfileSection: segment", INT64_MIN, INT64_MAX);
               if (g.shape(0) != s.shape(0))
                 ThrowInput("ProfileSection: segment has {} values, station_m {}", g.shape(0), s.shape(0));
               sec.segments.assign(g.data(), g.data() + g.shape(0));
             }
             CheckProfilePoints(sec.points, "ProfileSection");
             return sec;
           }),
           py::arg("station_m"), py::arg("xyz"), py::arg("segment") = py::none(), py::arg("id") = "",
           "A profile from stations (N, m, non-decreasing), points (N x 3, m) and optional segments (N integers).")
      .def_readonly("id", &ProfileTableSection::id, "the section/id column's value ('' without that column)")
      .def("__len__", [](const ProfileTableSection& s) { return s.points.size(); })
      .def_property_readonly("station_m", &Stations, "N float64 view (m along the section line)")
      .def_property_readonly(
          "xyz",
          [](const py::object& self) {
            auto& s = self.cast<ProfileTableSection&>();
            return View(s.points.empty() ? nullptr : s.points[0].point_in_world.data(), s.points.size(), 3,
                        sizeof(ProfilePoint), self);
          },
          "N x 3 float64 view (E, N, bed elevation Z in m)")
      .def_property_readonly(
          "segment",
          [](const py::object& self) {
            auto& s = self.cast<ProfileTableSection&>();
            return View(s.segments.data(), s.segments.size(), 0, sizeof(int64_t), self);
          },
          "N int64 view of the segment numbers (0 rows without a segment column)")
      .def_readonly("lines", &ProfileTableSection::lines, "file line of each point (for messages)")
      .def(
          "write",
          [](const ProfileTableSection& s, const py::object& path) { WriteProfileTable(PathArg(path), s.points, s.segments); },
          py::arg("path"),
          "Writes the profile CSV station_m,x,y,z[,segment] (core WriteProfileTable, 4 decimals) as the sections "
          "stage does; the discharge stage reads it.")
      .def("__repr__", [](const ProfileTableSection& s) {
        return fmt::format("ProfileSection(id='{}', {} points, stations {:.3f} .. {:.3f} m)", s.id, s.points.size(),
                           s.points.empty() ? 0.0 : s.points.front().station_m,
                           s.points.empty() ? 0.0 : s.points.back().station_m);
      });

  py::class_<ProfileTable>(m, "ProfileTable",
                           "A profile CSV (the sections stage's <id>_profile.csv, the discharge stage's input) read "
                           "with core ReadProfileTable: station_m,x,y,z[,segment][,section]; several sections when it "
                           "has a section/id column.")
      .def_static(
          "read", [](const py::object& path) { return ReadProfileTable(PathArg(path)); }, py::arg("path"),
          "Reads a profile CSV. InputError naming the file, line and column.")
      .def_readonly("path", &ProfileTable::path, "the file it was read from")
      .def_readonly("has_stations", &ProfileTable::has_stations, "True when the file has a station column")
      .def_readonly("section_column", &ProfileTable::section_column, "header of the section/id column ('' if none)")
      .def_property_readonly(
          "sections",
          [](const py::object& self) {
            auto& t = self.cast<ProfileTable&>();
            py::list l;
            for (auto& s : t.sections) l.append(py::cast(&s, py::return_value_policy::reference_internal, self));
            return l;
          },
          "the sections in order of first appearance (ProfileSection views into this table)")
      .def(
          "select",
          [](const py::object& self, const std::string& id) {
            auto& t = self.cast<ProfileTable&>();
            return py::cast(&t.Select(id), py::return_value_policy::reference_internal, self);
          },
          py::arg("id") = "", "The section `id` ('' = the only one). InputError when absent or ambiguous.")
      .def("__repr__", [](const ProfileTable& t) {
        return fmt::format("ProfileTable('{}', {} section(s))", t.path, t.sections.size());
      });

  // ---- hydraulic geometry
  py::class_<HydraulicGeometry>(m, "HydraulicGeometry",
                                "A section's hydraulic geometry at a water level (bathymetry ComputeHydraulicGeometry, "
                                "the `geometry` of each section in sections.json): metres and m^2; exact for the "
                                "piecewise-linear profile; gaps in the surface are never bridged.")
      .def_static(
          "compute",
          [](const py::object& profile_csv, double water_level_m) {
            return ComputeHydraulicGeometry(ReadProfileCsv(PathArg(profile_csv)), water_level_m);
          },
          py::arg("profile_csv"), py::arg("water_level_m"),
          "The geometry of the profile CSV (segments become gaps) at water_level_m (m, same datum as z).")
      .def_readonly("water_level_m", &HydraulicGeometry::water_level_m, "m")
      .def_readonly("area_m2", &HydraulicGeometry::area_m2, "wetted area (m^2)")
      .def_readonly("top_width_m", &HydraulicGeometry::top_width_m, "top width (m)")
      .def_readonly("wetted_perimeter_m", &HydraulicGeometry::wetted_perimeter_m, "wetted perimeter (m)")
      .def_readonly("hydraulic_radius_m", &HydraulicGeometry::hydraulic_radius_m, "A / P (m; 0 when dry)")
      .def_readonly("mean_depth_m", &HydraulicGeometry::mean_depth_m, "A / B (m; 0 when dry)")
      .def_readonly("max_depth_m", &HydraulicGeometry::max_depth_m, "m")
      .def_readonly("islands", &HydraulicGeometry::islands, "dry stretches between wetted parts")
      .def_readonly("unknown_wetted_width_m", &HydraulicGeometry::unknown_wetted_width_m,
                    "width of gaps with water on both sides (excluded from A, B; m)")
      .def_readonly("complete", &HydraulicGeometry::complete, "False when the water reaches a profile end or a gap")
      .def_readonly("warnings", &HydraulicGeometry::warnings, "warnings (list of str)")
      .def("to_dict", [](const HydraulicGeometry& g) { return JsonToPython(HydraulicGeometryToJson(g)); },
           "The JSON the sections stage writes under `geometry` in sections.json, as a dict (sub_channels listed).")
      .def("__repr__", [](const HydraulicGeometry& g) {
        return fmt::format("HydraulicGeometry(water_level_m={:.4f}, area_m2={:.4f}, top_width_m={:.3f}, "
                           "wetted_perimeter_m={:.3f}, hydraulic_radius_m={:.4f}, max_depth_m={:.3f}, parts={})",
                           g.water_level_m, g.area_m2, g.top_width_m, g.wetted_perimeter_m, g.hydraulic_radius_m,
                           g.max_depth_m, g.parts.size());
      });
}

}  // namespace rivermetry::python
