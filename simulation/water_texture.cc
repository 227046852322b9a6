#include "simulation/water_texture.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include <opencv2/core.hpp>

#include "core/constants.h"
#include "core/error.h"
#include "simulation/random.h"

namespace rivermetry {
namespace {

constexpr double kFoamBgr[3] = {0.93, 0.95, 0.96};  // foam colour (B, G, R) at full blend, times 255
constexpr size_t kMaxCells = 20000000;               // bound on the texture grid (~0.5 GB with the tiles)

// Runs f(i) for i in [0, n) on `threads` threads (interleaved blocks of rows).
template <class F>
void ParallelRows(int n, int threads, const F& f) {
  auto work = [&](int th) {
    for (int i = th; i < n; i += threads) f(i);
  };
  std::vector<std::thread> pool;
  for (int th = 1; th < threads; ++th) pool.emplace_back(work, th);
  work(0);
  for (auto& t : pool) t.join();
}

// Standard normal quantile by bisection of erfc (only called once per field).
double NormalQuantile(double p) {
  double lo = -10, hi = 10;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// Fraction of a unit-variance pattern's standard deviation left after the pixel footprint's blur
// (Gaussian-filtered white noise of kernel scale/2 blurred again by footprint/2).
double FootprintFade(double footprint_m, double scale_m) {
  const double r = footprint_m / scale_m;
  return 1.0 / std::sqrt(1.0 + r * r);
}

uint64_t Mix(uint64_t a, uint64_t b) {
  SimRandom r(a * 0x9e3779b97f4a7c15ull ^ (b + 0x7f4a7c159e3779b9ull));
  return r.Next();
}

}  // namespace

void WaterTextureOptions::Check() const {
  RM_CHECK_OPTION(renewal_s > 0 && renewal_s <= 3600, "texture.renewal_s", renewal_s);
  RM_CHECK_OPTION(ripple_contrast >= 0 && ripple_contrast <= 0.5, "texture.ripple_contrast", ripple_contrast);
  RM_CHECK_OPTION(ripple_scale_m >= 0.005 && ripple_scale_m <= 2, "texture.ripple_scale_m", ripple_scale_m);
  RM_CHECK_OPTION(foam_coverage >= 0 && foam_coverage <= 0.8, "texture.foam_coverage", foam_coverage);
  RM_CHECK_OPTION(foam_contrast >= 0 && foam_contrast <= 1, "texture.foam_contrast", foam_contrast);
  RM_CHECK_OPTION(foam_scale_m >= 0.02 && foam_scale_m <= 10, "texture.foam_scale_m", foam_scale_m);
  RM_CHECK_OPTION(foam_edge > 0 && foam_edge <= 5, "texture.foam_edge", foam_edge);
  RM_CHECK_OPTION(standing_ripple_contrast >= 0 && standing_ripple_contrast <= 0.5, "texture.standing_ripple_contrast",
                  standing_ripple_contrast);
  RM_CHECK_OPTION(standing_ripple_scale_m >= 0.01 && standing_ripple_scale_m <= 10, "texture.standing_ripple_scale_m",
                  standing_ripple_scale_m);
  RM_CHECK_OPTION(noise_sigma_grey >= 0 && noise_sigma_grey <= 50, "texture.noise_sigma_grey", noise_sigma_grey);
  RM_CHECK_OPTION(grid_step_m >= 0.005 && grid_step_m <= 0.5, "texture.grid_step_m", grid_step_m);
  RM_CHECK_OPTION(rk4_substeps >= 1 && rk4_substeps <= 100, "texture.rk4_substeps", rk4_substeps);
}

double WaterTextureField::Tile::At(double x_m, double y_m) const {
  const double u = x_m / texel_m, v = y_m / texel_m;
  const double fu0 = std::floor(u), fv0 = std::floor(v);
  const double fu = u - fu0, fv = v - fv0;
  const int m = n - 1;
  const int i = int(int64_t(fu0) & m), j = int(int64_t(fv0) & m);
  const int i1 = (i + 1) & m, j1 = (j + 1) & m;
  const float* r0 = &data[size_t(j) * n];
  const float* r1 = &data[size_t(j1) * n];
  return (1 - fv) * ((1 - fu) * r0[i] + fu * r0[i1]) + fv * ((1 - fu) * r1[i] + fu * r1[i1]);
}

WaterTextureField::Tile WaterTextureField::MakeTile(uint64_t seed, int n, double texel_m, double correlation_m) {
  // Spectral synthesis: white noise, Gaussian low-pass in the Fourier domain (kernel sigma =
  // correlation_m / 2), periodic by construction; normalised to zero mean and unit variance.
  SimRandom rng(seed);
  cv::Mat noise(n, n, CV_32F);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) noise.at<float>(y, x) = float(rng.Normal());
  cv::Mat spec;
  cv::dft(noise, spec, cv::DFT_COMPLEX_OUTPUT);
  const double sigma = 0.5 * correlation_m;
  const double period = n * texel_m;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const double kx = (x <= n / 2 ? x : x - n) / period, ky = (y <= n / 2 ? y : y - n) / period;  // cycles/m
      const float g = float(std::exp(-2.0 * kPi * kPi * sigma * sigma * (kx * kx + ky * ky)));
      spec.at<cv::Vec2f>(y, x) *= g;
    }
  spec.at<cv::Vec2f>(0, 0) = cv::Vec2f(0, 0);
  cv::Mat field;
  cv::idft(spec, field, cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
  cv::Scalar mean, stddev;
  cv::meanStdDev(field, mean, stddev);
  Tile t;
  t.n = n;
  t.texel_m = texel_m;
  t.data.resize(size_t(n) * n);
  const double inv = 1.0 / std::max(1e-12, stddev[0]);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) t.data[size_t(y) * n + x] = float((field.at<float>(y, x) - mean[0]) * inv);
  return t;
}

