// Texture-only water for the virtual river's videos: foam patches and ripples carried EXACTLY by the true
// surface velocity field, deformed by its shear, and renewed over a configurable time, plus a standing
// ripple pattern that does not move with the flow (a distractor, like standing waves over bed features).
//
// Kinematics. The moving texture is made of two "phases". A phase is a random pattern P (noise tiles at a
// random offset, new at every renewal) painted on the fluid parcels: its value at x and time t is
// P(X0(x, t)), where X0 is the position at the phase's birth of the parcel that is at x at time t. X0 is
// kept on a river-frame grid (cells of `grid_step_m`) as a displacement D = X0 - x and updated every frame
// semi-Lagrangian with the steady field:  X0_new(x) = X0_old(Phi_-dt(x)),  Phi_-dt = RK4 backwards over
// one frame interval of VirtualRiver::SurfaceVelocityRiver (sampled exactly at the cell nodes, bilinear
// between them inside the RK4 stages), computed once per cell; bilinear lookup of X0 between cells. So the pattern of frame k+1 is exactly the pattern of frame k transported by the
// true flow (up to the bilinear interpolation of a smooth map), with its deformation: no `x - u(x) t`
// bias in velocity gradients.
//
// Renewal. Phase slot k (0 or 1) is reborn (new pattern, D = 0) at t = (g + k/2) T, T = `renewal_s`, and
// weighted by w_k = sin(pi age_k / T): w_0^2 + w_1^2 = 1 at all times, so the cross-fade keeps the
// variance of the texture constant, and no parcel keeps the same pattern longer than T. The normalised
// correlation of the texture followed along the flow is w_k(t) w_k(t + lag) summed over the slots that
// did not renew in between: about cos(pi lag / T) for lag << T, exactly 0 for lag >= T.
//
// Appearance. Ripples: Gaussian-filtered white noise (correlation length `ripple_scale_m`), unit variance,
// a multiplicative intensity modulation of `ripple_contrast` (standard deviation). Foam: lower-frequency
// noise (`foam_scale_m`) thresholded at the quantile that gives `foam_coverage`, with soft edges, blended
// towards white by `foam_contrast`. Both fade where a pixel's footprint on the water gets comparable to
// their scale (prefiltering, so distant water is not aliased). Noise tiles are made by spectral synthesis
// (OpenCV DFT) and are periodic; every draw is deterministic from the seed.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "simulation/scene.h"

namespace rivermetry {

struct WaterTextureOptions {
  double renewal_s = 1.0;              // life of one texture phase: the pattern is fully renewed after this
  double ripple_contrast = 0.08;       // standard deviation of the moving ripples' intensity modulation (0..0.5)
  double ripple_scale_m = 0.04;        // correlation length of the ripples (m)
  double foam_coverage = 0.12;         // fraction of the water covered by foam patches (0..0.8)
  double foam_contrast = 0.35;         // blend of a full foam patch towards white (0..1)
  double foam_scale_m = 0.25;          // correlation length of the foam field (m; patch size ~ 2x this)
  double foam_edge = 0.35;             // soft edge half-width in standard deviations of the foam field
  double standing_ripple_contrast = 0.02;  // standing (non-moving) ripples, standard deviation (0..0.5)
  double standing_ripple_scale_m = 0.12;   // their scale along the flow (3x longer across: crests across the flow)
  double noise_sigma_grey = 2.0;       // sensor noise, grey levels (0..50), every pixel of every frame
  double grid_step_m = 0.025;          // cell size of the advected texture-coordinate maps (m)
  int rk4_substeps = 1;                // RK4 steps per frame interval for the backward map Phi_-dt
  uint64_t seed = 1;                   // texture draws (patterns, offsets, sensor noise)
  void Check() const;                  // throws InputError naming the field (prefix "texture.")
};

// Moving texture at one point: unit-variance ripple and foam fields (cross-faded phases) and the
// standing ripple field (unit variance, fixed in space).
struct WaterTextureSample {
  double ripple = 0;
  double foam = 0;
  double standing = 0;
};

// Advected texture over the river-frame rectangle s in [s_min_m, s_max_m] (extended upstream by the
// distance the fastest water travels in one renewal time, so that every parcel seen downstream of s_min_m
// was inside the grid since its phase's birth) and n across the whole channel. Time starts at 0 (frame 0).
class WaterTextureField {
 public:
  WaterTextureField(const VirtualRiver& river, const WaterTextureOptions& options, double frame_interval_s,
                    double s_min_m, double s_max_m, int threads);
  // Advances by one frame interval: every phase map transported by the flow, phases past their life reborn.
  void Advance();
  int frame() const { return frame_; }
  double time_s() const { return frame_ * dt_; }
  // The texture fields at world point (E, N) at the current time. With `slot` 0 or 1: that phase's own
  // pattern alone, unweighted (for tests of the kinematics of one phase; `standing` is the same).
  WaterTextureSample At(double easting, double northing, int slot = -1) const;
  // Parcel position at its phase's birth (river frame s, n) of the parcel now at (E, N), for phase slot
  // 0 or 1 (for tests of the kinematics), and the slot's current weight and generation (renewal count).
  Eigen::Vector2d BirthPosition(int slot, double easting, double northing) const;
  double Weight(int slot) const;
  int64_t Generation(int slot) const;
  // Memory held by the grids and tiles (bytes), and the grid's extent.
  size_t MemoryBytes() const;
  double s_min_m() const { return s0_; }
  double s_max_m() const { return s0_ + (ns_ - 1) * h_; }
  int cells() const { return ns_ * nn_; }

  // Applies the texture to a water pixel of colour `bgr` (0..255, modified in place) whose footprint on
  // the water is `footprint_m` (for the prefiltering fade): ripples, standing ripples and foam as above.
  void Shade(const WaterTextureSample& sample, double footprint_m, double bgr[3]) const;

 private:
  struct Tile {
    int n = 0;                 // texels per side (power of two)
    double texel_m = 0;
    std::vector<float> data;   // unit variance, periodic
    double At(double x_m, double y_m) const;
  };
  static Tile MakeTile(uint64_t seed, int n, double texel_m, double correlation_m);
  Eigen::Vector2d Displacement(int slot, double u, double v) const;  // bilinear D at grid coordinates
  void Reborn(int slot, int64_t generation);

  const VirtualRiver& river_;
  WaterTextureOptions options_;
  double dt_;
  int threads_;
  double s0_ = 0, n0_ = 0, h_ = 0;
  int ns_ = 0, nn_ = 0;
  std::vector<Eigen::Vector2f> back_;     // Phi_-dt(x) - x per cell (river frame)
  std::vector<Eigen::Vector2f> d_[2];     // X0 - x per cell, per slot
  std::vector<Eigen::Vector2f> scratch_;
  Tile ripple_, foam_;
  int frame_ = 0;
  int64_t generation_[2] = {0, 0};
  Eigen::Vector2d ripple_offset_[2], foam_offset_[2];
  double foam_threshold_ = 0;
};

}  // namespace rivermetry
