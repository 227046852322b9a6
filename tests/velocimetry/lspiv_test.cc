// LSPIV and orthorectification with exact answers: window correlation against known sub-pixel shifts, the
// ortho grid against a camera's exact projection, and the whole chain on a synthetic textured water surface
// advected by a known shear flow, seen obliquely through a distorting lens (frames rendered from the exact
// world point of every pixel, so the truth is exact).
#include <cmath>
#include <filesystem>
#include <cstdlib>
#include <iostream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/stats.h"
#include "tests/test_util.h"
#include "tests/velocimetry/synthetic.h"
#include "velocimetry/lspiv.h"
#include "velocimetry/lspiv_stage.h"
#include "velocimetry/ortho.h"

namespace rivermetry {
namespace {

// Bilinear sample of a periodic CV_32F texture at texel coordinates.
double SamplePeriodic(const cv::Mat& t, double u, double v) {
  u -= std::floor(u / t.cols) * t.cols;
  v -= std::floor(v / t.rows) * t.rows;
  const int i = int(u), j = int(v);
  const int i1 = (i + 1) % t.cols, j1 = (j + 1) % t.rows;
  const double fu = u - i, fv = v - j;
  return (1 - fv) * ((1 - fu) * t.at<float>(j, i) + fu * t.at<float>(j, i1)) +
         fv * ((1 - fu) * t.at<float>(j1, i) + fu * t.at<float>(j1, i1));
}

cv::Mat FloatTexture(int n, uint32_t seed, double blur) {
  cv::Mat t;
  testing::Texture(n, n, seed, blur).convertTo(t, CV_32F);
  return t;
}

// Sub-pixel accuracy of one window's correlation over 60 windows of a random texture (features ~4 texels): the
// mean error (bias, e.g. peak locking) and the RMS error (one window's noise) per shift.
TEST(LspivCorrelation, RecoversKnownSubpixelShifts) {
  const cv::Mat tex = FloatTexture(512, 7, 1.5);
  for (const Eigen::Vector2d& shift : {Eigen::Vector2d(2.0, 0.0), Eigen::Vector2d(2.3, -1.6), Eigen::Vector2d(-4.75, 0.4),
                                      Eigen::Vector2d(0.5, 5.5), Eigen::Vector2d(-7.2, -6.9)}) {
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    double sum2 = 0, min_ratio = 1e9;
    const int n = 60;
    for (int k = 0; k < n; ++k) {
      const double ox = 20 + (k % 10) * 45, oy = 20 + (k / 10) * 70;
      cv::Mat a(32, 32, CV_32F), b(48, 48, CV_32F);  // window and its search area (margin 8)
      for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 32; ++x) a.at<float>(y, x) = float(SamplePeriodic(tex, x + ox + 8, y + oy + 8));
      for (int y = 0; y < 48; ++y)
        for (int x = 0; x < 48; ++x) b.at<float>(y, x) = float(SamplePeriodic(tex, x + ox - shift.x(), y + oy - shift.y()));
      double ratio = 0, corr = 0;
      const Eigen::Vector2d d = CorrelateWindows(a, b, &ratio, &corr);
      ASSERT_TRUE(d.allFinite());
      sum += d - shift;
      sum2 += (d - shift).squaredNorm();
      min_ratio = std::min(min_ratio, ratio);
      EXPECT_GT(corr, 0.5);
    }
    const Eigen::Vector2d bias = sum / n;
    const double rms = std::sqrt(sum2 / n);
    std::cout << "shift " << shift.transpose() << ": bias " << bias.transpose() << " px, rms " << rms
              << " px, min peak ratio " << min_ratio << "\n";
    EXPECT_LT(bias.norm(), 0.03);
    EXPECT_LT(rms, 0.12);
    EXPECT_GT(min_ratio, 1.3);
  }
  // A window without texture is an error, not a zero displacement.
  cv::Mat flat_a(32, 32, CV_32F, cv::Scalar(100)), flat_b(48, 48, CV_32F, cv::Scalar(100));
  EXPECT_THROW(CorrelateWindows(flat_a, flat_b, nullptr, nullptr), ProcessingError);
}

// An oblique camera over a water plane.
struct Oblique {
  Camera camera;
  Rigid3d pose;
  double level = 10.0;
  Oblique() {
    camera.width = 960;
    camera.height = 540;
    camera.fx = camera.fy = 800;
    camera.cx = 479.5;
    camera.cy = 269.5;
    camera.k1 = -0.05;
    pose = testing::LookAt(Eigen::Vector3d(0, -6, level + 5), Eigen::Vector3d(0, 3, level));
  }
  // The world point on the water of a pixel.
  Eigen::Vector2d WaterPoint(double x, double y) const {
    const Ray r = PixelRayInWorld(camera, pose, {x, y});
    const double t = (level - r.origin.z()) / r.direction.z();
    return r.At(t).head<2>();
  }
};

TEST(Ortho, GridCellsProjectToTheirPixels) {
  const Oblique s;
  const cv::Mat mask(s.camera.height, s.camera.width, CV_8U, cv::Scalar(255));
  const Orthorectifier o(s.camera, s.pose, s.level, mask, OrthoOptions{});
  const OrthoGrid& g = o.grid();
  // Default cell = the median footprint of the water pixels: between the near and far footprints.
  EXPECT_DOUBLE_EQ(g.cell_size_m, o.report().footprint_median_m);
  EXPECT_GT(g.cell_size_m, o.report().footprint_p10_m);
  EXPECT_LT(g.cell_size_m, o.report().footprint_p90_m);
  // A frame whose pixel value encodes x (and another y) rectifies to the cells' exact projections.
  cv::Mat fx(s.camera.height, s.camera.width, CV_32F), fy(s.camera.height, s.camera.width, CV_32F);
  for (int y = 0; y < fx.rows; ++y)
    for (int x = 0; x < fx.cols; ++x) fx.at<float>(y, x) = float(x), fy.at<float>(y, x) = float(y);
  cv::Mat ox, oy;
  o.Rectify(fx, &ox);
  o.Rectify(fy, &oy);
  int checked = 0;
  for (int r = 5; r < g.rows; r += 37)
    for (int c = 5; c < g.cols; c += 41) {
      if (!o.valid().at<uint8_t>(r, c)) continue;
      const Eigen::Vector2d xy = g.CellCenter(c, r);
      Eigen::Vector2d px;
      ASSERT_TRUE(o.WorldToPixel(xy, &px));
      // The inverse way: the pixel's ray meets the water at the cell centre.
      EXPECT_NEAR((s.WaterPoint(px.x(), px.y()) - xy).norm(), 0.0, 1e-6);
      EXPECT_NEAR(ox.at<float>(r, c), px.x(), 0.02);
      EXPECT_NEAR(oy.at<float>(r, c), px.y(), 0.02);
      ++checked;
    }
  EXPECT_GT(checked, 50);
  // Co-registration with the identity homography is the same map.
  cv::Mat ox2;
  o.RectifyRegistered(fx, Eigen::Matrix3d::Identity(), &ox2);
  EXPECT_LT(cv::norm(ox, ox2, cv::NORM_INF), 0.02);
}

TEST(Ortho, GridAboveTheMemoryGuardSaysWhatToChange) {
  const Oblique s;
  const cv::Mat mask(s.camera.height, s.camera.width, CV_8U, cv::Scalar(255));
  OrthoOptions oo;
  oo.cell_size_m = 0.001;
  oo.max_cells = 1'000'000;
  try {
    Orthorectifier o(s.camera, s.pose, s.level, mask, oo);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ortho.cell_size_m to at least"), std::string::npos) << e.what();
  }
}

// The whole chain: a textured water surface moving with u(y) = u0 + shear * (y - y0), v = 0 (exact: the
// texture advected along x keeps its x-invariant field), frames written as a PNG folder at 25 fps.
class LspivSynthetic : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(testing::TempDir("lspiv_synthetic"));
    const Oblique s;
    const cv::Mat tex = FloatTexture(1024, 11, 2.0);  // texel 1 cm, blurred 2 texels: features of ~5 cm
    for (int k = 0; k < kFrames; ++k) {
      const double t = k / 25.0;
      cv::Mat f(s.camera.height, s.camera.width, CV_8U);
      for (int y = 0; y < f.rows; ++y)
        for (int x = 0; x < f.cols; ++x) {
          const Eigen::Vector2d p = s.WaterPoint(x, y);
          const double u = Velocity(p).x();
          f.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(SamplePeriodic(tex, (p.x() - u * t) * 100, p.y() * 100));
        }
      cv::imwrite(fmt::format("{}/frame_{:04d}.png", *dir_, k), f);
    }
  }
  static void TearDownTestSuite() { delete dir_; }
  static Eigen::Vector2d Velocity(const Eigen::Vector2d& xy) { return {0.6 + 0.08 * (xy.y() - 3.0), 0.0}; }
  static PtvInputs Inputs() {
    const Oblique s;
    PtvInputs in;
    in.camera = s.camera;
    in.cam_from_world = s.pose;
    in.water_plane_in_world = Plane::Horizontal(s.level);
    in.search_mask = cv::Mat(s.camera.height, s.camera.width, CV_8U, cv::Scalar(255));
    return in;
  }
  static LspivOptions Options() {
    LspivOptions o;
    o.frames.path = *dir_;
    o.frames.folder_frame_rate_hz = 25;
    o.ortho.cell_size_m = 0.02;
    o.ortho.bounds = {-3, 1, 3, 6};
    return o;
  }
  struct Errors {
    int n = 0;
    double median = 0, p90 = 0, max_cross_m_s = 0;
  };
  static Errors Evaluate(const LspivResult& r) {
    Errors e;
    std::vector<double> rel;
    for (const LspivVector& v : r.vectors) {
      if (v.status != "kept") continue;
      const Eigen::Vector2d truth = Velocity(v.position_in_world.head<2>());
      rel.push_back((v.velocity_m_s - truth).norm() / truth.norm());
      e.max_cross_m_s = std::max(e.max_cross_m_s, std::abs(v.velocity_m_s.y()));
    }
    e.n = int(rel.size());
    if (e.n) e.median = Quantile(rel, 0.5), e.p90 = Quantile(rel, 0.9);
    return e;
  }
  static constexpr int kFrames = 40;
  static std::string* dir_;
};
std::string* LspivSynthetic::dir_ = nullptr;

