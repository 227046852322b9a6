// Planar pose with unknown intrinsics: the field setup of RIVeR, Fudaa-LSPIV and KLT-IV, four or more GCPs
// lying on one plane (normally at the water surface) and a camera whose focal length nobody measured.
//
// 1. Gates: at least `min_gcps` (>= 4) GCPs, finite; not collinear in the world (ResectionOptions'
//    spread ratio) nor in the image (minor pixel extent); on one plane: the best-fit plane (PCA) of the GCPs,
//    every GCP within `planar.max_off_plane_m` of it (else an InputError naming the worst one).
// 2. DLT: plane coordinates -> centred, scaled image coordinates (with a camera file, undistorted with its
//    distortion at its focal), cv::findHomography (least squares) on Hartley-normalised points; gated on an
//    empty / non-finite result and on the condition number of the normalised homography (PITFALLS).
// 3. Focal from the homography's two orthogonality constraints (h1' w h2 = 0, h1' w h1 = h2' w h2 with
//    w = K^-T K^-1; Zhang 2000, Sturm & Maybank 1999) for square pixels (or the camera file's aspect) and the
//    principal point at the image centre (or the camera file's), least squares in 1/f^2; pose (R, t) from
//    K^-1 H. The closed form fails near a fronto-parallel view (the constraints vanish): the refinement then
//    starts from several focal lengths.
// 4. Refinement: Ceres, Huber loss, parameters = focal (px), rotation (angle-axis of cam_from_world), camera
//    centre, and k1 (`planar.distortion`; auto: when no camera file gives the lens), continued from the fit
//    without k1 (with 4 GCPs the 8 equations have several exact solutions: this picks the one next to the
//    undistorted fit); a k1 that folds the image before its corners is refused (the fit without k1 is used,
//    with a note). The full projection (true 3-D GCP coordinates, so small off-plane distances are modelled),
//    the other distortion terms the camera file's (or none). Robust rejection as in ResectCamera.
// 5. Precision: covariance of (focal, k1, rotation, centre) scaled by sigma0^2 = sum r^2 / (2n - p) (or
//    `pixel_sigma_px`^2 when the redundancy is below 2). The focal is "determined" when the covariance has
//    full rank and std / focal <= `planar.max_focal_rel_std`. When it is not (a near fronto-parallel view:
//    the focal and the distance to the plane trade off), the camera file's focal is used (ResectCamera with
//    fixed intrinsics) or, without a camera file, an InputError asks for one.
//
// Validity: the pose is exact at the GCPs' plane; away from it its accuracy depends on the focal's. The
// report says so (`validity`): the velocities assume that the water surface is at the plane's height.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/config.h"
#include "core/geometry.h"
#include "velocimetry/resection.h"

namespace rivermetry {

// What is known of the camera: the image size always; with `from_file`, the principal point, the aspect
// ratio fy / fx, the skew and the distortion of `camera` are kept, and its focal is the fallback where the
// GCPs do not determine one. Without a file: square pixels, principal point at the image centre, no
// distortion.
struct PlanarCameraPrior {
  int width = 0, height = 0;
  bool from_file = false;
  Camera camera;        // used when from_file
  std::string source;   // names the camera in messages and the report (file path, or "image size only")
  static PlanarCameraPrior ImageSizeOnly(int width, int height);
  static PlanarCameraPrior FromCamera(const Camera& camera, std::string source);
};

struct PlanarPoseReport {
  Camera camera;                        // the estimated interior orientation (the given one where not estimated)
  Rigid3d cam_from_world;
  Eigen::Vector3d center_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d center_std_m = Eigen::Vector3d::Zero();
  bool focal_determined = false;        // the GCPs determine the focal (std / focal <= max_focal_rel_std)
  std::string focal_source;             // "estimated", or "camera file (not determined by the GCPs)"
  double focal_px = 0;                  // fx of `camera`
  double focal_std_px = 0;              // from the covariance (infinite when rank-deficient)
  double focal_closed_form_px = 0;      // from the homography's constraints (0: not available)
  bool k1_estimated = false;
  double k1 = 0, k1_std = 0;
  double sigma0_px = 0, rms_px = 0, max_px = 0;
  int num_gcps = 0, num_inliers = 0, redundancy = 0;
  std::vector<std::string> ids;
  std::vector<double> residual_px;      // per GCP (inliers and rejected)
  std::vector<bool> inlier;
  std::vector<double> off_plane_m;      // signed distance of each GCP from the best-fit plane
  double max_off_plane_m = 0;
  std::string worst_off_plane_id;
  double plane_height_m = 0;            // mean Z of the GCPs (the height the pose is valid at)
  double plane_tilt_deg = 0;            // angle of the plane's normal to the vertical
  double homography_condition = 0;      // of the normalised DLT homography
  double spread_ratio = 0;              // world collinearity measure (2nd / 1st principal extent)
  std::string camera_source;            // PlanarCameraPrior::source
  std::string validity;                 // "valid at the GCPs' plane only: ..."
  std::vector<std::string> notes;       // what the user should know (no redundancy, k1 not used)
};

// Throws InputError for too few / collinear / non-coplanar GCPs, a degenerate homography, and a focal the
// GCPs do not determine without a camera file; ProcessingError when no pose fits (RMS > max_rms_px).
PlanarPoseReport EstimatePlanarPose(const PlanarCameraPrior& prior, const std::vector<GcpPixel>& gcps,
                                    const ResectionOptions& options = {});

// planar_pose.json: camera (width, height, fx, fy, cx, cy, k1...), pose, focal +- std, residuals and
// off-plane distances per GCP, the plane, the validity statement.
Json ToJson(const PlanarPoseReport& report);

}  // namespace rivermetry
