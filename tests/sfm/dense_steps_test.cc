// The steps of DenseReconstruct, each on a hand-made input with a known answer.
#include "sfm/dense_steps.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "tests/test_util.h"

namespace rivermetry::dense_internal {
namespace {

// 201 x 151 pinhole camera, f = 100 px, principal point at the centre pixel (100, 75).
Camera Pinhole() { return Camera{201, 151, 100, 100, 100, 75}; }  // width, height, fx, fy, cx, cy

// Camera at `center` whose optical axis is tilted from the nadir by `tilt_deg` towards north (+y).
Rigid3d Looking(const Eigen::Vector3d& center, double tilt_deg = 0) {
  const double t = tilt_deg * kPi / 180;
  Eigen::Matrix3d R;
  R.row(0) = Eigen::Vector3d(1, 0, 0);
  R.row(2) = Eigen::Vector3d(0, std::sin(t), -std::cos(t));
  R.row(1) = Eigen::Vector3d(R.row(2)).cross(Eigen::Vector3d(R.row(0)));
  return Rigid3d::FromMatrix(R, -R * center);
}

CameraNetwork Network(const std::vector<Eigen::Vector3d>& centers) {
  CameraNetwork net;
  for (size_t i = 0; i < centers.size(); ++i) {
    NetworkImage im;
    im.image_id = int32_t(i + 1);
    im.name = "im" + std::to_string(i) + ".png";
    im.camera = Pinhole();
    im.cam_from_world = Looking(centers[i]);
    net.images.push_back(im);
  }
  return net;
}

// A view for pair selection: position, direction, the sparse ids it sees and its median depth.
View SelectionView(const Eigen::Vector3d& center, double tilt_deg, uint64_t first_id, uint64_t end_id,
                   double median_depth) {
  View v;
  v.R = Looking(center, tilt_deg).R();
  v.center = center;
  for (uint64_t id = first_id; id < end_id; ++id) v.sparse_ids.insert(id);
  v.median_depth = median_depth;
  return v;
}

TEST(DenseSteps, ScaledCameraKeepsPixelCentres) {
  Camera c = Pinhole();
  c.width = 1000;
  c.height = 800;
  c.fx = 1000;
  c.fy = 1010;
  c.cx = 499.5;
  c.cy = 399.5;
  const Camera s = Scaled(c, 0.5);
  EXPECT_EQ(s.width, 500);
  EXPECT_EQ(s.height, 400);
  EXPECT_DOUBLE_EQ(s.fx, 500);
  EXPECT_DOUBLE_EQ(s.fy, 505);
  EXPECT_DOUBLE_EQ(s.cx, 249.5);  // (499.5 + 0.5) * 0.5 - 0.5
  EXPECT_DOUBLE_EQ(s.cy, 199.5);
}

TEST(DenseSteps, SparseDepthsPerViewAndNetworkStatistics) {
  // Two nadir cameras 10 m and 20 m above the ground; three points on the ground, one above camera 0.
  const CameraNetwork net = Network({{0, 0, 10}, {1, 0, 20}});
  ColmapModel sparse;
  auto add = [&](uint64_t id, const Eigen::Vector3d& xyz, std::vector<uint32_t> images) {
    ColmapPoint3D p;
    p.point3d_id = id;
    p.xyz = xyz;
    for (uint32_t im : images) p.track.push_back({im, 0});
    sparse.points3d[id] = p;
  };
  add(1, {0, 0, 0}, {1, 2});
  add(2, {1, 1, 0}, {1, 2});
  add(3, {0, 1, 2}, {1});
  add(4, {0, 0, 30}, {1, 7});  // behind camera 0; image 7 is not in the network
  std::vector<View> views = MakeViews(net, 0.5);
  EXPECT_DOUBLE_EQ(views[0].scaled.fx, 50);
  EXPECT_DOUBLE_EQ(views[1].center.z(), 20);
  AddSparsePoints(sparse, &views);
  EXPECT_EQ(views[0].sparse_ids, (std::set<uint64_t>{1, 2, 3, 4}));
  EXPECT_EQ(views[1].sparse_ids, (std::set<uint64_t>{1, 2}));
  EXPECT_EQ(views[0].depths.size(), 3u);  // the point behind has no depth
  EXPECT_DOUBLE_EQ(views[0].median_depth, 10);  // depths 10, 10, 8
  EXPECT_DOUBLE_EQ(views[1].median_depth, 20);
  const SparseStatistics s = SparseDepthStatistics(views);
  EXPECT_DOUBLE_EQ(s.median_gsd_m, 0.15);       // median of 10 / 100 and 20 / 100 (full-resolution fx)
  EXPECT_DOUBLE_EQ(s.network_depth_m, 15);
}

TEST(DenseSteps, PartnersOnAHandMadeLayout) {
  // Three nadir photos 10 m above the ground at x = 0, 1, 2.2 m, seeing sparse points 0..99; two photos tilted
  // 45 degrees at x = 1.45 and 15.45 m (median depth 14 m): the first sees 0..134, the second 100..134.
  std::vector<View> views = {SelectionView({0, 0, 10}, 0, 0, 100, 10), SelectionView({1, 0, 10}, 0, 0, 100, 10),
                             SelectionView({2.2, 0, 10}, 0, 0, 100, 10), SelectionView({1.45, 0, 10}, 45, 0, 135, 14),
                             SelectionView({15.45, 0, 10}, 45, 100, 135, 14)};
  EXPECT_NEAR(AxisAngleDeg(views[0], views[3]), 45.0, 1e-9);
  EXPECT_NEAR(AxisAngleDeg(views[3], views[4]), 0.0, 1e-5);
  DenseOptions o;
  o.pairs_per_image = 1;
  // Scores shared * min(1, ratio / 0.15): image 0 prefers 2 (ratio 0.22: 100) to 3 (0.145: 96.7) and 1 (0.1);
  // image 1 prefers 2 (0.12: 80); image 3 prefers 0 (1.45 / 14: 69) and, none of its partners looking its
  // way, also gets its same-direction partner 4 (ratio 1.0, beyond max_baseline_ratio); image 4 has no
  // partner of its own but the same-direction one.
  const auto pairs = SelectPairs(views, o);
  std::vector<std::pair<int, int>> keys;
  for (const auto& [k, c] : pairs) keys.push_back(k);
  EXPECT_EQ(keys, (std::vector<std::pair<int, int>>{{0, 2}, {0, 3}, {1, 2}, {3, 4}}));
  EXPECT_EQ(pairs.at({0, 2}).shared_points, 100);
  EXPECT_NEAR(pairs.at({0, 2}).baseline_ratio, 0.22, 1e-12);
  EXPECT_NEAR(pairs.at({1, 2}).baseline_ratio, 0.12, 1e-12);
  EXPECT_NEAR(pairs.at({0, 3}).baseline_ratio, 1.45 / 14, 1e-12);  // chosen by image 3
  EXPECT_EQ(pairs.at({3, 4}).shared_points, 35);
  EXPECT_NEAR(pairs.at({3, 4}).baseline_ratio, 1.0, 1e-12);
  // Without the same-direction rule the tilted pair is gone.
  o.same_direction_max_baseline_ratio = 0;
  keys.clear();
  for (const auto& [k, c] : SelectPairs(views, o)) keys.push_back(k);
  EXPECT_EQ(keys, (std::vector<std::pair<int, int>>{{0, 2}, {0, 3}, {1, 2}}));
  // Two partners per image: image 0 adds 3, image 1 adds 0 (66.7 against 3's 0.045: 30).
  o = DenseOptions();
  keys.clear();
  for (const auto& [k, c] : SelectPairs(views, o)) keys.push_back(k);
  EXPECT_EQ(keys, (std::vector<std::pair<int, int>>{{0, 1}, {0, 2}, {0, 3}, {1, 2}, {2, 3}, {3, 4}}));
  // Too few shared points: nothing.
  o.min_shared_points = 200;
  EXPECT_TRUE(SelectPairs(views, o).empty());
}

TEST(DenseSteps, LoadsAndScalesThePairImages) {
  const std::string dir = testing::TempDir("dense_steps_images");
  const CameraNetwork net = Network({{0, 0, 10}, {1, 0, 10}, {2, 0, 10}});
  cv::imwrite(dir + "/im0.png", cv::Mat(151, 201, CV_8UC3, cv::Scalar(10, 20, 30)));
  cv::imwrite(dir + "/im1.png", cv::Mat(100, 201, CV_8UC3, cv::Scalar(10, 20, 30)));
  std::vector<View> views = MakeViews(net, 0.5);
  LoadPairImages({0}, dir, 0.5, &views);
  EXPECT_EQ(views[0].colour.cols, 101);  // lround(201 * 0.5)
  EXPECT_EQ(views[0].colour.rows, 76);
  EXPECT_EQ(views[0].grey.type(), CV_8U);
  EXPECT_EQ(views[0].depth.type(), CV_32F);
  EXPECT_EQ(cv::countNonZero(views[0].depth), 0);
  EXPECT_TRUE(views[1].colour.empty());  // not in a pair: not read
  EXPECT_THROW(LoadPairImages({1}, dir, 0.5, &views), InputError);  // wrong size
  EXPECT_THROW(LoadPairImages({2}, dir, 0.5, &views), InputError);  // missing
}

// Two nadir cameras 1 m apart (B to the east of A), 10 m above the ground, full resolution.
struct NadirPair {
  CameraNetwork net = Network({{0, 0, 10}, {1, 0, 10}});
  std::vector<View> views = MakeViews(net, 1.0);
  PairGeometry g = RectifyPairGeometry(views, 0, 1);
};

TEST(DenseSteps, RectificationOfAHorizontalPair) {
  const NadirPair p;
  EXPECT_FALSE(p.g.vertical);
  EXPECT_TRUE(p.g.standard);  // A (west) is the left image
  EXPECT_EQ(p.g.il, 0);
  EXPECT_EQ(p.g.ir, 1);
  EXPECT_EQ(p.g.match_width, 201);
  // Already rectified: the rectification keeps the cameras (f = 100 px, rotations identity).
  EXPECT_NEAR(p.g.f, 100, 1e-9);
  EXPECT_NEAR((p.g.RL - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
  EXPECT_NEAR((p.g.RR - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
  // The same pair the other way round: B is the right image, A stays the one that chose it.
  const PairGeometry back = RectifyPairGeometry(p.views, 1, 0);
  EXPECT_FALSE(back.standard);
  EXPECT_EQ(back.il, 0);
  EXPECT_EQ(back.ir, 1);
  // A north-south pair is matched transposed.
  const CameraNetwork ns = Network({{0, 0, 10}, {0, 1, 10}});
  const std::vector<View> vns = MakeViews(ns, 1.0);
  const PairGeometry gv = RectifyPairGeometry(vns, 0, 1);
  EXPECT_TRUE(gv.vertical);
  EXPECT_EQ(gv.match_width, 151);
}

TEST(DenseSteps, SeedDisparitiesOfKnownPointsAreFocalTimesBaselineOverDepth) {
  NadirPair p;
  ColmapModel sparse;
  const std::vector<Eigen::Vector3d> pts = {{0.5, 0, 0}, {0.2, 1, 5}, {0.7, -1, -10}, {0.5, 0, 20}};
  for (uint64_t id = 0; id < pts.size(); ++id) {
    sparse.points3d[id].xyz = pts[id];
    p.views[0].sparse_ids.insert(id);
    if (id != 1) p.views[1].sparse_ids.insert(id);  // point 1 is seen by A only
  }
  const std::vector<Seed> seeds = SparseSeeds(p.views, p.g, sparse);
  ASSERT_EQ(seeds.size(), 2u);  // point 1 not shared, point 3 above the cameras
  // Depth 10 m: 100 px * 1 m / 10 m = 10 px at column 100 + 100 * 0.5 / 10 = 105; depth 20 m: 5 px.
  EXPECT_NEAR(seeds[0].d, 10.0, 1e-9);
  EXPECT_NEAR(seeds[0].x, p.g.pcx + 5.0, 1e-9);
  EXPECT_NEAR(seeds[0].y, p.g.pcy, 1e-9);
  EXPECT_NEAR(seeds[1].d, 5.0, 1e-9);
  EXPECT_NEAR(seeds[1].x, p.g.pcx + 3.5, 1e-9);
  EXPECT_NEAR(seeds[1].y, p.g.pcy + 5.0, 1e-9);  // 1 m south of the camera line at 20 m
}

std::vector<Seed> PlaneSeeds() {
  // d = 0.1 x + 0.5 y + 20 on a 10 x 10 grid of columns and rows 0, 100, .., 900: d = 20 + 10 i + 50 j.
  std::vector<Seed> s;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) s.push_back({100.0 * i, 100.0 * j, 20 + 10.0 * i + 50.0 * j});
  return s;
}

TEST(DenseSteps, DisparityRangeFromAKnownPlane) {
  DenseOptions o;  // depth_margin 0.25
  const DisparityRange r = DisparityRangeOfSeeds(PlaneSeeds(), o);
  // 2 % and 98 % order statistics of the 100 disparities: the 2nd smallest (30) and the 98th (540).
  EXPECT_DOUBLE_EQ(r.dmin, 30 / 1.25);
  EXPECT_DOUBLE_EQ(r.dmax, 540 / 0.75);
  EXPECT_NEAR(r.pa, 0.1, 1e-12);
  EXPECT_NEAR(r.pb, 0.5, 1e-12);
  EXPECT_NEAR(r.pc, 20, 1e-9);
  // Residuals 0, margin max(16, 8 % of the median disparity 290) = 23.2.
  EXPECT_NEAR(r.e_lo, -23.2, 1e-9);
  EXPECT_NEAR(r.e_hi, 23.2, 1e-9);
  EXPECT_TRUE(r.use_plane);  // |1 - a| = 0.9 and 46.4 px < half of 696 px
  // Five mismatches 200 px off are dropped by the second fit; the plane is unchanged.
  std::vector<Seed> noisy = PlaneSeeds();
  for (int k = 0; k < 5; ++k) noisy.push_back({150.0 + 100 * k, 450, 0.1 * (150 + 100 * k) + 0.5 * 450 + 20 + 200});
  const DisparityRange rn = DisparityRangeOfSeeds(noisy, o);
  EXPECT_NEAR(rn.pa, 0.1, 1e-12);
  EXPECT_NEAR(rn.pb, 0.5, 1e-12);
  EXPECT_NEAR(rn.pc, 20, 1e-9);
  // A fronto-parallel plane (constant disparity 10): the plane does not narrow the range enough.
  std::vector<Seed> flat;
  for (int k = 0; k < 20; ++k) flat.push_back({10.0 * k, 5.0 * k, 10});
  const DisparityRange rf = DisparityRangeOfSeeds(flat, o);
  EXPECT_DOUBLE_EQ(rf.dmin, 8);
  EXPECT_NEAR(rf.dmax, 40.0 / 3.0, 1e-12);
  EXPECT_FALSE(rf.use_plane);  // residual range 32 px > half of 5.3 px
  // Without the prior, or with fewer than 10 seeds: the global range only.
  o.plane_prior = false;
  const DisparityRange off = DisparityRangeOfSeeds(PlaneSeeds(), o);
  EXPECT_FALSE(off.use_plane);
  EXPECT_EQ(off.pa, 0.0);
  EXPECT_DOUBLE_EQ(off.dmin, 24);
}

// A random texture and the same texture 12 px to the left (disparity 12 everywhere).
RectifiedImages ShiftedTexture(int shift_px) {
  cv::Mat big(151, 201 + shift_px, CV_8U);
  cv::RNG rng(5);
  rng.fill(big, cv::RNG::UNIFORM, 0, 256);
  RectifiedImages im;
  im.left = big.colRange(0, 201).clone();
  im.right = big.colRange(shift_px, 201 + shift_px).clone();  // right(x) = left(x + shift)
  im.lmask = cv::Mat(151, 201, CV_8U, cv::Scalar(255));
  im.rmask = im.lmask.clone();
  return im;
}

double ShareAt(const std::vector<double>& d, double value) {
  size_t n = 0;
  for (double x : d) n += x == value;
  return d.empty() ? 0.0 : double(n) / d.size();
}

TEST(DenseSteps, SgbmRecoversAKnownShift) {
  const RectifiedImages im = ShiftedTexture(12);
  DenseOptions o;
  DisparityRange r;
  r.dmin = 12;
  r.dmax = 12;
  std::vector<double> d;
  std::vector<int> cols;
  const MatchSink sink = [&](double xl, int, double di, int) {
    d.push_back(di);
    cols.push_back(int(xl));
  };
  ASSERT_EQ(MatchShifted(im, r, 201, o, "a-b", sink), MatchStatus::kMatched);
  EXPECT_GT(d.size(), 0.8 * 151 * 189);
  EXPECT_GT(ShareAt(d, 12.0), 0.95);
  // The mirrored pass fills the first columns the direct pass leaves empty.
  EXPECT_LT(*std::min_element(cols.begin(), cols.end()), 12 + 16);
  // The plane path: the right image warped by d = 12 leaves a zero residual.
  r.pc = 12;
  r.e_lo = -16;
  r.e_hi = 16;
  d.clear();
  ASSERT_EQ(MatchPlaneResidual(im, r, 201, o, "a-b", sink), MatchStatus::kMatched);
  EXPECT_GT(d.size(), 0.8 * 151 * 189);
  EXPECT_GT(ShareAt(d, 12.0), 0.9);  // the first 12 columns of the warped image are empty
  // A range wider than the image is refused before SGBM.
  r.dmin = 0;
  r.dmax = 700;
  EXPECT_EQ(MatchShifted(im, r, 201, o, "a-b", sink), MatchStatus::kRangeTooWide);
}

TEST(DenseSteps, TriangulationOfAKnownDisparityGivesTheKnownDepth) {
  const NadirPair p;
  const PairGeometry& g = p.g;
  const double min_cos = std::cos(1.5 * kPi / 180);
  TriangulatedMatch t;
  // 10 px disparity: depth f B / d = 10 m; 10 px right of the principal point: 1 m east of camera A.
  ASSERT_TRUE(TriangulateMatch(p.views[0], p.views[1], g, {g.pcx + 10, g.pcy}, {g.pcx, g.pcy}, min_cos, 1.0, &t));
  EXPECT_NEAR(t.depth_l, 10, 1e-9);
  EXPECT_NEAR(t.depth_r, 10, 1e-9);
  EXPECT_NEAR(t.point_in_world.x(), 1, 1e-9);
  EXPECT_NEAR(t.point_in_world.y(), 0, 1e-9);
  EXPECT_NEAR(t.point_in_world.z(), 0, 1e-9);
  EXPECT_NEAR(t.pixel_l.x(), 110, 1e-9);  // the original pixels of the two rays
  EXPECT_NEAR(t.pixel_r.x(), 100, 1e-9);
  EXPECT_NEAR(t.pixel_l.y(), 75, 1e-9);
  // 4 px: 25 m.
  ASSERT_TRUE(TriangulateMatch(p.views[0], p.views[1], g, {g.pcx + 4, g.pcy}, {g.pcx, g.pcy}, min_cos, 1.0, &t));
  EXPECT_NEAR(t.depth_l, 25, 1e-9);
  // 1 px: 100 m, rays 0.57 degrees apart (below 1.5); a negative disparity meets behind the cameras.
  EXPECT_FALSE(TriangulateMatch(p.views[0], p.views[1], g, {g.pcx + 1, g.pcy}, {g.pcx, g.pcy}, min_cos, 1.0, &t));
  EXPECT_FALSE(TriangulateMatch(p.views[0], p.views[1], g, {g.pcx, g.pcy}, {g.pcx + 10, g.pcy}, min_cos, 1.0, &t));
  // Rows 3 px apart: the rays miss each other by 0.3 m, more than 1 px (0.1 m) at 10 m; allowed at 5 px.
  EXPECT_FALSE(TriangulateMatch(p.views[0], p.views[1], g, {g.pcx + 10, g.pcy}, {g.pcx, g.pcy + 3}, min_cos, 1.0, &t));
  EXPECT_TRUE(TriangulateMatch(p.views[0], p.views[1], g, {g.pcx + 10, g.pcy}, {g.pcx, g.pcy + 3}, min_cos, 5.0, &t));
}

TEST(DenseSteps, SplatKeepsTheNearestDepthAndCandidateSteps) {
  cv::Mat depth = cv::Mat::zeros(3, 3, CV_32F);
  Splat(&depth, {1.2, 0.6}, 5.f);
  EXPECT_EQ(depth.at<float>(1, 1), 5.f);
  Splat(&depth, {1.0, 1.0}, 7.f);
  EXPECT_EQ(depth.at<float>(1, 1), 5.f);
  Splat(&depth, {1.0, 1.0}, 3.f);
  EXPECT_EQ(depth.at<float>(1, 1), 3.f);
  Splat(&depth, {3.0, 1.0}, 1.f);  // outside
  EXPECT_EQ(cv::countNonZero(depth), 1);
  EXPECT_EQ(CandidateStep(2, 10, 10), 2);
  EXPECT_EQ(CandidateStep(2, 10, 5), 4);    // closer: sparser
  EXPECT_EQ(CandidateStep(2, 10, 20), 1);   // farther: denser
  EXPECT_EQ(CandidateStep(2, 10, 200), 1);  // never below 1
}

TEST(DenseSteps, CollectorSplatsDepthsAndSamplesCandidates) {
  NadirPair p;
  for (auto& v : p.views) {
    v.colour = cv::Mat(151, 201, CV_8UC3, cv::Scalar(30, 20, 10));  // BGR
    v.depth = cv::Mat::zeros(151, 201, CV_32F);
  }
  RectifiedImages im;
  im.lmask = cv::Mat(151, 201, CV_8U, cv::Scalar(255));
  im.rmask = im.lmask.clone();
  im.rmask.colRange(0, 50).setTo(0);
  const LocalFrame frame;  // origin 0
  DenseOptions o;
  o.downscale = 1;
  std::vector<Candidate> cands;
  PairMatchCollector c;
  c.left = &p.views[0];
  c.right = &p.views[1];
  c.geometry = &p.g;
  c.images = &im;
  c.frame = &frame;
  c.options = &o;
  c.min_cos = std::cos(1.5 * kPi / 180);
  c.network_depth_m = 10;
  c.candidates = &cands;
  const int y = 76;  // even: sampled at step 2
  c.Add(110, y, 10, 110);
  ASSERT_EQ(c.matched, 1u);
  ASSERT_EQ(cands.size(), 1u);
  EXPECT_EQ(cands[0].a, 0);
  EXPECT_EQ(cands[0].b, 1);
  EXPECT_NEAR(cands[0].xyz[2], 0.0, 1e-5);
  EXPECT_EQ(cands[0].rgb[0], 10);  // RGB from the left image's BGR
  EXPECT_EQ(cands[0].rgb[2], 30);
  EXPECT_NEAR(p.views[0].depth.at<float>(y, 110), 10.f, 1e-4);
  EXPECT_NEAR(p.views[1].depth.at<float>(y, 100), 10.f, 1e-4);
  c.Add(111, y, 10, 111);  // odd column: a match, not a candidate
  EXPECT_EQ(c.matched, 2u);
  EXPECT_EQ(cands.size(), 1u);
  c.Add(55, y, 10, 55);  // the right pixel (45) is outside the right mask
  c.Add(5, y, 10, 5);    // outside the right image
  EXPECT_EQ(c.matched, 2u);
}

// Three nadir views (x = 0, 1, 0.5 m, 10 m up); view 2 is the third view of the pair (0, 1).
struct ThirdView {
  CameraNetwork net = Network({{0, 0, 10}, {1, 0, 10}, {0.5, 0, 10}});
  std::vector<View> views = MakeViews(net, 1.0);
  ThirdView() {
    for (auto& v : views) v.depth = cv::Mat::zeros(151, 201, CV_32F);
  }
};

Candidate At(float x, float y, float z, uint8_t r = 0) {
  Candidate c{};
  c.xyz[0] = x;
  c.xyz[1] = y;
  c.xyz[2] = z;
  c.a = 0;
  c.b = 1;
  c.rgb[0] = r;
  c.rgb[1] = 20;
  c.rgb[2] = 30;
  return c;
}

TEST(DenseSteps, ThirdViewVotes) {
  ThirdView t;
  DenseOptions o;
  o.downscale = 1;
  const Candidate cd = At(0.5f, 0, 0);  // straight below view 2: pixel (100, 75), depth 10
  std::vector<int> agree;
  EXPECT_EQ(ThirdViewVotes(cd, {0.5, 0, 0}, t.views, {0, 1, 2}, o, &agree), 0);
  EXPECT_TRUE(agree.empty());  // no depth there
  t.views[2].depth.at<float>(75, 100) = 10.05f;  // 0.5 % off
  EXPECT_EQ(ThirdViewVotes(cd, {0.5, 0, 0}, t.views, {0, 1, 2}, o, &agree), 0);
  EXPECT_EQ(agree, std::vector<int>{2});
  t.views[2].depth.at<float>(75, 100) = 10.5f;  // 5 % off
  EXPECT_EQ(ThirdViewVotes(cd, {0.5, 0, 0}, t.views, {0, 1, 2}, o, &agree), 1);
  EXPECT_TRUE(agree.empty());
  EXPECT_EQ(ThirdViewVotes(cd, {0.5, 0, 0}, t.views, {0, 1}, o, &agree), 0);  // view 2 not in a pair
}

TEST(DenseSteps, FusionOnAVoxelGrid) {
  const float p[3] = {0.25f, -0.25f, 1.0f};
  EXPECT_EQ(VoxelKey(p, 0.5), (int64_t(1 << 20) << 42) | (int64_t((1 << 20) - 1) << 21) | int64_t(2 + (1 << 20)));
  ThirdView t;
  t.views[2].depth.at<float>(75, 100) = 10.05f;
  DenseOptions o;
  o.downscale = 1;
  const LocalFrame frame;
  // Two candidates in one 0.5 m voxel (the first confirmed by view 2), one in another, one contradicted by view 2.
  const std::vector<Candidate> cands = {At(0.5f, 0, 0, 10), At(0.6f, 0.1f, 0.05f, 11), At(2.2f, 0, 0, 40),
                                        At(0.5f, 0, -1, 50)};
  size_t rejected = 0;
  auto voxels = FuseCandidates(cands, t.views, {0, 1, 2}, frame, 0.5, o, &rejected);
  EXPECT_EQ(rejected, 1u);
  ASSERT_EQ(voxels.size(), 2u);
  const VoxelEntry& a = voxels.at(VoxelKey(cands[0].xyz, 0.5));
  EXPECT_EQ(a.count, 2);
  EXPECT_DOUBLE_EQ(a.x, double(0.5f) + double(0.6f));
  EXPECT_DOUBLE_EQ(a.r, 21);
  EXPECT_EQ(a.views, (std::vector<int>{2, 0, 1}));
  const VoxelEntry& b = voxels.at(VoxelKey(cands[2].xyz, 0.5));
  EXPECT_EQ(b.count, 1);
  EXPECT_EQ(b.views, (std::vector<int>{0, 1}));
  // One point per voxel, by key: the mean position, the rounded mean colour, its projections.
  VoxelEntry lonely;  // seen by one view only: dropped
  lonely.x = 5;
  lonely.count = 1;
  lonely.views = {0};
  voxels[int64_t(1) << 62] = lonely;
  const PointCloud cloud = CloudFromVoxels(&voxels, t.views, frame);
  ASSERT_EQ(cloud.size(), 2u);
  EXPECT_NEAR(cloud.xyz[0].x(), 0.55, 1e-7);
  EXPECT_NEAR(cloud.xyz[0].y(), 0.05, 1e-7);
  EXPECT_NEAR(cloud.xyz[1].x(), 2.2, 1e-7);
  EXPECT_EQ(cloud.rgb[0](0), 11);  // lround(10.5)
  EXPECT_EQ(cloud.rgb[0](1), 20);
  ASSERT_EQ(cloud.observations[0].size(), 3u);
  EXPECT_EQ(cloud.observations[0][0].image_id, 1);  // views sorted
  const Eigen::Vector3d X = cloud.xyz[0];
  EXPECT_NEAR(cloud.observations[0][0].x, 100 + 100 * X.x() / (10 - X.z()), 1e-4);
  EXPECT_NEAR(cloud.observations[0][0].y, 75 - 100 * X.y() / (10 - X.z()), 1e-4);
  EXPECT_EQ(cloud.observations[1].size(), 2u);
}

}  // namespace
}  // namespace rivermetry::dense_internal