WaterTextureField::WaterTextureField(const VirtualRiver& river, const WaterTextureOptions& options,
                                     double frame_interval_s, double s_min_m, double s_max_m, int threads)
    : river_(river), options_(options), dt_(frame_interval_s), threads_(std::max(1, threads)) {
  options_.Check();
  RM_CHECK_OPTION(frame_interval_s > 0, "frame_interval_s", frame_interval_s);
  RM_CHECK_OPTION(s_max_m > s_min_m, "texture grid s_max_m", s_max_m);
  h_ = options_.grid_step_m;
  // Across: the whole channel over the range; upstream margin: the distance the fastest water travels in
  // one renewal time (coarse sampling of the speed over the range).
  double n_lo_min = 0, n_hi_max = 0, umax = 0;
  for (double s = s_min_m - 1.0; s <= s_max_m + 1.0; s += 0.5) {
    double lo, hi;
    river.WaterEdges(s, &lo, &hi);
    n_lo_min = std::min(n_lo_min, lo);
    n_hi_max = std::max(n_hi_max, hi);
    for (int k = 1; k < 40; ++k) umax = std::max(umax, river.SurfaceVelocityRiver(s, lo + (hi - lo) * k / 40.0).norm());
  }
  const double margin = 1.1 * umax * options_.renewal_s + 4 * h_;
  s0_ = s_min_m - margin;
  n0_ = n_lo_min - 0.5 - 2 * h_;
  ns_ = int(std::ceil((s_max_m + 4 * h_ - s0_) / h_)) + 1;
  nn_ = int(std::ceil((n_hi_max + 0.5 + 2 * h_ - n0_) / h_)) + 1;
  const size_t cells = size_t(ns_) * nn_;
  if (cells > kMaxCells)
    ThrowInput("invalid option texture.grid_step_m = {}: the texture grid over s in [{:.1f}, {:.1f}] m would have {} "
               "cells ({:.0f} MB, limit {}); use a larger grid_step_m, a shorter renewal_s or a smaller view",
               h_, s0_, s_max_m, cells, cells * 32e-6, kMaxCells);

  // Backward one-frame map Phi_-dt per cell node: RK4 backwards in time of the true field, sampled exactly
  // at the nodes (one SurfaceVelocityRiver call each, ~10 us) and bilinear between them inside the RK4
  // stages (relative velocity error ~ h^2 u'' / 8 u: < 1e-4 beyond 0.4 m from a water edge).
  std::vector<Eigen::Vector2f> vel(cells);
  ParallelRows(ns_, threads_, [&](int i) {
    for (int j = 0; j < nn_; ++j)
      vel[size_t(i) * nn_ + j] = river_.SurfaceVelocityRiver(s0_ + i * h_, n0_ + j * h_).cast<float>();
  });
  const auto velocity = [&](const Eigen::Vector2d& p) {
    const double u = std::clamp((p.x() - s0_) / h_, 0.0, ns_ - 1.000001);
    const double v = std::clamp((p.y() - n0_) / h_, 0.0, nn_ - 1.000001);
    const int i = int(u), j = int(v);
    const double fu = u - i, fv = v - j;
    const size_t k = size_t(i) * nn_ + j;
    return Eigen::Vector2d(((1 - fu) * (1 - fv) * vel[k].cast<double>() + (1 - fu) * fv * vel[k + 1].cast<double>() +
                            fu * (1 - fv) * vel[k + nn_].cast<double>() + fu * fv * vel[k + nn_ + 1].cast<double>()));
  };
  back_.assign(cells, Eigen::Vector2f::Zero());
  const double sub = dt_ / options_.rk4_substeps;
  ParallelRows(ns_, threads_, [&](int i) {
    for (int j = 0; j < nn_; ++j) {
      const size_t c = size_t(i) * nn_ + j;
      if (vel[c].squaredNorm() == 0) continue;  // dry: parcels stay
      const Eigen::Vector2d x0(s0_ + i * h_, n0_ + j * h_);
      Eigen::Vector2d x = x0;
      const auto f = [&](const Eigen::Vector2d& p) { return Eigen::Vector2d(-velocity(p)); };
      for (int k = 0; k < options_.rk4_substeps; ++k) {
        const Eigen::Vector2d k1 = f(x), k2 = f(x + 0.5 * sub * k1), k3 = f(x + 0.5 * sub * k2), k4 = f(x + sub * k3);
        x += sub / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
      }
      back_[c] = (x - x0).cast<float>();
    }
  });
  for (auto& d : d_) d.assign(cells, Eigen::Vector2f::Zero());
  scratch_.assign(cells, Eigen::Vector2f::Zero());

  const double ripple_texel = options_.ripple_scale_m / 4.0, foam_texel = options_.foam_scale_m / 4.0;
  ripple_ = MakeTile(Mix(options_.seed, 0x51ull), 1024, ripple_texel, options_.ripple_scale_m);
  foam_ = MakeTile(Mix(options_.seed, 0xf0a3ull), 512, foam_texel, options_.foam_scale_m);
  foam_threshold_ = NormalQuantile(1.0 - options_.foam_coverage);
  generation_[0] = 0;
  generation_[1] = -1;  // slot 1 is half-way through its life at t = 0
  Reborn(0, 0);
  Reborn(1, -1);
}