TEST_F(LspivSynthetic, EnsembleRecoversTheShearFlow) {
  const LspivResult r = RunLspiv(Inputs(), Options());
  const Errors e = Evaluate(r);
  std::cout << "ensemble: " << e.n << " of " << r.report.windows << " windows kept, step " << r.report.frame_step
            << ", median error " << e.median * 100 << " %, p90 " << e.p90 * 100 << " %, max cross-flow "
            << e.max_cross_m_s << " m/s\n";
  EXPECT_GT(e.n, 0.8 * (r.grid_cols * r.grid_rows));
  EXPECT_LT(e.median, 0.01);
  EXPECT_LT(e.p90, 0.02);
  EXPECT_NEAR(r.report.main_direction_deg, 90.0, 1.0);  // east
  EXPECT_NEAR(r.report.pair_interval_s, r.report.frame_step / 25.0, 1e-9);
}

TEST_F(LspivSynthetic, PerPairVectorsAgreeWithTheEnsemble) {
  LspivOptions o = Options();
  o.mode = "pairs";
  const LspivResult r = RunLspiv(Inputs(), o);
  const Errors e = Evaluate(r);
  std::cout << "pairs: " << e.n << " kept, median error " << e.median * 100 << " %, p90 " << e.p90 * 100 << " %\n";
  EXPECT_GT(e.n, 0.8 * (r.grid_cols * r.grid_rows));
  EXPECT_LT(e.median, 0.01);
  EXPECT_LT(e.p90, 0.02);
}

