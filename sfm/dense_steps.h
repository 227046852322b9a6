// The steps of DenseReconstruct (dense.h), one function each so that each can be tested on its own.
// Internal to rivermetry_sfm: callers use DenseReconstruct; tests/sfm uses these.
//
//   MakeViews + AddSparsePoints + SparseDepthStatistics (views, sparse depths, GSD)
//   -> SelectPairs (partners per image, same-direction partner) -> LoadPairImages
//   -> per pair (MatchPair): RectifyPairGeometry, RectifyPairImages, SparseSeeds, DisparityRangeOfSeeds,
//      MatchPlaneResidual or MatchShifted (SGBM), PairMatchCollector (TriangulateMatch, depth splats,
//      candidate sampling)
//   -> FuseCandidates (ThirdViewVotes, voxel accumulation) -> CloudFromVoxels
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/point_cloud.h"
#include "sfm/camera_network.h"
#include "sfm/colmap_model.h"
#include "sfm/dense.h"
#include "core/constants.h"

namespace rivermetry::dense_internal {

// The camera of an image scaled by s (pixel centres stay on pixel centres: (c + 0.5) s - 0.5).
Camera Scaled(const Camera& c, double s);

struct View {
  const NetworkImage* image = nullptr;
  Camera scaled;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // cam_from_world rotation
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // world
  cv::Mat colour;           // scaled, BGR
  cv::Mat grey;
  cv::Mat depth;            // CV_32F, scaled geometry, 0 = none
  std::set<uint64_t> sparse_ids;
  double median_depth = 0;
  std::vector<double> depths;
};

struct Candidate {
  float xyz[3];      // local frame
  int32_t a, b;      // view indices
  float pa[2], pb[2];
  uint8_t rgb[3];
};

// 1. One view per network image (scaled camera, rotation, centre).
std::vector<View> MakeViews(const CameraNetwork& network, double downscale);
// The sparse points each view sees (ids) and their depths in front of it; median depth per view.
void AddSparsePoints(const ColmapModel& sparse, std::vector<View>* views);

struct SparseStatistics {
  double median_gsd_m = 0;     // median over the views of median depth / fx (full resolution); NaN if none
  double network_depth_m = 0;  // median of the views' median depths
};
SparseStatistics SparseDepthStatistics(const std::vector<View>& views);

// 2. Angle between the optical axes of two views, degrees.
double AxisAngleDeg(const View& a, const View& b);

struct PairChoice {
  int shared_points = 0;
  double baseline_ratio = 0;  // baseline / median depth of the image that chose the pair
};
// For every image, its pairs_per_image best partners (score shared * min(1, ratio / 0.15)) with
// min_shared_points shared sparse points and a baseline ratio in [min, max]; plus its best same-direction
// partner when none of those looks the same way. Keys: (lower, higher) view index; the first image to choose
// a pair sets its PairChoice.
std::map<std::pair<int, int>, PairChoice> SelectPairs(const std::vector<View>& views, const DenseOptions& options);

// 3. Reads the images of the views in `used` (InputError when unreadable or of the wrong size), scaled.
void LoadPairImages(const std::set<int>& used, const std::string& images_dir, double downscale,
                    std::vector<View>* views);

// 4. Stereo rectification of views (a, b) with the scaled cameras (cv::stereoRectify, zero disparity).
struct PairGeometry {
  cv::Size size;
  cv::Mat R1, R2, P1, P2;     // OpenCV's rectification of A and B
  double f = 0, pcx = 0, pcy = 0;  // rectified focal length and principal point (both images)
  bool vertical = false;     // baseline along the rectified y axis: matched transposed
  bool standard = false;     // A is the left (upper) image
  int il = -1, ir = -1;      // view indices of the left and right image
  Eigen::Matrix3d RL = Eigen::Matrix3d::Identity(), RR = Eigen::Matrix3d::Identity();  // rect_from_cam, left/right
  int match_width = 0;       // image size along the baseline
};
PairGeometry RectifyPairGeometry(const std::vector<View>& views, int ia, int ib);

// Rectified grey images and validity masks in the matching frame (left / right, transposed when vertical).
struct RectifiedImages {
  cv::Mat left, right, lmask, rmask;
};
RectifiedImages RectifyPairImages(const View& a, const View& b, const PairGeometry& g);

// 5. The sparse points both views see, in the matching frame: left column, row and disparity (> 0).
struct Seed {
  double x, y, d;
};
std::vector<Seed> SparseSeeds(const std::vector<View>& views, const PairGeometry& g, const ColmapModel& sparse);

// Disparity search range from the seeds (at least 3): the global range (2 / 98 % percentiles widened by
// depth_margin in depth) and, with plane_prior and >= 10 seeds, the plane d = a x + b y + c fitted to them
// (least squares, again without the seeds beyond 3 MADs) with its residual range (widened by
// max(16, 8 % of the median disparity)); use_plane when |1 - a| > 0.5 and the residual range is less than
// half the global one.
struct DisparityRange {
  double dmin = 0, dmax = 0;
  bool use_plane = false;
  double pa = 0, pb = 0, pc = 0;
  double e_lo = 0, e_hi = 0;
};
DisparityRange DisparityRangeOfSeeds(const std::vector<Seed>& seeds, const DenseOptions& options);

// 6. SGBM. A match: left pixel (xl, y) with disparity d in the matching frame; `sample_x` is the disparity
// map column it came from (candidate sampling).
using MatchSink = std::function<void(double xl, int y, double d, int sample_x)>;
enum class MatchStatus { kMatched, kRangeTooWide, kSgbmFailed };
// StereoSGBM with the options' parameters; false (logged, naming `pair_label`) when OpenCV throws.
bool RunSgbm(int min_disp, int num_disp, const cv::Mat& left, const cv::Mat& right, const DenseOptions& options,
             const std::string& pair_label, cv::Mat* disparity16);
// Right image warped by the plane, the residual searched: d = plane(x, y) + e' (1 - a).
MatchStatus MatchPlaneResidual(const RectifiedImages& im, const DisparityRange& range, int match_width,
                               const DenseOptions& options, const std::string& pair_label, const MatchSink& sink);
// Right image shifted by the smallest disparity, plus the mirrored pass for the band SGBM leaves empty.
MatchStatus MatchShifted(const RectifiedImages& im, const DisparityRange& range, int match_width,
                         const DenseOptions& options, const std::string& pair_label, const MatchSink& sink);

// 7. Triangulation of one match given as rectified pixels (untransposed) of the left and right image: the
// midpoint of the closest approach of the two camera rays, rejected when the rays are closer than
// acos(min_cos) in angle, meet behind a camera, or miss each other by more than max_ray_distance_px matching
// pixels at that depth; also rejected when a ray does not project into its original image.
struct TriangulatedMatch {
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();
  double depth_l = 0, depth_r = 0;    // along the optical axes
  Eigen::Vector2d pixel_l = Eigen::Vector2d::Zero(), pixel_r = Eigen::Vector2d::Zero();  // original, distorted
};
bool TriangulateMatch(const View& L, const View& Rv, const PairGeometry& g, const Eigen::Vector2d& rect_l,
                      const Eigen::Vector2d& rect_r, double min_cos, double max_ray_distance_px,
                      TriangulatedMatch* out);

// Keeps the nearer depth at a scaled pixel (0 = none).
void Splat(cv::Mat* depth, const Eigen::Vector2d& px_scaled, float z);

// Candidate sampling step (pixels) of a match at depth z: sample_step_px at the network depth, finer farther.
int CandidateStep(int sample_step_px, double network_depth_m, double depth_m);

// Collects the matches of one pair: mask check, triangulation, depth splats into both views, candidates.
struct PairMatchCollector {
  View* left = nullptr;
  View* right = nullptr;
  const PairGeometry* geometry = nullptr;
  const RectifiedImages* images = nullptr;
  const LocalFrame* frame = nullptr;
  const DenseOptions* options = nullptr;
  double min_cos = 1;
  double network_depth_m = 0;
  std::vector<Candidate>* candidates = nullptr;
  size_t matched = 0;
  void Add(double xl, int y, double d, int sample_x);
};

// Steps 4-7 for the pair (ia, ib): appends candidates, splats depths. kSkipped pairs are logged.
enum class PairOutcome { kDifferentSizes, kSkipped, kMatched };
PairOutcome MatchPair(std::vector<View>* views, int ia, int ib, const ColmapModel& sparse, const LocalFrame& frame,
                      double network_depth_m, const DenseOptions& options, DensePair* pair,
                      std::vector<Candidate>* candidates);

// 8. Third-view votes for a candidate at X (world): the views in `used` other than its pair whose depth map
// has a depth at X's projection; agreement when |z - depth| / z < consistency_rel. Returns the disagreements.
int ThirdViewVotes(const Candidate& candidate, const Eigen::Vector3d& X, const std::vector<View>& views,
                   const std::set<int>& used, const DenseOptions& options, std::vector<int>* agreeing);

int64_t VoxelKey(const float* p, double voxel_m);

struct VoxelEntry {
  double x = 0, y = 0, z = 0, r = 0, g = 0, b = 0;
  int count = 0;
  std::vector<int> views;
};
// Consistent candidates accumulated per voxel (sums, the union of views); counts the rejected ones.
std::unordered_map<int64_t, VoxelEntry> FuseCandidates(const std::vector<Candidate>& candidates,
                                                       const std::vector<View>& views, const std::set<int>& used,
                                                       const LocalFrame& frame, double voxel_m,
                                                       const DenseOptions& options, size_t* rejected);
// One point per voxel (by key) with its mean position and colour, observed in the views it projects into
// (at least 2, else dropped).
PointCloud CloudFromVoxels(std::unordered_map<int64_t, VoxelEntry>* voxels, const std::vector<View>& views,
                           const LocalFrame& frame);

}  // namespace rivermetry::dense_internal