void WaterTextureField::Reborn(int slot, int64_t generation) {
  generation_[slot] = generation;
  std::fill(d_[slot].begin(), d_[slot].end(), Eigen::Vector2f::Zero());
  SimRandom r(Mix(Mix(options_.seed, uint64_t(slot) + 0x100), uint64_t(generation + (int64_t(1) << 40))));
  const double rp = ripple_.n * ripple_.texel_m, fp = foam_.n * foam_.texel_m;
  ripple_offset_[slot] = Eigen::Vector2d(r.Uniform(0, rp), r.Uniform(0, rp));
  foam_offset_[slot] = Eigen::Vector2d(r.Uniform(0, fp), r.Uniform(0, fp));
}

Eigen::Vector2d WaterTextureField::Displacement(int slot, double u, double v) const {
  u = std::clamp(u, 0.0, ns_ - 1.000001);
  v = std::clamp(v, 0.0, nn_ - 1.000001);
  const int i = int(u), j = int(v);
  const double fu = u - i, fv = v - j;
  const size_t k = size_t(i) * nn_ + j;
  const auto& g = d_[slot];
  const Eigen::Vector2f r = float((1 - fu) * (1 - fv)) * g[k] + float((1 - fu) * fv) * g[k + 1] +
                            float(fu * (1 - fv)) * g[k + nn_] + float(fu * fv) * g[k + nn_ + 1];
  return r.cast<double>();
}

