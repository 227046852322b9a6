#include "python/src/common.h"

namespace rivermetry::python {

void BindStages(py::module_& m) {}

}  // namespace rivermetry::python
