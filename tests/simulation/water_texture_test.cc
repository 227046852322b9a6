#include "simulation/water_texture.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace rivermetry {
namespace {

constexpr double kDt = 0.04;  // 25 fps

// Exact parcel trajectory: fine RK4 of the true surface velocity (world E, N), independent of the grid.
Eigen::Vector2d Trajectory(const VirtualRiver& river, Eigen::Vector2d x, double duration_s) {
  const int steps = std::max(1, int(std::ceil(duration_s / 0.01)));
  const double h = duration_s / steps;
  const auto f = [&](const Eigen::Vector2d& p) { return river.SurfaceVelocity(p.x(), p.y()); };
  for (int i = 0; i < steps; ++i) {
    const Eigen::Vector2d k1 = f(x), k2 = f(x + 0.5 * h * k1), k3 = f(x + 0.5 * h * k2), k4 = f(x + h * k3);
    x += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return x;
}

// Points across the section at station s: relative positions xi between the water edges.
Eigen::Vector2d PointAt(const VirtualRiver& river, double s, double xi) {
  double lo, hi;
  river.WaterEdges(s, &lo, &hi);
  return river.FromRiver(s, lo + xi * (hi - lo));
}

// Ripple field sampled on a river-aligned world grid (cols along the flow, rows across) centred at c.
cv::Mat SamplePatch(const VirtualRiver& river, const WaterTextureField& f, const Eigen::Vector2d& c, int size,
                    double step_m) {
  cv::Mat m(size, size, CV_64F);
  const Eigen::Vector2d es = river.FlowDirection(), en = river.AcrossDirection();
  for (int r = 0; r < size; ++r)
    for (int q = 0; q < size; ++q) {
      const Eigen::Vector2d p = c + (q - 0.5 * (size - 1)) * step_m * es + (r - 0.5 * (size - 1)) * step_m * en;
      m.at<double>(r, q) = f.At(p.x(), p.y()).ripple;
    }
  return m;
}

double Correlation(const std::vector<double>& a, const std::vector<double>& b) {
  double ma = 0, mb = 0;
  for (size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i];
  ma /= a.size(), mb /= b.size();
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb), saa += (a[i] - ma) * (a[i] - ma), sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

class WaterTexture : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { river_ = new VirtualRiver(SceneOptions{}); }
  static void TearDownTestSuite() { delete river_; }
  static VirtualRiver* river_;
};
VirtualRiver* WaterTexture::river_ = nullptr;

// The texture-coordinate maps follow the exact trajectories: the birth position looked up at the parcel's
// true position is the same at every frame of the phase's life.
TEST_F(WaterTexture, BirthPositionIsConstantAlongTrueTrajectories) {
  WaterTextureOptions o;
  o.renewal_s = 1.5;  // slot 0 lives from 0 to 1.5 s: its whole life spans the test (frames 5 to 30)
  WaterTextureField f(*river_, o, kDt, 18.0, 23.0, 2);
  for (int k = 0; k < 5; ++k) f.Advance();
  const int lag = 25;  // 1 s
  std::vector<Eigen::Vector2d> x0, b0;
  for (double xi : {0.04, 0.1, 0.2, 0.5, 0.8, 0.9, 0.96}) {
    x0.push_back(PointAt(*river_, 19.0, xi));
    b0.push_back(f.BirthPosition(0, x0.back().x(), x0.back().y()));
  }
  for (int k = 0; k < lag; ++k) f.Advance();
  double worst = 0;
  for (size_t i = 0; i < x0.size(); ++i) {
    const Eigen::Vector2d x1 = Trajectory(*river_, x0[i], lag * kDt);
    const double moved = (x1 - x0[i]).norm();
    const double err = (f.BirthPosition(0, x1.x(), x1.y()) - b0[i]).norm();
    ASSERT_GT(moved, 0.05) << i;
    EXPECT_LT(err, 1e-3 * moved) << "point " << i << " moved " << moved << " m, birth position off by " << err;
    worst = std::max(worst, err / moved);
  }
  std::printf("birth position along true trajectories over 1 s: worst relative error %.2e\n", worst);
}

// Small patches of the texture field (world-grid samples) move at the integrated true velocity: the
// displacement of a patch between frames k and k+n, measured by affine Lucas-Kanade (Gauss-Newton on the
// sampled ripple field, Gaussian window of 2 cm, 2 mm samples), agrees with the exact trajectory of its centre
// within 1 % (also near the banks where the shear is strongest).
Eigen::Vector2d MeasureShift(const WaterTextureField& f0_copy_at_k, const WaterTextureField& f1,
                             const Eigen::Vector2d& x0, Eigen::Vector2d guess, int slot) {
  // Affine Lucas-Kanade: frame k+n at x0 + d + A p matches frame k at x0 + p (d, A: 6 parameters), so the
  // shear inside the window does not bias the centre's displacement d.
  std::vector<Eigen::Vector2d> offsets;
  std::vector<double> weights, v0;
  for (int r = -20; r <= 20; ++r)
    for (int q = -20; q <= 20; ++q) {
      const Eigen::Vector2d p(0.002 * q, 0.002 * r);
      offsets.push_back(p);
      weights.push_back(std::exp(-p.squaredNorm() / (2 * 0.02 * 0.02)));
      v0.push_back(f0_copy_at_k.At(x0.x() + p.x(), x0.y() + p.y(), slot).ripple);
    }
  Eigen::Matrix<double, 6, 1> theta;  // d (2), A row-major (4)
  theta << guess.x(), guess.y(), 1, 0, 0, 1;
  const double e = 5e-4;
  for (int it = 0; it < 12; ++it) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
    for (size_t i = 0; i < offsets.size(); ++i) {
      const Eigen::Vector2d& p = offsets[i];
      const Eigen::Vector2d y = x0 + theta.head<2>() +
                                Eigen::Vector2d(theta[2] * p.x() + theta[3] * p.y(), theta[4] * p.x() + theta[5] * p.y());
      const double v = f1.At(y.x(), y.y(), slot).ripple;
      const Eigen::Vector2d g((f1.At(y.x() + e, y.y(), slot).ripple - f1.At(y.x() - e, y.y(), slot).ripple) / (2 * e),
                              (f1.At(y.x(), y.y() + e, slot).ripple - f1.At(y.x(), y.y() - e, slot).ripple) / (2 * e));
      Eigen::Matrix<double, 6, 1> J;
      J << g.x(), g.y(), g.x() * p.x(), g.x() * p.y(), g.y() * p.x(), g.y() * p.y();
      H += weights[i] * J * J.transpose();
      rhs -= weights[i] * J * (v - v0[i]);
    }
    const Eigen::Matrix<double, 6, 1> step = H.ldlt().solve(rhs);
    theta += step;
    if (step.head<2>().norm() < 1e-7) break;
  }
  return theta.head<2>();
}