void WaterTextureField::Advance() {
  ++frame_;
  for (int slot = 0; slot < 2; ++slot) {
    // X0_new(x) = X0_old(x + B(x)) with X0 = x + D:  D_new(x) = B(x) + D_old(x + B(x)).
    ParallelRows(ns_, threads_, [&](int i) {
      for (int j = 0; j < nn_; ++j) {
        const size_t k = size_t(i) * nn_ + j;
        const Eigen::Vector2f& b = back_[k];
        if (b.x() == 0 && b.y() == 0) {
          scratch_[k] = d_[slot][k];
          continue;
        }
        scratch_[k] = b + Displacement(slot, i + b.x() / h_, j + b.y() / h_).cast<float>();
      }
    });
    d_[slot].swap(scratch_);
  }
  for (int slot = 0; slot < 2; ++slot) {
    const int64_t g = int64_t(std::floor(time_s() / options_.renewal_s - 0.5 * slot));
    if (g != generation_[slot]) Reborn(slot, g);
  }
}

double WaterTextureField::Weight(int slot) const {
  const double age = time_s() - (double(generation_[slot]) + 0.5 * slot) * options_.renewal_s;
  return std::sin(kPi * std::clamp(age / options_.renewal_s, 0.0, 1.0));
}

int64_t WaterTextureField::Generation(int slot) const { return generation_[slot]; }

Eigen::Vector2d WaterTextureField::BirthPosition(int slot, double easting, double northing) const {
  const Eigen::Vector2d sn = river_.ToRiver(easting, northing);
  return sn + Displacement(slot, (sn.x() - s0_) / h_, (sn.y() - n0_) / h_);
}

WaterTextureSample WaterTextureField::At(double easting, double northing, int only_slot) const {
  const Eigen::Vector2d sn = river_.ToRiver(easting, northing);
  const double u = (sn.x() - s0_) / h_, v = (sn.y() - n0_) / h_;
  WaterTextureSample out;
  for (int slot = 0; slot < 2; ++slot) {
    if (only_slot >= 0 && slot != only_slot) continue;
    const double w = only_slot >= 0 ? 1.0 : Weight(slot);
    if (w <= 0) continue;
    const Eigen::Vector2d x0 = sn + Displacement(slot, u, v);
    out.ripple += w * ripple_.At(x0.x() + ripple_offset_[slot].x(), x0.y() + ripple_offset_[slot].y());
    out.foam += w * foam_.At(x0.x() + foam_offset_[slot].x(), x0.y() + foam_offset_[slot].y());
  }
  // Standing ripples: fixed in space, crests across the flow (3x longer across than along).
  const double k = options_.ripple_scale_m / options_.standing_ripple_scale_m;
  out.standing = ripple_.At(sn.x() * k + 1.234, sn.y() * k / 3.0 + 2.345);
  return out;
}

void WaterTextureField::Shade(const WaterTextureSample& smp, double footprint_m, double bgr[3]) const {
  const WaterTextureOptions& o = options_;
  const double gain = 1.0 + o.ripple_contrast * FootprintFade(footprint_m, o.ripple_scale_m) * smp.ripple +
                      o.standing_ripple_contrast * FootprintFade(footprint_m, o.standing_ripple_scale_m) * smp.standing;
  const double e = std::clamp((smp.foam - foam_threshold_) / o.foam_edge, -1.0, 1.0);
  const double m = 0.5 + 0.75 * e - 0.25 * e * e * e;  // smoothstep over [-edge, +edge]
  const double a = o.foam_contrast * m * FootprintFade(footprint_m, o.foam_scale_m);
  for (int c = 0; c < 3; ++c) bgr[c] = (1 - a) * bgr[c] * gain + a * 255.0 * kFoamBgr[c];
}

size_t WaterTextureField::MemoryBytes() const {
  const size_t cells = size_t(ns_) * nn_;
  return cells * sizeof(Eigen::Vector2f) * 4 + (ripple_.data.size() + foam_.data.size()) * sizeof(float);
}

}  // namespace rivermetry
