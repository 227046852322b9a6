#include "sfm/camera_network.h"

namespace rivermetry {

CameraNetwork CameraNetworkFromModel(const ColmapModel& model, const std::string& crs,
                                     const Eigen::Vector3d& local_origin) {
  CameraNetwork n;
  n.crs = crs;
  n.local_origin = local_origin;
  for (const auto& [id, im] : model.images) {
    NetworkImage ni;
    ni.image_id = static_cast<int32_t>(id);
    ni.name = im.name;
    ni.camera = model.cameras.at(im.camera_id).ToCamera();
    ni.cam_from_world = im.CamFromWorld();
    n.images.push_back(ni);
  }
  return n;
}

}  // namespace rivermetry