TEST_F(WaterTexture, PatchesMoveAtTheIntegratedTrueVelocity) {
  // The pattern of one phase (slot 1, mid-life at t = 0, renewed at 1.5 s) is measured: the rendered
  // texture is the weighted sum of the two phases' patterns, so its kinematics are theirs, and the
  // cross-fade (tested separately below) does not add pattern noise to the fit.
  WaterTextureOptions o;
  o.renewal_s = 3.0;
  WaterTextureField f(*river_, o, kDt, 17.0, 22.0, 2);
  const WaterTextureField start = f;  // frame 0
  const int lag = 12;                 // 0.48 s
  for (int k = 0; k < lag; ++k) f.Advance();
  double worst = 0;
  int i = 0;
  for (double xi : {0.06, 0.12, 0.3, 0.5, 0.7, 0.88, 0.94}) {
    const Eigen::Vector2d x0 = PointAt(*river_, 19.0, xi);
    const Eigen::Vector2d truth = Trajectory(*river_, x0, lag * kDt) - x0;
    // Start the search from a 10 % wrong guess: the fit must find the motion, not keep the guess.
    const Eigen::Vector2d measured = MeasureShift(start, f, x0, 0.9 * truth, 1);
    ASSERT_EQ(start.Generation(1), f.Generation(1));
    const double rel = (measured - truth).norm() / truth.norm();
    worst = std::max(worst, rel);
    std::printf("xi %.2f: true displacement %.4f m, measured %.4f m, error %.4f %%\n", xi, truth.norm(),
                measured.norm(), 100 * rel);
    EXPECT_LT(rel, 0.001) << "point " << i++;  // measured 0.007 % worst (brief: 1 %)
    EXPECT_GT(truth.norm(), 0.03);
  }
  std::printf("patch displacement over 0.48 s: worst relative error %.4f %%\n", 100 * worst);
}