// Frames with their own pose (a moving camera's path: each frame remapped whole, then its water spans kept) give
// the fixed camera's vectors when every pose is the reference one (background off on both: a moving camera has
// none).
TEST_F(LspivSynthetic, PerFramePosesGiveTheFixedCamerasVectors) {
  LspivOptions o = Options();
  o.background = "off";
  const LspivResult fixed = RunLspiv(Inputs(), o);
  PtvInputs posed = Inputs();
  for (int k = 0; k < kFrames; ++k) posed.cam_from_world_per_frame[k] = posed.cam_from_world;
  const LspivResult moving = RunLspiv(posed, o);
  EXPECT_FALSE(fixed.report.background_removed);
  EXPECT_FALSE(moving.report.background_removed);
  EXPECT_EQ(moving.report.frames_used, kFrames);
  ASSERT_EQ(fixed.vectors.size(), moving.vectors.size());
  int both = 0;
  double worst = 0;
  for (size_t i = 0; i < fixed.vectors.size(); ++i)
    if (fixed.vectors[i].status == "kept" && moving.vectors[i].status == "kept") {
      ++both;
      worst = std::max(worst, (fixed.vectors[i].displacement_px - moving.vectors[i].displacement_px).norm());
    }
  std::cout << "per-frame poses: " << moving.report.vectors_kept << " kept (fixed: " << fixed.report.vectors_kept
            << "), " << both << " in both, largest displacement difference " << worst << " cells\n";
  EXPECT_GT(both, 0.95 * fixed.report.vectors_kept);
  EXPECT_LT(worst, 0.05);
}

