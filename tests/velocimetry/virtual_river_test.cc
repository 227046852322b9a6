// PTV on the virtual river's rendered H.264 videos (simulation/): fixed oblique bank camera with pose by
// resection, hovering UAV with jitter and co-registration. Truth: the analytic surface velocity field at
// each track's position, the true camera poses.
#include <iostream>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "core/csv.h"
#include "core/error.h"
#include "core/stats.h"
#include "simulation/render.h"
#include "simulation/scene.h"
#include "simulation/survey.h"
#include "simulation/video.h"
#include "tests/test_util.h"
#include "testing/virtual_river_mesh.h"
#include "tests/velocimetry/speed_errors.h"
#include "velocimetry/lspiv.h"
#include "velocimetry/ptv.h"
#include "velocimetry/ptv_io.h"
#include "velocimetry/resection.h"
#include "velocimetry/search_mask.h"

namespace rivermetry {
namespace {

class VirtualRiverPtv : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    river_ = new VirtualRiver(SceneOptions{});
    const Appearance appearance(*river_, AppearanceOptions{});
    const SurveyOptions so = SurveyPreset("small");
    VideoOptions vo = so.video;
    dir_ = new std::string(testing::TempDir("ptv_virtual_river"));
    report_ = new VideoReport(RenderVideos(*river_, appearance, DefaultVideoViews(*river_, so), vo, *dir_));
  }
  static void TearDownTestSuite() {
    delete river_;
    delete report_;
    delete dir_;
  }
  static TriangleMesh BedMesh() { return testing::VirtualRiverBedMesh(*river_); }
  using Errors = testing::SpeedErrors;
  // `used` (optional) receives the pose, mask and water plane the run used.
  static Errors RunFixedView(const VideoReport& videos, const std::string& dir, const std::string& label,
                             PtvInputs* used = nullptr);
  static Errors Evaluate(const PtvResult& r) {
    return testing::RelativeSpeedErrors(
        r, [](const Eigen::Vector2d& xy) { return river_->SurfaceVelocity(xy.x(), xy.y()); });
  }
  static const VideoViewTruth& View(const std::string& name) {
    for (const auto& v : report_->views)
      if (v.name == name) return v;
    throw std::runtime_error("no view " + name);
  }
  static VirtualRiver* river_;
  static VideoReport* report_;
  static std::string* dir_;
};
VirtualRiver* VirtualRiverPtv::river_ = nullptr;
VideoReport* VirtualRiverPtv::report_ = nullptr;
std::string* VirtualRiverPtv::dir_ = nullptr;

// The fixed bank camera of `videos` (rendered into `dir`): pose by resection from the GCP pixels (0.3 px
// noise) when the view's GCPs allow it, search mask from the bed mesh, PTV with the default options.
VirtualRiverPtv::Errors VirtualRiverPtv::RunFixedView(const VideoReport& videos, const std::string& dir,
                                                     const std::string& label, PtvInputs* used) {
  const VideoViewTruth* view = nullptr;
  for (const auto& v : videos.views)
    if (v.name == "fixed") view = &v;
  if (view == nullptr) throw std::runtime_error("no fixed view");
  std::vector<GcpPixel> gcps;
  std::map<std::string, Eigen::Vector3d> world;
  for (const auto& g : river_->Gcps()) world[g.id] = g.point_in_world;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.3);
  for (const auto& o : ReadImageObservations(dir + "/video_fixed_gcp_observations.csv"))
    gcps.push_back({o.id, world.at(o.id), o.pixel + Eigen::Vector2d(noise(rng), noise(rng))});
  PtvInputs in;
  in.camera = view->camera;
  in.cam_from_world = view->cam_from_world.front();
  // Resection when the view's GCPs allow it; the gates must refuse a view with too few or (nearly)
  // collinear GCPs (the fixed view sees its GCPs along one bank).
  try {
    const ResectionReport rr = ResectCamera(view->camera, gcps);
    const double pose_error_m = (rr.center_in_world - CameraCenterInWorld(view->cam_from_world.front())).norm();
    std::cout << label << " resection: " << gcps.size() << " GCPs, RMS " << rr.rms_px << " px, centre error "
              << pose_error_m * 100 << " cm (reported std " << rr.center_std_m.transpose() * 100 << " cm)\n";
    EXPECT_LT(pose_error_m, 0.05);
    in.cam_from_world = rr.cam_from_world;
  } catch (const InputError& e) {
    std::cout << label << ": resection refused (" << e.what() << "); using the true pose\n";
  }
  in.water_plane_in_world = river_->WaterPlane();
  SearchMaskOptions mo;
  mo.water_level_m = river_->WaterLevel();
  mo.erode_px = 3;
  SearchMaskReport mr;
  in.search_mask = MaskFromMesh(view->camera, in.cam_from_world, BedMesh(), mo, &mr);
  EXPECT_GT(mr.mask_fraction, 0.05);
  PtvOptions o;
  o.frames.path = dir + "/" + view->video_file;
  const PtvResult r = RunPtv(in, o);
  const Errors e = Evaluate(r);
  std::cout << label << " PTV: " << view->camera.width << "x" << view->camera.height << ", "
            << r.report.frames.frames_delivered << " frames, " << r.report.tracks_total << " tracks, " << e.n
            << " kept; median relative speed error " << e.median * 100 << " %, p90 " << e.p90 * 100 << " %\n";
  WritePtvOutputs(testing::TempDir(label + "_out"), o.ToJson(), r, "EPSG:32633", Json::object());
  if (used) *used = in;
  return e;
}