// Lagrangian correlation of the texture (points followed along their exact trajectories): high at lags
// much shorter than the renewal time, near zero at the renewal time. A frozen or merely advected pattern
// would keep a correlation near 1 at every lag.
TEST_F(WaterTexture, DecorrelatesOverTheRenewalTime) {
  WaterTextureOptions o;
  o.renewal_s = 0.8;
  WaterTextureField f(*river_, o, kDt, 17.0, 23.0, 2);
  std::vector<Eigen::Vector2d> pts, q_short, q_long;
  const int short_lag = 2, long_lag = 20;  // 0.08 s = 0.1 T and 0.8 s = T
  for (double s = 18.0; s <= 21.0; s += 0.15)
    for (double xi = 0.1; xi <= 0.9; xi += 0.05) {
      pts.push_back(PointAt(*river_, s, xi));
      q_short.push_back(Trajectory(*river_, pts.back(), short_lag * kDt));
      q_long.push_back(Trajectory(*river_, pts.back(), long_lag * kDt));
    }
  const std::vector<int> starts = {0, 3, 6, 9, 12, 15, 18};  // over the whole phase cycle (T/2 = 10 frames)
  std::vector<std::vector<double>> v0(starts.size()), foam0(starts.size()), vs(starts.size()), vl(starts.size()),
      foaml(starts.size());
  for (int frame = 0; frame <= starts.back() + long_lag; ++frame) {
    for (size_t k = 0; k < starts.size(); ++k) {
      for (size_t i = 0; i < pts.size(); ++i) {
        if (frame == starts[k]) {
          const WaterTextureSample smp = f.At(pts[i].x(), pts[i].y());
          v0[k].push_back(smp.ripple);
          foam0[k].push_back(smp.foam);
        } else if (frame == starts[k] + short_lag) {
          vs[k].push_back(f.At(q_short[i].x(), q_short[i].y()).ripple);
        } else if (frame == starts[k] + long_lag) {
          const WaterTextureSample smp = f.At(q_long[i].x(), q_long[i].y());
          vl[k].push_back(smp.ripple);
          foaml[k].push_back(smp.foam);
        }
      }
    }
    f.Advance();
  }
  double min_short = 1, max_long = 0, max_foam = 0;
  for (size_t k = 0; k < starts.size(); ++k) {
    min_short = std::min(min_short, Correlation(v0[k], vs[k]));
    max_long = std::max(max_long, std::abs(Correlation(v0[k], vl[k])));
    max_foam = std::max(max_foam, std::abs(Correlation(foam0[k], foaml[k])));
  }
  std::printf("Lagrangian correlation (%zu points, %zu start times): lag 0.1 T min %.3f, lag T max |r| %.3f "
              "(foam field %.3f)\n", pts.size(), starts.size(), min_short, max_long, max_foam);
  EXPECT_GT(min_short, 0.8);
  EXPECT_LT(max_long, 0.2);
  EXPECT_LT(max_foam, 0.2);
}

