#include "testing/discharge_synthetic.h"

#include <cmath>
#include <random>

#include "core/constants.h"
#include "core/error.h"

namespace rivermetry::discharge {

void SyntheticTrackOptions::Check() const {
  RM_CHECK_OPTION(count >= 1, "count", count);
  RM_CHECK_OPTION(band_m >= 0, "band_m", band_m);
  RM_CHECK_OPTION(velocity_noise_mps >= 0, "velocity_noise_mps", velocity_noise_mps);
  RM_CHECK_OPTION(outlier_fraction >= 0 && outlier_fraction < 1, "outlier_fraction", outlier_fraction);
  RM_CHECK_OPTION(min_depth_m >= 0, "min_depth_m", min_depth_m);
}

std::vector<SurfaceTrack> SampleSyntheticTracks(const VirtualRiver& river, const SectionLine& line,
                                                const SyntheticTrackOptions& o) {
  o.Check();
  const Eigen::Vector2d ab = line.b - line.a;
  const double length = ab.norm();
  if (!(length > 0)) ThrowInput("section {}: end points coincide", line.id);
  const Eigen::Vector2d u = ab / length, nrm(-u.y(), u.x());
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<SurfaceTrack> out;
  const int max_attempts = 1000 * o.count;
  for (int attempt = 0; attempt < max_attempts && static_cast<int>(out.size()) < o.count; ++attempt) {
    const double f = uni(rng);
    const double off = (2 * uni(rng) - 1) * o.band_m;
    if (o.gap_to > o.gap_from && f >= o.gap_from && f <= o.gap_to) continue;
    const Eigen::Vector2d p = line.a + f * length * u + off * nrm;
    if (river.Depth(p.x(), p.y()) < std::max(o.min_depth_m, 1e-9)) continue;
    SurfaceTrack t;
    t.position_in_world = p;
    const Eigen::Vector2d v = river.SurfaceVelocity(p.x(), p.y());
    if (uni(rng) < o.outlier_fraction) {
      const double ang = 2 * kPi * uni(rng);
      t.velocity_m_s = 3 * uni(rng) * v.norm() * Eigen::Vector2d(std::cos(ang), std::sin(ang));
    } else {
      t.velocity_m_s = v + o.velocity_noise_mps * Eigen::Vector2d(n01(rng), n01(rng));
    }
    out.push_back(t);
  }
  if (out.empty()) ThrowProcessing("section {}: no wet point deeper than {} m to place tracks", line.id, o.min_depth_m);
  return out;
}

SectionProfile ProfileFromVirtualRiver(const VirtualRiver& river, const SectionLine& line, double step_m,
                                       double bed_noise_m, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<ProfilePoint> pts;
  for (const SectionSample& s : river.SampleSection(line, step_m)) {
    ProfilePoint p{s.station_m, s.point_in_world};
    if (bed_noise_m > 0) p.point_in_world.z() += bed_noise_m * n01(rng);
    pts.push_back(p);
  }
  return SectionProfile::FromPoints(line.id, std::move(pts), "virtual river section " + line.id);
}

}  // namespace rivermetry::discharge
