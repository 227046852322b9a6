#include "simulation/scene.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/constants.h"
#include "core/error.h"

namespace rivermetry {
namespace {

constexpr double kBumpDecayM = 0.7;   // distance over which the bank micro-relief fades in from the edge
// Bound on |grad bump| / bank_bump_m: 0.6 * |(0.9, 0.7)-weighted| <= 0.6 * 0.9 plus 0.4 * |(1.9, -1.3)| = 0.921
// gives 1.461; the fade-in term adds at most bump / 0.7 m = 1.43 bank_bump_m as a convex combination.
constexpr double kBumpSlopeBound = 1.47;
constexpr double kStagePanelM = 2.5;   // stage path: Gauss panels across the wet width at most this wide

// Gauss-Legendre nodes/weights on [-1, 1] (Newton on the Legendre polynomial).
struct GaussRule {
  std::vector<double> x, w;
  explicit GaussRule(int n) : x(n), w(n) {
    for (int i = 0; i < n; ++i) {
      double z = std::cos(kPi * (i + 0.75) / (n + 0.5));
      for (int it = 0; it < 100; ++it) {
        double p0 = 1.0, p1 = 0.0;
        for (int j = 1; j <= n; ++j) {
          const double p2 = p1;
          p1 = p0;
          p0 = ((2.0 * j - 1.0) * z * p1 - (j - 1.0) * p2) / j;
        }
        const double dp = n * (z * p0 - p1) / (z * z - 1.0);
        const double dz = p0 / dp;
        z -= dz;
        if (std::abs(dz) < 1e-15) {
          x[i] = z;
          w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
          break;
        }
        x[i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
      }
    }
  }
};
const GaussRule& Rule40() {
  static const GaussRule r(40);
  return r;
}
const GaussRule& Rule8() {
  static const GaussRule r(8);
  return r;
}
const GaussRule& Rule12() {
  static const GaussRule r(12);
  return r;
}

// Integral of fn over [a, b] with the 12-point rule on panels at most kStagePanelM wide, after the change
// of variable x = a + (b - a) t^2 (3 - 2 t): it clusters the nodes at both ends, where the integrand
// depth^(5/3) vanishes like distance^(5/3) (water edges) or has a kink (level-0 edges), and restores the
// rule's fast convergence there.
template <typename F>
double IntegrateStage(F&& fn, double a, double b) {
  if (!(b > a)) return 0.0;
  const GaussRule& g = Rule12();
  const int panels = std::max(1, int(std::ceil((b - a) / kStagePanelM)));
  const double h = 1.0 / panels, w = b - a;
  double sum = 0.0;
  for (int p = 0; p < panels; ++p) {
    const double lo = p * h;
    for (size_t i = 0; i < g.x.size(); ++i) {
      const double t = lo + 0.5 * h * (g.x[i] + 1.0);
      sum += g.w[i] * fn(a + w * t * t * (3.0 - 2.0 * t)) * 6.0 * t * (1.0 - t);
    }
  }
  return 0.5 * h * w * sum;
}

// Root of g on [lo, hi] where g(lo) and g(hi) have opposite signs (Illinois regula falsi), to 1e-12 m.
template <typename G>
double SolveBracketed(G&& g, double lo, double hi) {
  double glo = g(lo), ghi = g(hi);
  if (glo == 0.0) return lo;
  if (ghi == 0.0) return hi;
  int side = 0;
  for (int it = 0; it < 200 && std::abs(hi - lo) > 1e-12; ++it) {
    double m = (lo * ghi - hi * glo) / (ghi - glo);
    if (!(m > std::min(lo, hi) && m < std::max(lo, hi))) m = 0.5 * (lo + hi);
    const double gm = g(m);
    if (gm == 0.0) return m;
    if ((gm < 0) == (glo < 0)) {
      lo = m, glo = gm;
      if (side == 1) ghi *= 0.5;
      side = 1;
    } else {
      hi = m, ghi = gm;
      if (side == -1) glo *= 0.5;
      side = -1;
    }
  }
  return 0.5 * (lo + hi);
}

// Integral of fn over [a, b] with `panels` panels of the 8-point rule.
template <typename F>
double Integrate(F&& fn, double a, double b, int panels) {
  const GaussRule& g = Rule8();
  const double h = (b - a) / panels;
  double sum = 0.0;
  for (int p = 0; p < panels; ++p) {
    const double lo = a + p * h;
    for (size_t i = 0; i < g.x.size(); ++i) sum += g.w[i] * fn(lo + 0.5 * h * (g.x[i] + 1.0));
  }
  return 0.5 * h * sum;
}

}  // namespace

void SceneOptions::Check() const {
  RM_CHECK_OPTION(std::isfinite(origin_easting_m), "origin_easting_m", origin_easting_m);
  RM_CHECK_OPTION(std::isfinite(origin_northing_m), "origin_northing_m", origin_northing_m);
  RM_CHECK_OPTION(utm_zone >= 1 && utm_zone <= 60, "utm_zone", utm_zone);
  RM_CHECK_OPTION(std::isfinite(flow_azimuth_deg), "flow_azimuth_deg", flow_azimuth_deg);
  RM_CHECK_OPTION(reach_length_m > 0 && reach_length_m <= 10000, "reach_length_m", reach_length_m);
  RM_CHECK_OPTION(std::isfinite(water_level_m), "water_level_m", water_level_m);
  RM_CHECK_OPTION(mean_width_m > 0.5 && mean_width_m <= 1000, "mean_width_m", mean_width_m);
  RM_CHECK_OPTION(max_depth_m > 0.01 && max_depth_m <= 100, "max_depth_m", max_depth_m);
  RM_CHECK_OPTION(refractive_index >= 1.0 && refractive_index <= 2.0, "refractive_index", refractive_index);
  RM_CHECK_OPTION(bank_slope > 0.01 && bank_slope <= 2.0, "bank_slope", bank_slope);
  RM_CHECK_OPTION(floodplain_height_m > 0.05 && floodplain_height_m <= 50, "floodplain_height_m", floodplain_height_m);
  RM_CHECK_OPTION(bank_bump_m >= 0 && bank_bump_m < 0.5 * floodplain_height_m, "bank_bump_m", bank_bump_m);
  // The bank must rise above the water everywhere: the bump near the edge must not beat the slope.
  RM_CHECK_OPTION(bank_bump_m / kBumpDecayM < 0.5 * bank_slope, "bank_bump_m", bank_bump_m);
  RM_CHECK_OPTION(discharge_m3s > 0 && discharge_m3s <= 1e5, "discharge_m3s", discharge_m3s);
  RM_CHECK_OPTION(velocity_coefficient > 0.3 && velocity_coefficient <= 1.0, "velocity_coefficient",
                  velocity_coefficient);
  RM_CHECK_OPTION(std::isfinite(stage_offset_m) && stage_offset_m > MinStageOffsetM(),
                  "stage_offset_m (the water must stay >= 5 cm deep at the shallowest thalweg)", stage_offset_m);
  RM_CHECK_OPTION(stage_offset_m < BankFullOffsetM(), "stage_offset_m (below the bank-full offset)", stage_offset_m);
}

double SceneOptions::BankFullOffsetM() const {
  return floodplain_height_m * std::sqrt(1.0 - kBumpSlopeBound * bank_bump_m / bank_slope) - bank_bump_m;
}

bool RefractDirection(const Eigen::Vector3d& direction, const Eigen::Vector3d& normal, double n1, double n2,
                      Eigen::Vector3d* refracted) {
  const Eigen::Vector3d d = direction.normalized();
  const double eta = n1 / n2;
  const double cos_i = -normal.dot(d);
  const double sin2_t = eta * eta * (1.0 - cos_i * cos_i);
  if (sin2_t > 1.0) return false;
  const double cos_t = std::sqrt(1.0 - sin2_t);
  *refracted = (eta * d + (eta * cos_i - cos_t) * normal).normalized();
  return true;
}

VirtualRiver::VirtualRiver(const SceneOptions& options) : options_(options) {
  options_.Check();
  const double az = options_.flow_azimuth_deg * kPi / 180.0;
  dir_s_ = Eigen::Vector2d(std::cos(az), std::sin(az));
  dir_n_ = Eigen::Vector2d(-std::sin(az), std::cos(az));
  std::mt19937_64 rng(options_.seed);
  for (double& p : phase_) p = 2.0 * kPi * double(rng() >> 11) * (1.0 / 9007199254740992.0);
  BuildShapeTable();
  level_ = options_.water_level_m + options_.stage_offset_m;
  if (!AtReferenceStage()) {
    // The water must cover the thalweg of every tabulated section (the table's knots: its interpolant
    // stays within ~1e-6 m of them).
    double min_dmax = 1e300, s_min = 0;
    for (size_t i = 0; i < table_.size(); ++i)
      if (table_[i].dmax < min_dmax) min_dmax = table_[i].dmax, s_min = table_s0_ + i * kTableStepM;
    if (!(options_.stage_offset_m > -(min_dmax - 0.01)))
      ThrowInput("invalid option stage_offset_m = {} (the level {:.4f} m is below the deepest bed point {:.4f} m of "
                 "the section at s = {:.2f} m: the river would run dry)",
                 options_.stage_offset_m, level_, options_.water_level_m - min_dmax, s_min);
  }
  rating_k_ = options_.discharge_m3s / Conveyance(RatingSection(), options_.water_level_m);
  discharge_ = AtReferenceStage() ? options_.discharge_m3s : RatingDischarge(level_);
}

Eigen::Vector2d VirtualRiver::ToRiver(double easting, double northing) const {
  const Eigen::Vector2d d(easting - options_.origin_easting_m, northing - options_.origin_northing_m);
  return {d.dot(dir_s_), d.dot(dir_n_)};
}

Eigen::Vector2d VirtualRiver::FromRiver(double s, double n) const {
  return Eigen::Vector2d(options_.origin_easting_m, options_.origin_northing_m) + s * dir_s_ + n * dir_n_;
}

VirtualRiver::Shape VirtualRiver::ShapeAnalytic(double s) const {
  const double w = options_.mean_width_m;
  const double* ph = phase_;
  Shape sh;
  sh.n_lo = -0.5 * w * (0.85 + 0.12 * std::sin(2 * kPi * s / 41.0 + ph[0]) + 0.05 * std::sin(2 * kPi * s / 13.0 + ph[1]));
  sh.n_hi = 0.5 * w * (1.10 + 0.10 * std::sin(2 * kPi * s / 33.0 + ph[2]) + 0.04 * std::sin(2 * kPi * s / 11.0 + ph[3]));
  sh.dmax = options_.max_depth_m * (0.85 + 0.15 * std::sin(2 * kPi * s / 37.0 + ph[4]));
  sh.a = 1.0 + 0.35 * (1.0 + std::sin(2 * kPi * s / 45.0 + ph[5]));
  sh.b = 1.0 + 0.35 * (1.0 + std::sin(2 * kPi * s / 27.0 + ph[6]));
  const double xs = sh.a / (sh.a + sh.b);
  sh.fmax_inv = 1.0 / (std::pow(xs, sh.a) * std::pow(1.0 - xs, sh.b));
  return sh;
}

void VirtualRiver::BuildShapeTable() {
  table_s0_ = -kTablePadM;
  const int n = int(std::ceil((options_.reach_length_m + 2 * kTablePadM) / kTableStepM)) + 1;
  table_.resize(n);
  for (int i = 0; i < n; ++i) table_[i] = ShapeAnalytic(table_s0_ + i * kTableStepM);
}

VirtualRiver::Shape VirtualRiver::ShapeAt(double s) const {
  // Catmull-Rom interpolation of the tabulated shape (this interpolant IS the scene definition).
  const int n = int(table_.size());
  double u = (s - table_s0_) / kTableStepM;
  u = std::clamp(u, 1.0, double(n - 3));
  const int i = std::min(n - 3, int(u));
  const double t = u - i;
  const double t2 = t * t, t3 = t2 * t;
  const double w0 = -0.5 * t3 + t2 - 0.5 * t, w1 = 1.5 * t3 - 2.5 * t2 + 1.0;
  const double w2 = -1.5 * t3 + 2.0 * t2 + 0.5 * t, w3 = 0.5 * t3 - 0.5 * t2;
  const Shape& a = table_[i - 1];
  const Shape& b = table_[i];
  const Shape& c = table_[i + 1];
  const Shape& d = table_[i + 2];
  Shape sh;
  sh.n_lo = w0 * a.n_lo + w1 * b.n_lo + w2 * c.n_lo + w3 * d.n_lo;
  sh.n_hi = w0 * a.n_hi + w1 * b.n_hi + w2 * c.n_hi + w3 * d.n_hi;
  sh.dmax = w0 * a.dmax + w1 * b.dmax + w2 * c.dmax + w3 * d.dmax;
  sh.a = w0 * a.a + w1 * b.a + w2 * c.a + w3 * d.a;
  sh.b = w0 * a.b + w1 * b.b + w2 * c.b + w3 * d.b;
  sh.fmax_inv = w0 * a.fmax_inv + w1 * b.fmax_inv + w2 * c.fmax_inv + w3 * d.fmax_inv;
  return sh;
}

void VirtualRiver::WaterEdges(double s, double* n_lo, double* n_hi) const {
  if (!AtReferenceStage()) {
    const StageSection st = StageAt(s);
    *n_lo = st.n_lo;
    *n_hi = st.n_hi;
    return;
  }
  const Shape sh = ShapeAt(s);
  *n_lo = sh.n_lo;
  *n_hi = sh.n_hi;
}

Eigen::Vector3d VirtualRiver::WaterEdgePoint(double s, int side) const {
  if (!AtReferenceStage()) {
    const StageSection st = StageAt(s);
    const Eigen::Vector2d en = FromRiver(s, side < 0 ? st.n_lo : st.n_hi);
    return {en.x(), en.y(), WaterLevel()};
  }
  const Shape sh = ShapeAt(s);
  const Eigen::Vector2d en = FromRiver(s, side < 0 ? sh.n_lo : sh.n_hi);
  return {en.x(), en.y(), WaterLevel()};
}

double VirtualRiver::DepthRiver(const Shape& sh, double n) const {
  if (n <= sh.n_lo || n >= sh.n_hi) return 0.0;
  const double xi = (n - sh.n_lo) / (sh.n_hi - sh.n_lo);
  return sh.dmax * sh.fmax_inv * std::exp(sh.a * std::log(xi) + sh.b * std::log1p(-xi));
}

double VirtualRiver::BedRiver(double s, double n, double easting, double northing) const {
  return BedFromShape(ShapeAt(s), n, easting, northing);
}

double VirtualRiver::BedFromShape(const Shape& sh, double n, double easting, double northing) const {
  if (n > sh.n_lo && n < sh.n_hi) return options_.water_level_m - DepthRiver(sh, n);
  const double d = n >= sh.n_hi ? n - sh.n_hi : sh.n_lo - n;
  const double h = options_.floodplain_height_m;
  const double x = easting - options_.origin_easting_m, y = northing - options_.origin_northing_m;
  const double* ph = phase_;
  const double bump = options_.bank_bump_m * (0.6 * std::sin(0.9 * x + ph[7]) * std::sin(0.7 * y + ph[8]) +
                                              0.4 * std::sin(1.9 * x - 1.3 * y + ph[9]));
  return options_.water_level_m + h * std::tanh(options_.bank_slope * d / h) + bump * (1.0 - std::exp(-d / kBumpDecayM));
}

double VirtualRiver::BedElevation(double easting, double northing) const {
  const Eigen::Vector2d sn = ToRiver(easting, northing);
  return BedRiver(sn.x(), sn.y(), easting, northing);
}

double VirtualRiver::Depth(double easting, double northing) const {
  const Eigen::Vector2d sn = ToRiver(easting, northing);
  if (!AtReferenceStage()) {
    const StageSection st = StageAt(sn.x());
    if (sn.y() <= st.n_lo || sn.y() >= st.n_hi) return 0.0;
    return std::max(0.0, level_ - BedFromShape(st.sh, sn.y(), easting, northing));
  }
  return DepthRiver(ShapeAt(sn.x()), sn.y());
}

bool VirtualRiver::IsWet(double easting, double northing) const {
  if (!AtReferenceStage()) return Depth(easting, northing) > 0;
  // DepthRiver is positive strictly between the water edges (a product of positive factors and an exp that
  // cannot underflow there) and zero elsewhere, so the edges alone decide.
  const Eigen::Vector2d sn = ToRiver(easting, northing);
  const Shape sh = ShapeAt(sn.x());
  return sn.y() > sh.n_lo && sn.y() < sh.n_hi;
}

// ---- Stage path.

VirtualRiver::StageSection VirtualRiver::StageAt(double s) const {
  StageSection st;
  st.sh = ShapeAt(s);
  st.s = s;
  const Shape& sh = st.sh;
  auto g = [&](double n) {
    const Eigen::Vector2d en = FromRiver(s, n);
    return BedFromShape(sh, n, en.x(), en.y()) - level_;
  };
  const double offset = options_.stage_offset_m;
  if (offset < 0) {
    // Two roots of Dmax f(xi) = -offset, one on each side of the thalweg xi* = a / (a + b).
    const double n_star = sh.n_lo + (sh.n_hi - sh.n_lo) * sh.a / (sh.a + sh.b);
    st.n_lo = SolveBracketed(g, sh.n_lo, n_star);
    st.n_hi = SolveBracketed(g, n_star, sh.n_hi);
  } else {
    // First crossing of the bank: the bank height above water_level_m is at least offset at d_max
    // (H tanh(slope d / H) - bump >= offset), and rises monotonically up to it (offset < bank-full).
    const double h = options_.floodplain_height_m;
    const double x = std::min(1.0 - 1e-15, (offset + options_.bank_bump_m) / h);
    const double d_max = h / options_.bank_slope * std::atanh(x) + 1e-9;
    st.n_lo = SolveBracketed(g, sh.n_lo - d_max, sh.n_lo);
    st.n_hi = SolveBracketed(g, sh.n_hi, sh.n_hi + d_max);
  }
  return st;
}

double VirtualRiver::StageDepth(const StageSection& st, double n) const {
  if (n <= st.n_lo || n >= st.n_hi) return 0.0;
  const Eigen::Vector2d en = FromRiver(st.s, n);
  return std::max(0.0, level_ - BedFromShape(st.sh, n, en.x(), en.y()));
}

void VirtualRiver::StageFluxIntegrals(const StageSection& st, double n, double* j, double* j_total) const {
  // Pieces of the wet width between the kinks of the bed (the level-0 edges, when the water is above them).
  double cuts[4];
  int nc = 0;
  cuts[nc++] = st.n_lo;
  if (st.sh.n_lo > st.n_lo && st.sh.n_lo < st.n_hi) cuts[nc++] = st.sh.n_lo;
  if (st.sh.n_hi > st.n_lo && st.sh.n_hi < st.n_hi) cuts[nc++] = st.sh.n_hi;
  cuts[nc++] = st.n_hi;
  auto f = [&](double nn) { return std::pow(StageDepth(st, nn), 5.0 / 3.0); };
  double total = 0.0, partial = 0.0;
  for (int k = 0; k + 1 < nc; ++k) {
    const double piece = IntegrateStage(f, cuts[k], cuts[k + 1]);
    if (n >= cuts[k + 1]) partial += piece;
    else if (n > cuts[k]) partial += IntegrateStage(f, cuts[k], n);
    total += piece;
  }
  *j = partial;
  *j_total = total;
}

double VirtualRiver::StageStreamFunction(double s, double n) const {
  const StageSection st = StageAt(s);
  if (n <= st.n_lo) return 0.0;
  if (n >= st.n_hi) return discharge_;
  double j, jt;
  StageFluxIntegrals(st, n, &j, &jt);
  return discharge_ * j / jt;
}

SectionLine VirtualRiver::RatingSection() const {
  const double s = 0.5 * options_.reach_length_m;
  const Shape sh = ShapeAt(s);
  const double h = options_.floodplain_height_m;
  const double x = std::min(1.0 - 1e-12, (options_.BankFullOffsetM() + options_.bank_bump_m) / h);
  const double reach_out = h / options_.bank_slope * std::atanh(x) + 1.0;  // beyond the bank-full edges
  return {"rating", FromRiver(s, sh.n_lo - reach_out), FromRiver(s, sh.n_hi + reach_out)};
}

double VirtualRiver::CeaseToFlowLevel() const {
  const Shape sh = ShapeAt(0.5 * options_.reach_length_m);
  const double xs = sh.a / (sh.a + sh.b);
  return options_.water_level_m - sh.dmax * sh.fmax_inv * std::pow(xs, sh.a) * std::pow(1.0 - xs, sh.b);
}

double VirtualRiver::RatingDischarge(double level_m) const {
  if (!std::isfinite(level_m)) ThrowInput("rating curve: level {} m is not a number", level_m);
  if (level_m > BankFullLevel())
    ThrowInput("rating curve: level {:.4f} m is above bank-full {:.4f} m", level_m, BankFullLevel());
  if (level_m <= CeaseToFlowLevel()) return 0.0;
  return rating_k_ * Conveyance(RatingSection(), level_m);
}

double VirtualRiver::MinElevation() const { return options_.water_level_m - options_.max_depth_m; }
double VirtualRiver::MaxElevation() const {
  return options_.water_level_m + options_.floodplain_height_m + options_.bank_bump_m;
}

double VirtualRiver::CumulativeFlux(const Shape& sh, double xi) const {
  if (xi <= 0.0) return 0.0;
  if (xi >= 1.0) return 1.0;
  const double p = 5.0 / 3.0 * sh.a, q = 5.0 / 3.0 * sh.b;
  const GaussRule& g = Rule40();
  double sum = 0.0;
  for (size_t i = 0; i < g.x.size(); ++i) {
    const double x = 0.5 * xi * (g.x[i] + 1.0);
    sum += g.w[i] * std::pow(x, p) * std::pow(1.0 - x, q);
  }
  return std::min(1.0, 0.5 * xi * sum / std::beta(p + 1.0, q + 1.0));
}

double VirtualRiver::StreamFunction(double s, double n) const {
  if (!AtReferenceStage()) return StageStreamFunction(s, n);
  const Shape sh = ShapeAt(s);
  return options_.discharge_m3s * CumulativeFlux(sh, (n - sh.n_lo) / (sh.n_hi - sh.n_lo));
}

Eigen::Vector2d VirtualRiver::SurfaceVelocityRiver(double s, double n) const {
  if (!AtReferenceStage()) {
    const StageSection st = StageAt(s);
    const double h = StageDepth(st, n);
    if (h <= 1e-6) return Eigen::Vector2d::Zero();
    double j, jt;
    StageFluxIntegrals(st, st.n_hi, &j, &jt);
    const double alpha = options_.velocity_coefficient;
    const double u_s = discharge_ * std::pow(h, 2.0 / 3.0) / (alpha * jt);  // q_s = d psi / dn = Q h^(5/3) / J
    const double ds = 1e-4;
    const double dpsi_ds = (StageStreamFunction(s + ds, n) - StageStreamFunction(s - ds, n)) / (2.0 * ds);
    return {u_s, -dpsi_ds / (alpha * h)};
  }
  const Shape sh = ShapeAt(s);
  const double h = DepthRiver(sh, n);
  if (h <= 1e-6) return Eigen::Vector2d::Zero();
  const double p = 5.0 / 3.0 * sh.a, q = 5.0 / 3.0 * sh.b;
  const double w = sh.n_hi - sh.n_lo;
  const double alpha = options_.velocity_coefficient;
  // Q = alpha c w dmax^(5/3) fmax_inv^(5/3) B(p+1, q+1)
  const double c = options_.discharge_m3s /
                   (alpha * w * std::pow(sh.dmax * sh.fmax_inv, 5.0 / 3.0) * std::beta(p + 1.0, q + 1.0));
  const double u_s = c * std::pow(h, 2.0 / 3.0);
  const double ds = 1e-4;
  const double dpsi_ds = (StreamFunction(s + ds, n) - StreamFunction(s - ds, n)) / (2.0 * ds);
  const double u_n = -dpsi_ds / (alpha * h);
  return {u_s, u_n};
}

Eigen::Vector2d VirtualRiver::SurfaceVelocity(double easting, double northing) const {
  const Eigen::Vector2d sn = ToRiver(easting, northing);
  const Eigen::Vector2d v = SurfaceVelocityRiver(sn.x(), sn.y());
  return v.x() * dir_s_ + v.y() * dir_n_;
}

TerrainHit VirtualRiver::IntersectRay(const Ray& ray_in_world, bool refract) const {
  TerrainHit out;
  const Eigen::Vector3d o = ray_in_world.origin;
  const Eigen::Vector3d d0 = ray_in_world.direction.normalized();
  const double level = level_;
  constexpr double kSlopeBound = 1.5;  // bound on the terrain slope (bank <= ~0.7, bed <= ~0.8)
  constexpr double kMinStep = 0.004;
  constexpr double kMaxT = 1e5;

  // Finds the first t in [t0, t1] where the ray point is at or below the terrain.
  auto march = [&](const Eigen::Vector3d& org, const Eigen::Vector3d& d, double t0, double t1, double* t_hit) {
    auto g = [&](double t) {
      const Eigen::Vector3d x = org + t * d;
      return x.z() - BedElevation(x.x(), x.y());
    };
    const double rate = std::abs(d.z()) + kSlopeBound * std::hypot(d.x(), d.y());
    double ta = t0, ga = g(t0);
    if (ga <= 0) {
      *t_hit = t0;
      return true;
    }
    while (ta < t1) {
      const double tb = std::min(t1, ta + std::max(ga / rate, kMinStep));
      const double gb = g(tb);
      if (gb <= 0) {
        // Illinois regula falsi on [ta, tb].
        double lo = ta, glo = ga, hi = tb, ghi = gb;
        int side = 0;
        for (int it = 0; it < 100 && hi - lo > 1e-9; ++it) {
          const double tm = (lo * ghi - hi * glo) / (ghi - glo);
          const double gm = g(tm);
          if (gm > 0) {
            lo = tm, glo = gm;
            if (side == 1) ghi *= 0.5;
            side = 1;
          } else {
            hi = tm, ghi = gm;
            if (side == -1) glo *= 0.5;
            side = -1;
          }
          if (std::abs(gm) < 1e-10) break;
        }
        *t_hit = std::abs(glo) < std::abs(ghi) ? lo : hi;
        return true;
      }
      ta = tb, ga = gb;
    }
    return false;
  };

  if (d0.z() >= -1e-12) {
    // Horizontal or upward: only possible to hit when starting below the terrain top.
    if (o.z() > MaxElevation()) return out;
  }
  const double z_top = MaxElevation() + 1e-3;
  double t_start = 0.0;
  if (o.z() > z_top) t_start = (z_top - o.z()) / d0.z();
  if (o.z() > level) {
    const double t_water = d0.z() < 0 ? (level - o.z()) / d0.z() : kMaxT;
    double t_hit;
    // Fast path: land rises above the water only outside the water edges, which move by at most
    // ~0.25 m per metre along s; if the surface point is farther inside the water than 1.5 x the
    // horizontal length of the air segment, no land can be crossed on the way down.
    bool over_water_only = false;
    if (d0.z() < 0) {
      const Eigen::Vector3d p = o + t_water * d0;
      const double h_len = std::hypot(d0.x(), d0.y()) * (t_water - t_start);
      const Eigen::Vector2d sn = ToRiver(p.x(), p.y());
      if (AtReferenceStage()) {
        const Shape sh = ShapeAt(sn.x());
        over_water_only = std::min(sn.y() - sh.n_lo, sh.n_hi - sn.y()) > 1.5 * h_len + 1e-3;
      } else {
        // The edges at another stage also follow the bank's micro-relief: |dn_edge / ds| stays below ~1.
        const StageSection st = StageAt(sn.x());
        over_water_only = std::min(sn.y() - st.n_lo, st.n_hi - sn.y()) > 3.0 * h_len + 1e-3;
      }
    }
    if (!over_water_only && march(o, d0, t_start, t_water, &t_hit) && t_hit < t_water) {
      out.hit = true;
      out.point_in_world = o + t_hit * d0;
      out.path_in_air_m = t_hit;
      return out;
    }
    if (d0.z() >= 0) return out;
    const Eigen::Vector3d entry = o + t_water * d0;
    if (BedElevation(entry.x(), entry.y()) >= level) {  // exactly at the water edge
      out.hit = true;
      out.point_in_world = entry;
      out.path_in_air_m = t_water;
      return out;
    }
    Eigen::Vector3d dw = d0;
    if (refract && !RefractDirection(d0, Eigen::Vector3d::UnitZ(), 1.0, options_.refractive_index, &dw)) return out;
    out.underwater = true;
    out.water_entry_in_world = entry;
    out.direction_in_water = dw;
    out.path_in_air_m = t_water;
    const double t_max = (MinElevation() - 1e-3 - level) / dw.z() + 1.0;
    double tw;
    if (!march(entry, dw, 0.0, std::min(t_max, kMaxT), &tw)) return out;
    out.hit = true;
    out.point_in_world = entry + tw * dw;
    out.path_in_water_m = tw;
    return out;
  }
  // Origin at or below the water surface: straight march in water.
  double t_hit;
  if (march(o, d0, 0.0, kMaxT, &t_hit)) {
    out.hit = true;
    out.underwater = true;
    out.water_entry_in_world = o;
    out.direction_in_water = d0;
    out.point_in_world = o + t_hit * d0;
    out.path_in_water_m = t_hit;
  }
  return out;
}

std::vector<Gcp> VirtualRiver::Gcps() const {
  std::vector<Gcp> gcps;
  // Every 4.5 m on both banks, so each video view (and not only the survey) sees enough GCPs for a
  // redundant spatial resection (>= 4 plus checks).
  const double stations[] = {3.0, 7.5, 12.0, 16.5, 21.0, 25.5, 30.0, 34.5, 38.0};
  const double scale = options_.reach_length_m / 40.0;
  int k = 0;
  int station_index = 0;
  for (double s0 : stations) {
    // Setback from the water edge alternates between 2.5 m and 4.5 m, as field crews stagger targets:
    // GCPs in one line along a bank are nearly collinear in an oblique video frame, where no resection
    // can be trusted.
    const double setback = (station_index++ % 2 == 0) ? 2.5 : 4.5;
    for (int side : {-1, 1}) {
      const double s = s0 * scale + (side > 0 ? 1.5 : 0.0);
      const Shape sh = ShapeAt(s);
      const double n = side < 0 ? sh.n_lo - setback : sh.n_hi + setback;
      const Eigen::Vector2d en = FromRiver(s, n);
      Gcp g;
      ++k;
      g.id = fmt::format("GCP{:02d}", k);
      g.point_in_world = Eigen::Vector3d(en.x(), en.y(), BedElevation(en.x(), en.y()));
      g.sigma_xy_m = 0.005;
      g.sigma_z_m = 0.01;
      g.is_check = (k == 5 || k == 14);
      gcps.push_back(g);
    }
  }
  // Two targets on the near (left) bank slope in the middle of the reach, 1.2 m from the water edge: the
  // fixed bank camera (simulation/survey.cc, DefaultVideoViews) sees the far bank only as a thin band at
  // the top of its frame, and needs these near-field targets for a well-conditioned resection.
  for (double s0 : {19.0, 23.0}) {
    const double s = s0 * scale;
    const Shape sh = ShapeAt(s);
    const Eigen::Vector2d en = FromRiver(s, sh.n_lo - 1.2);
    Gcp g;
    g.id = fmt::format("GCP{:02d}", ++k);
    g.point_in_world = Eigen::Vector3d(en.x(), en.y(), BedElevation(en.x(), en.y()));
    g.sigma_xy_m = 0.005;
    g.sigma_z_m = 0.01;
    gcps.push_back(g);
  }
  return gcps;
}

std::vector<SectionLine> VirtualRiver::TruthSections() const {
  std::vector<SectionLine> lines;
  const double scale = options_.reach_length_m / 40.0;
  const double half = 0.5 * options_.mean_width_m + 4.0;
  int k = 0;
  for (double s0 : {6.0, 14.0, 22.0, 30.0}) {
    const double s = s0 * scale;
    lines.push_back({fmt::format("XS{}", ++k), FromRiver(s, -half), FromRiver(s, half)});
  }
  // An oblique line through the channel centre at s = 18, rotated 25 degrees.
  const double s = 18.0 * scale, ang = 25.0 * kPi / 180.0;
  const double l = half / std::cos(ang);
  const Eigen::Vector2d c = FromRiver(s, 0.0);
  const Eigen::Vector2d u = std::cos(ang) * dir_n_ + std::sin(ang) * dir_s_;
  lines.push_back({fmt::format("XS{}", ++k), c - l * u, c + l * u});
  return lines;
}

namespace {
// Intervals of [0, length] where wet(l) holds, with boundaries refined by bisection.
template <typename F>
std::vector<std::pair<double, double>> WetIntervals(F&& below, double length) {
  std::vector<std::pair<double, double>> out;
  const int n = std::max(2, int(std::ceil(length / 0.01)));
  auto refine = [&](double lo, double hi) {  // below(lo) != below(hi)
    const bool blo = below(lo);
    for (int i = 0; i < 64; ++i) {
      const double m = 0.5 * (lo + hi);
      (below(m) == blo ? lo : hi) = m;
    }
    return 0.5 * (lo + hi);
  };
  bool prev = below(0.0);
  double start = 0.0;
  double lprev = 0.0;
  for (int i = 1; i <= n; ++i) {
    const double l = length * i / n;
    const bool cur = below(l);
    if (cur != prev) {
      const double x = refine(lprev, l);
      if (cur) start = x;
      else out.emplace_back(start, x);
    }
    prev = cur;
    lprev = l;
  }
  if (prev) out.emplace_back(start, length);
  return out;
}
}  // namespace

SectionTruth VirtualRiver::SectionGeometry(const SectionLine& line, double water_level_m) const {
  const Eigen::Vector2d ab = line.b - line.a;
  const double length = ab.norm();
  if (!(length > 0.0)) ThrowInput("section {}: end points coincide", line.id);
  const Eigen::Vector2d u = ab / length;
  auto at = [&](double l) { return Eigen::Vector2d(line.a + l * u); };
  auto bed = [&](double l) {
    const Eigen::Vector2d p = at(l);
    return BedElevation(p.x(), p.y());
  };

  SectionTruth t;
  t.id = line.id;
  t.water_level_m = water_level_m;
  const auto wet = WetIntervals([&](double l) { return bed(l) < water_level_m; }, length);
  for (const auto& interval : wet) {
    const double l0 = interval.first, l1 = interval.second;  // not a structured binding: lambdas capture them
    const int panels = std::max(8, int(std::ceil((l1 - l0) / 0.02)));
    t.top_width_m += l1 - l0;
    t.wetted_area_m2 += Integrate([&](double l) { return std::max(0.0, water_level_m - bed(l)); }, l0, l1, panels);
    t.wetted_perimeter_m += Integrate(
        [&](double l) {
          const double hstep = 1e-6;
          const double dz = (bed(std::min(l1, l + hstep)) - bed(std::max(l0, l - hstep))) /
                            (std::min(l1, l + hstep) - std::max(l0, l - hstep));
          return std::sqrt(1.0 + dz * dz);
        },
        l0, l1, panels);
    for (int i = 0; i <= 2000; ++i) t.max_depth_m = std::max(t.max_depth_m, water_level_m - bed(l0 + (l1 - l0) * i / 2000.0));
  }
  if (t.wetted_perimeter_m > 0) t.hydraulic_radius_m = t.wetted_area_m2 / t.wetted_perimeter_m;
  if (t.top_width_m > 0) t.mean_depth_m = t.wetted_area_m2 / t.top_width_m;
  return t;
}

double VirtualRiver::Conveyance(const SectionLine& line, double water_level_m) const {
  const Eigen::Vector2d ab = line.b - line.a;
  const double length = ab.norm();
  if (!(length > 0.0)) ThrowInput("section {}: end points coincide", line.id);
  const Eigen::Vector2d u = ab / length;
  auto depth = [&](double l) {
    const Eigen::Vector2d p = line.a + l * u;
    return std::max(0.0, water_level_m - BedElevation(p.x(), p.y()));
  };
  double sum = 0.0;
  for (const auto& interval : WetIntervals([&](double l) { return depth(l) > 0.0; }, length)) {
    const int panels = std::max(8, int(std::ceil((interval.second - interval.first) / 0.02)));
    sum += Integrate([&](double l) { return std::pow(depth(l), 5.0 / 3.0); }, interval.first, interval.second, panels);
  }
  return sum;
}

SectionTruth VirtualRiver::TrueSection(const SectionLine& line, double water_level_m) const {
  SectionTruth t = SectionGeometry(line, water_level_m);
  const Eigen::Vector2d ab = line.b - line.a;
  const double length = ab.norm();
  const Eigen::Vector2d u = ab / length;
  Eigen::Vector2d normal(-u.y(), u.x());
  if (normal.dot(dir_s_) < 0) normal = -normal;
  auto at = [&](double l) { return Eigen::Vector2d(line.a + l * u); };
  auto bed = [&](double l) {
    const Eigen::Vector2d p = at(l);
    return BedElevation(p.x(), p.y());
  };
  // Discharge of the true flow (true level).
  const auto wet_true = WetIntervals([&](double l) { return bed(l) < WaterLevel(); }, length);
  for (const auto& interval : wet_true) {
    const double l0 = interval.first, l1 = interval.second;
    const int panels = std::max(8, int(std::ceil((l1 - l0) / 0.05)));
    t.discharge_m3s += Integrate(
        [&](double l) {
          const Eigen::Vector2d p = at(l);
          return options_.velocity_coefficient * Depth(p.x(), p.y()) * SurfaceVelocity(p.x(), p.y()).dot(normal);
        },
        l0, l1, panels);
  }
  if (t.wetted_area_m2 > 0) t.mean_velocity_m_s = t.discharge_m3s / t.wetted_area_m2;
  return t;
}

std::vector<SectionSample> VirtualRiver::SampleSection(const SectionLine& line, double step_m) const {
  if (!(step_m > 0)) ThrowInput("section {}: sample step {} must be > 0", line.id, step_m);
  const Eigen::Vector2d ab = line.b - line.a;
  const double length = ab.norm();
  if (!(length > 0.0)) ThrowInput("section {}: end points coincide", line.id);
  const Eigen::Vector2d u = ab / length;
  Eigen::Vector2d normal(-u.y(), u.x());
  if (normal.dot(dir_s_) < 0) normal = -normal;
  std::vector<SectionSample> out;
  const int n = int(std::ceil(length / step_m));
  for (int i = 0; i <= n; ++i) {
    SectionSample smp;
    smp.station_m = std::min(length, i * step_m);
    const Eigen::Vector2d p = line.a + smp.station_m * u;
    smp.point_in_world = Eigen::Vector3d(p.x(), p.y(), BedElevation(p.x(), p.y()));
    smp.depth_m = Depth(p.x(), p.y());
    smp.surface_velocity_m_s = SurfaceVelocity(p.x(), p.y());
    smp.normal_velocity_m_s = smp.surface_velocity_m_s.dot(normal);
    out.push_back(smp);
  }
  return out;
}

}  // namespace rivermetry