TEST_F(VirtualRiverPtv, FixedObliqueViewWithResection) {
  const Errors e = RunFixedView(*report_, *dir_, "fixed_small");
  EXPECT_GT(e.n, 30);
  EXPECT_LT(e.median, 0.02);
  // Measured 8.4-9.8 % on the small 640x360 preset (1 px ~ 5-10 cm on the far side of this oblique view);
  // asserted at the level reached so that a regression fails. The p90 <= 6 % is asserted at the
  // resolution of a real bank camera in the next test.
  EXPECT_LT(e.p90, 0.11);
}

// The same fixed view rendered as a real bank camera records it: 1920x1080 at 25 fps (the `reach` preset's
// video camera and particles), 4 s. The targets: median <= 2 %, p90 <= 6 %.
TEST_F(VirtualRiverPtv, FixedObliqueViewFullHd) {
  const SurveyOptions so = SurveyPreset("reach");
  VideoOptions vo = so.video;
  vo.duration_s = 4.0;
  const std::string dir = testing::TempDir("ptv_virtual_river_full_hd");
  const Appearance appearance(*river_, AppearanceOptions{});
  std::vector<VideoViewOptions> views = DefaultVideoViews(*river_, so);
  views.resize(1);  // the fixed view only
  ASSERT_EQ(views.front().name, "fixed");
  const VideoReport videos = RenderVideos(*river_, appearance, views, vo, dir);
  PtvInputs in;
  const Errors e = RunFixedView(videos, dir, "fixed_full_hd", &in);
  EXPECT_GT(e.n, 300);
  EXPECT_LT(e.median, 0.02);
  EXPECT_LT(e.p90, 0.06);

  // LSPIV on the same particle video, same pose and mask (issue 22: on the particle videos LSPIV is compared
  // with PTV): with the defaults, then with the intensity threshold meant for particle videos.
  struct LspivFigures {
    size_t kept = 0, windows = 0;
    double median = 1, p90 = 1, signed_median = 1, predictor = 0;
  };
  auto lspiv = [&](double threshold) {
    LspivOptions lo;
    lo.frames.path = dir + "/video_fixed.mp4";
    lo.intensity_threshold = threshold;
    const LspivResult lr = RunLspiv(in, lo);
    std::vector<double> err, signed_err;
    for (const LspivVector& v : lr.vectors) {
      if (v.status != "kept") continue;
      const Eigen::Vector2d t = river_->SurfaceVelocity(v.position_in_world.x(), v.position_in_world.y());
      if (t.norm() < 1e-6) continue;
      err.push_back(std::abs(v.velocity_m_s.norm() - t.norm()) / t.norm());
      signed_err.push_back((v.velocity_m_s.norm() - t.norm()) / t.norm());
    }
    std::map<std::string, int> statuses;
    for (const LspivVector& v : lr.vectors) ++statuses[v.status];
    std::string st;
    for (const auto& [k, n] : statuses) st += fmt::format(" {}={}", k, n);
    LspivFigures f;
    f.kept = err.size();
    f.windows = size_t(lr.report.windows_water);
    f.predictor = lr.report.predictor_median_px;
    if (!err.empty()) f.median = Quantile(err, 0.5), f.p90 = Quantile(err, 0.9), f.signed_median = Quantile(signed_err, 0.5);
    std::cout << "fixed_full_hd LSPIV on the particle video, intensity_threshold " << threshold << ": predictor "
              << f.predictor << " cells per frame, frame step " << lr.report.frame_step << "; " << f.kept << " of "
              << f.windows << " water windows kept; median relative speed error " << f.median * 100 << " % (signed "
              << f.signed_median * 100 << " %), p90 " << f.p90 * 100 << " % (PTV: " << e.median * 100 << " % / "
              << e.p90 * 100 << " %); status" << st << "\n";
    return f;
  };
  // Measured with the defaults: PTV 1,371 tracks, 0.96 % / 4.8 %; LSPIV keeps 65 of the 7,044 water windows
  // (median 3.5 %, p90 20 %). Its step-1 predictor finds 0.10 cells per frame instead of ~2.7: the water between
  // the sparse particles is nearly flat (temporal std 1.2 grey), and the low-amplitude residue left after the
  // background (the encoder's, and what the median does not remove), alike in consecutive frames, outweighs the
  // particles and correlates at zero displacement. Isolated: the same frames lossless gave 0.44 cells and 637
  // windows; zeroing the residue below 6 grey gives 2.7 cells (H.264 and lossless alike).
  const LspivFigures plain = lspiv(0);
  EXPECT_GT(plain.kept, 30u);
  EXPECT_LT(plain.predictor, 0.5);
  // With intensity_threshold 6 (docs/velocimetry.md: for particle videos): measured predictor 2.72, 1,946 kept,
  // median 5.6 %, p90 38 %. PTV stays the method for particles.
  const LspivFigures thr = lspiv(6);
  EXPECT_GT(thr.predictor, 2.0);
  EXPECT_GT(thr.kept, 1000u);
  EXPECT_LT(thr.median, 0.08);
}