TEST_F(LspivSynthetic, StageWritesTheVelocimetryContract) {
  const std::string out = testing::TempDir("lspiv_stage_out");
  const Oblique s;
  PtvStageInputs in;
  in.video = *dir_;
  // Camera and pose as files, the way a user gives them.
  const std::string in_dir = testing::TempDir("lspiv_stage_in");
  const std::string cam = in_dir + "/camera.yaml";
  WriteOpenCvCameraYaml(s.camera, cam);
  const std::string pose = in_dir + "/pose.json";
  WriteJsonFile(pose, {{"qvec_wxyz", {s.pose.rotation.w(), s.pose.rotation.x(), s.pose.rotation.y(), s.pose.rotation.z()}},
                       {"tvec", {s.pose.translation.x(), s.pose.translation.y(), s.pose.translation.z()}}});
  const std::string poly = in_dir + "/water.csv";
  WriteFileAtomic(poly, "X,Y\n-3,1\n3,1\n3,6\n-3,6\n");
  in.camera_file = cam;
  in.pose_json = pose;
  in.water_polygon_csv = poly;
  in.water_level_m = s.level;
  LspivStageOptions o;
  o.lspiv.frames.folder_frame_rate_hz = 25;
  o.lspiv.ortho.cell_size_m = 0.02;
  const LspivStageResult r = RunLspivStage(in, o, out);
  EXPECT_GT(r.report.vectors_kept, 50);
  for (const char* f : {"velocities.csv", "velocity_grid.tif", "vectors.geojson", "ortho_first.tif", "ortho_first.png",
                        "vectors_frame.png", "summary.json", "options.json"})
    EXPECT_TRUE(std::filesystem::exists(out + "/" + f)) << f;
  const CsvTable t = CsvTable::Read(out + "/velocities.csv");
  for (const char* c : {"X", "Y", "vx_m_s", "vy_m_s", "status"}) EXPECT_GE(t.Find(c), 0) << c;
  const Json opts = LoadJsonFile(out + "/options.json");
  EXPECT_EQ(opts.at("window_px").get<int>(), 32);
  EXPECT_EQ(opts.at("frames").at("folder_frame_rate_hz").get<double>(), 25.0);
  // The rasters as GDAL's own gdalinfo reads them (gdal-bin, scripts/install_deps.sh), not our reader: the bands
  // with their names, the grid, and the ortho's second band as alpha (QGIS shows the non-water cells transparent).
  if (std::system("gdalinfo --version > /dev/null 2>&1") != 0) {
    std::cout << "gdalinfo not installed (apt-get install gdal-bin): the GeoTIFFs are not checked by GDAL\n";
    return;
  }
  auto info = [&](const std::string& tif) {
    const std::string json = out + "/" + tif + ".gdalinfo.json";
    EXPECT_EQ(std::system(("gdalinfo -json " + out + "/" + tif + " > " + json).c_str()), 0) << tif;
    return LoadJsonFile(json);
  };
  const Json grid = info("velocity_grid.tif");
  ASSERT_EQ(grid.at("bands").size(), 4u);
  const char* names[] = {"vx_m_s", "vy_m_s", "speed_m_s", "peak_ratio"};
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(grid["bands"][k].value("description", ""), names[k]);
    EXPECT_EQ(grid["bands"][k].value("type", ""), "Float32");
    EXPECT_EQ(grid["bands"][k].value("noDataValue", 0.0), -9999.0);
  }
  EXPECT_NEAR(grid.at("geoTransform")[1].get<double>(), 16 * 0.02, 1e-9);  // a vector every 16 cells of 2 cm
  const Json ortho = info("ortho_first.tif");
  ASSERT_EQ(ortho.at("bands").size(), 2u);
  EXPECT_EQ(ortho["bands"][0].value("colorInterpretation", ""), "Gray");
  EXPECT_EQ(ortho["bands"][1].value("colorInterpretation", ""), "Alpha");
  EXPECT_NEAR(ortho.at("geoTransform")[1].get<double>(), 0.02, 1e-12);  // the cell size asked for
}

TEST_F(LspivSynthetic, BadInputsAreNamed) {
  LspivOptions o = Options();
  o.window_px = 400;
  EXPECT_THROW(RunLspiv(Inputs(), o), InputError);
  o = Options();
  o.mode = "average";
  EXPECT_THROW(o.Check(), InputError);
  // A frozen image (no moving texture): a processing error, not a field of zeros.
  const std::string frozen = testing::TempDir("lspiv_frozen");
  const cv::Mat f0 = cv::imread(*dir_ + "/frame_0000.png", cv::IMREAD_GRAYSCALE);
  for (int k = 0; k < 10; ++k) {
    cv::Mat f = f0.clone();
    f(cv::Rect(0, 0, 240, 240)) += cv::Scalar(k);  // not a duplicate frame (a corner brightens), but nothing moves
    cv::imwrite(fmt::format("{}/frame_{:04d}.png", frozen, k), f);
  }
  o = Options();
  o.frames.path = frozen;
  EXPECT_THROW(RunLspiv(Inputs(), o), ProcessingError);
}

}  // namespace
}  // namespace rivermetry
