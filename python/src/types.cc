// The data types with numpy views: Camera, Pose, PointCloud, TriangleMesh, GCPs, tracks and velocities,
// profiles, discharge results.
#include "python/src/common.h"

namespace rivermetry::python {

void BindTypes(py::module_& m) {}

}  // namespace rivermetry::python
