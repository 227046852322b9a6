// Co-registration of a moving camera's frames (hovering UAV) to a reference frame, on stable ground.
//
// Points are taken outside the water mask (the mask is dilated first, so features on the water's edge are
// excluded too). By default (`lk`) Shi-Tomasi corners of the reference, spread over the stable ground, are
// followed into each frame by pyramidal Lucas-Kanade from the reference itself (forward-backward checked);
// alternatively features are described (ORB, SIFT, AKAZE, or Harris corners with ORB descriptors) and
// matched with Lowe's ratio test and optionally a back-and-forth (cross) check. A RANSAC homography is
// fitted. The homography is estimated between UNDISTORTED pixel coordinates (keypoints are undistorted with
// the camera model first), so `ref_from_frame` maps an undistorted pixel of the frame to the undistorted
// pixel of the reference frame: lens distortion is handled once, in the same place as for the tracks.
//
// Every estimate is checked (PITFALLS: findHomography returns finite matrices with 5 "inliers" for random
// matches): enough good matches, enough inliers and inlier ratio, a well-conditioned matrix in normalised
// coordinates, and an image outline that stays convex with a plausible area change. A failed frame is
// reported with its reason and not used.
//
// Accuracy on stable templates (as in the paper): patches around strong corners on stable ground in the
// reference frame are searched by NCC in each registered frame around the position predicted by the
// homography; the residual offsets (px) measure the co-registration error.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/options.h"

namespace rivermetry {

struct CoregistrationOptions {
  // lk: Shi-Tomasi corners of the reference spread over the stable ground, followed into every frame by
  // pyramidal Lucas-Kanade from the reference itself (started at the previous frame's homography, checked
  // forward-backward): sub-pixel, no drift, and several times faster than descriptors on 1080p frames.
  // orb, sift, akaze, harris (Harris corners + ORB descriptors): descriptor matching to the reference.
  std::string detector = "lk";
  int max_keypoints = 500;          // per frame (lk: corners in the reference)
  double lk_max_fb_error_px = 0.5;  // lk: forward-backward disagreement above this drops a point (0: no check)
  double ratio_test = 0.8;          // Lowe's ratio: best / second best descriptor distance must be below
  bool back_and_forth = false;      // keep only matches that are also best in the reverse direction
  bool frame_to_frame = false;      // descriptors: chain frame-to-frame homographies instead of the reference
  int min_good_matches = 30;        // after the ratio test
  int min_inliers = 20;             // RANSAC inliers
  double min_inlier_ratio = 0.25;   // inliers / good matches
  double ransac_threshold_px = 2.0; // RANSAC reprojection threshold
  double max_condition = 1e4;       // condition number of the homography in normalised coordinates
  double max_area_change = 0.5;     // the mapped frame outline's area may change by at most this fraction
  int mask_dilate_px = 15;          // water mask dilation before excluding it
  int num_check_templates = 40;     // stable templates for the accuracy measure (0: off)
  int check_template_px = 21;       // their size
  int check_search_px = 10;         // search margin around the predicted position
  int check_every_n_frames = 5;     // measure the stable-template accuracy on every N-th registered frame
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (velocimetry/options.cc).
void DescribeOptions(OptionGroup g, CoregistrationOptions& o);

struct CoregistrationFrame {
  int64_t frame_index = 0;
  bool ok = false;
  std::string failure;              // why it failed ("" when ok)
  int keypoints = 0, good_matches = 0, inliers = 0;
  double inlier_ratio = 0, condition = 0;
  double template_error_px = -1;    // mean residual offset on the stable templates (-1: not measured)
  int templates_used = 0;
  Eigen::Matrix3d ref_from_frame = Eigen::Matrix3d::Identity();  // undistorted px -> undistorted px
};

struct CoregistrationSummary {
  int frames = 0, registered = 0, failed = 0;
  double template_error_mean_px = 0, template_error_std_px = 0, template_error_max_px = 0;
  int keypoints_reference = 0;
};

class Coregistration {
 public:
  // `water_mask` (CV_8U, non-zero = water, reference frame) may be empty: then the whole frame is used.
  Coregistration(const CoregistrationOptions& options, const Camera& camera, const cv::Mat& reference_gray,
                 const cv::Mat& water_mask);
  ~Coregistration();
  // Registers a frame to the reference (the first call with the reference frame itself gives identity).
  CoregistrationFrame Register(int64_t frame_index, const cv::Mat& gray);
  CoregistrationSummary Summary() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Applies a homography to an undistorted pixel.
Eigen::Vector2d ApplyHomography(const Eigen::Matrix3d& h, const Eigen::Vector2d& p);

}  // namespace rivermetry
