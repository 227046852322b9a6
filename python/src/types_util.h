// Array helpers shared by the types_*.cc files of the Python module (internal).
#pragma once

#include <cstdint>
#include <string>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "core/error.h"
#include "python/src/common.h"

#include "core/csv.h"
#include "discharge/tracks.h"

namespace rivermetry::python {

// The lists bound as Python classes (Gcps, ImageObservations, SurfaceTracks) with their arrays as views.
struct GcpList {
  std::vector<Gcp> items;
};
struct ObservationList {
  std::vector<ImageObservation> items;
};
struct TrackList {
  std::vector<discharge::SurfaceTrack> items;
  int skipped_rows = 0;  // rows of the file left out (status not 'kept')
};

// `obj` as a numpy array of a numeric dtype (integer dtypes only when `integer`); InputError naming `what`
// for strings, objects and other dtypes.
py::array ToNumeric(const py::object& obj, const std::string& what, bool integer);
// `obj` as a C-contiguous float64 array of shape (N, cols), or (N,) when cols == 0 (a copy only when needed).
py::array_t<double, py::array::c_style> DoubleRows(const py::object& obj, py::ssize_t cols, const std::string& what);
// Same for integers, every value within [lo, hi].
py::array_t<int64_t, py::array::c_style> IntRows(const py::object& obj, py::ssize_t cols, const std::string& what,
                                                 int64_t lo, int64_t hi);
std::string ShapeString(const py::array& a);
// A str or os.PathLike argument as a path string.
std::string PathArg(const py::object& p);

// A numpy view of `rows` x `cols` elements of T starting at `data`, `row_stride` bytes between rows, kept alive
// by `owner` (the Python object holding the C++ storage). cols == 0: a 1-D view of `rows` elements.
template <typename T>
py::array View(const T* data, size_t rows, size_t cols, size_t row_stride, const py::object& owner,
               bool writeable = true) {
  py::array a;
  if (cols == 0)
    a = py::array_t<T>({py::ssize_t(rows)}, {py::ssize_t(row_stride)}, data, owner);
  else
    a = py::array_t<T>({py::ssize_t(rows), py::ssize_t(cols)}, {py::ssize_t(row_stride), py::ssize_t(sizeof(T))}, data,
                       owner);
  if (!writeable) py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

}  // namespace rivermetry::python