// In the shear zone near a bank the texture is deformed, not translated: following each point exactly
// keeps the pattern (correlation near 1), one rigid translation of the patch by its centre's
// displacement does not.
TEST_F(WaterTexture, DeformsWithTheShear) {
  WaterTextureOptions o;
  o.renewal_s = 12.0;  // slot 1 at mid-life at t = 0, weight 0.92 at 1.5 s: the cross-fade alone leaves a
                       // correlation of ~0.92 (the decorrelation is tested above)
  WaterTextureField f(*river_, o, kDt, 17.0, 22.0, 2);
  const int lag = 37;  // 1.5 s
  struct Case {
    double xi;
    std::vector<Eigen::Vector2d> pts;
    std::vector<double> v0;
  };
  std::vector<Case> cases = {{0.1, {}, {}}, {0.5, {}, {}}};
  for (Case& c : cases) {
    const Eigen::Vector2d centre = PointAt(*river_, 19.0, c.xi);
    for (int r = -10; r <= 10; ++r)
      for (int q = -10; q <= 10; ++q) {
        const Eigen::Vector2d p = centre + 0.02 * (q * river_->FlowDirection() + r * river_->AcrossDirection());
        c.pts.push_back(p);
        c.v0.push_back(f.At(p.x(), p.y()).ripple);
      }
  }
  for (int k = 0; k < lag; ++k) f.Advance();
  double ncc_lagrangian[2], ncc_rigid[2];
  for (size_t ci = 0; ci < cases.size(); ++ci) {
    const Case& c = cases[ci];
    const Eigen::Vector2d centre = c.pts[c.pts.size() / 2];
    const Eigen::Vector2d shift = Trajectory(*river_, centre, lag * kDt) - centre;
    std::vector<double> lag_v, rigid_v;
    for (const auto& p : c.pts) {
      const Eigen::Vector2d q = Trajectory(*river_, p, lag * kDt), t = p + shift;
      lag_v.push_back(f.At(q.x(), q.y()).ripple);
      rigid_v.push_back(f.At(t.x(), t.y()).ripple);
    }
    ncc_lagrangian[ci] = Correlation(c.v0, lag_v);
    ncc_rigid[ci] = Correlation(c.v0, rigid_v);
    std::printf("40 cm patch at xi %.1f after 1.5 s: correlation following the parcels %.3f, rigid translation %.3f\n",
                c.xi, ncc_lagrangian[ci], ncc_rigid[ci]);
  }
  EXPECT_GT(ncc_lagrangian[0], 0.85);
  EXPECT_LT(ncc_rigid[0], 0.5);                      // near the bank: strongly sheared
  EXPECT_GT(ncc_lagrangian[1], 0.85);
  EXPECT_GT(ncc_rigid[1], ncc_rigid[0] + 0.2);       // mid-channel: much less deformation
}

TEST(WaterTextureOptions, BadValuesAreInputErrorsNamingTheField) {
  const auto message = [](WaterTextureOptions o) -> std::string {
    try {
      o.Check();
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  WaterTextureOptions o;
  o.renewal_s = 0;
  EXPECT_NE(message(o).find("texture.renewal_s"), std::string::npos) << message(o);
  o = {};
  o.renewal_s = -1;
  EXPECT_NE(message(o).find("texture.renewal_s"), std::string::npos);
  o = {};
  o.ripple_contrast = 0.9;
  EXPECT_NE(message(o).find("texture.ripple_contrast"), std::string::npos);
  o = {};
  o.foam_contrast = 1.5;
  EXPECT_NE(message(o).find("texture.foam_contrast"), std::string::npos);
  o = {};
  o.foam_coverage = -0.1;
  EXPECT_NE(message(o).find("texture.foam_coverage"), std::string::npos);
  o = {};
  o.noise_sigma_grey = std::nan("");
  EXPECT_NE(message(o).find("texture.noise_sigma_grey"), std::string::npos);
  o = {};
  EXPECT_EQ(message(o), "");
  // A grid too large for memory is refused before allocating, naming the field to change.
  const VirtualRiver river{SceneOptions{}};
  o.grid_step_m = 0.005;
  try {
    WaterTextureField f(river, o, kDt, -50.0, 90.0, 1);
    ADD_FAILURE() << "no error for a huge grid";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("texture.grid_step_m"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace rivermetry
