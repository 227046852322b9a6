// The extension module `rivermetry._rivermetry`; the package `rivermetry` (python/rivermetry/__init__.py)
// re-exports it with the pure-Python helpers (to_pandas).
#include "python/src/common.h"

PYBIND11_MODULE(_rivermetry, m) {
  m.doc() = "rivermetry: photogrammetry-first river hydrometry (C++ stages with numpy arrays in and out)";
  rivermetry::python::BindErrors(m);
  rivermetry::python::BindOptions(m);
  rivermetry::python::BindTypes(m);
  rivermetry::python::BindStages(m);
}