TEST_F(VirtualRiverPtv, HoveringUavWithCoregistration) {
  const VideoViewTruth& view = View("uav");
  PtvInputs in;
  in.camera = view.camera;
  in.cam_from_world = view.cam_from_world.front();
  in.water_plane_in_world = river_->WaterPlane();
  SearchMaskOptions mo;
  mo.water_level_m = river_->WaterLevel();
  mo.erode_px = 3;
  in.search_mask = MaskFromMesh(view.camera, in.cam_from_world, BedMesh(), mo);
  PtvOptions o;
  o.frames.path = *dir_ + "/" + view.video_file;
  o.coregister = true;
  const PtvResult r = RunPtv(in, o);
  const Errors e = Evaluate(r);
  const auto& c = r.report.coregistration;
  std::cout << "uav PTV: " << c.registered << "/" << c.frames << " frames registered, stable-template error "
            << c.template_error_mean_px << " +- " << c.template_error_std_px << " px (max " << c.template_error_max_px
            << "); " << e.n << " tracks kept; median relative speed error " << e.median * 100 << " %, p90 "
            << e.p90 * 100 << " %\n";
  EXPECT_EQ(c.failed, 0);
  EXPECT_LT(c.template_error_mean_px, 0.5);
  EXPECT_GT(e.n, 15);
  // The target: median <= 3 %. Measured 1.0 % with the default Lucas-Kanade co-registration (template
  // error 0.08 px), as good as the true per-frame poses (1.05 %). ORB descriptor matching gave ~36 % here: its
  // keypoints crowd on the few high-contrast GCP targets, which leaves the homography unconstrained over the
  // water (the stable-template check, placed on the same corners, did not see it: 0.31 px).
  EXPECT_LT(e.median, 0.03);
  EXPECT_LT(c.template_error_mean_px, 0.2);
  // Without co-registration the jitter corrupts the speeds: the test can fail.
  PtvOptions raw = o;
  raw.coregister = false;
  const Errors e_raw = Evaluate(RunPtv(in, raw));
  std::cout << "uav PTV without co-registration: median relative speed error " << e_raw.median * 100 << " %\n";
  // With the true per-frame poses instead of co-registration.
  PtvInputs posed = in;
  for (size_t k = 0; k < view.cam_from_world.size(); ++k) posed.cam_from_world_per_frame[int64_t(k)] = view.cam_from_world[k];
  const Errors e_pose = Evaluate(RunPtv(posed, raw));
  std::cout << "uav PTV with true per-frame poses: median relative speed error " << e_pose.median * 100 << " %\n";
  EXPECT_LT(e_pose.median, 0.03);  // measured 1.05 %
  EXPECT_GT(e_raw.median, 10 * e.median);  // co-registration matters: measured 89 % without it
}

}  // namespace
}  // namespace rivermetry
