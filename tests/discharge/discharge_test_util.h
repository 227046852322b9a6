// Helpers for the discharge tests: analytic channel profiles on a rotated, projected section line and exact
// synthetic tracks.
#pragma once

#include <cmath>
#include <functional>
#include <vector>

#include "discharge/discharge.h"

namespace rivermetry::discharge::testing {

// A section line in a UTM-like frame, rotated by `azimuth_rad` from east.
struct Line {
  Eigen::Vector2d origin{412345.0, 5654321.0};
  double azimuth_rad = 0.5;
  Eigen::Vector2d Dir() const { return {std::cos(azimuth_rad), std::sin(azimuth_rad)}; }
  Eigen::Vector2d Normal() const { return {-std::sin(azimuth_rad), std::cos(azimuth_rad)}; }
  Eigen::Vector2d At(double station, double offset = 0) const { return origin + station * Dir() + offset * Normal(); }
};

// Profile through (station, z) pairs (consecutive equal stations: vertical walls).
inline SectionProfile MakeProfile(const std::vector<std::pair<double, double>>& sz, const Line& line = Line(),
                                  const std::string& id = "test") {
  std::vector<ProfilePoint> pts;
  for (const auto& [s, z] : sz) {
    const Eigen::Vector2d p = line.At(s);
    pts.push_back({s, Eigen::Vector3d(p.x(), p.y(), z)});
  }
  return SectionProfile::FromPoints(id, pts, "test profile");
}

// Tracks at the given stations, at offsets +-0.1 and +-0.3 m from the line, velocity v(station) along the normal
// plus `along` m/s along the line (which must not matter).
inline std::vector<SurfaceTrack> TracksAt(const std::vector<double>& stations, const std::function<double(double)>& v,
                                          const Line& line = Line(), double along = 0.0) {
  std::vector<SurfaceTrack> out;
  for (double s : stations)
    for (double off : {-0.3, -0.1, 0.1, 0.3}) {
      SurfaceTrack t;
      t.position_in_world = line.At(s, off);
      t.velocity_m_s = v(s) * line.Normal() + along * line.Dir();
      out.push_back(t);
    }
  return out;
}

inline std::vector<double> Stations(double left, double right, int n) {
  std::vector<double> s;
  for (int i = 0; i < n; ++i) s.push_back(i == n - 1 ? right : left + i * (right - left) / (n - 1));
  return s;
}

inline DischargeOptions NoUncertainty() {
  DischargeOptions o;
  o.monte_carlo_draws = 0;
  return o;
}

}  // namespace rivermetry::discharge::testing
