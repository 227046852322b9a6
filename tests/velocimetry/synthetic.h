// Synthetic scenes with exact truth for the velocimetry tests.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/camera.h"
#include "core/geometry.h"

namespace rivermetry::testing {

// Smooth random texture (CV_8U): noise blurred at a few scales.
inline cv::Mat Texture(int w, int h, uint32_t seed, double blur = 2.0) {
  cv::RNG rng(seed);
  cv::Mat f(h, w, CV_32F);
  rng.fill(f, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(f, f, cv::Size(0, 0), blur);
  cv::normalize(f, f, 20, 235, cv::NORM_MINMAX);
  cv::Mat out;
  f.convertTo(out, CV_8U);
  return out;
}

// cam_from_world for a camera at `center` looking at `target` (world Z up, image y down).
inline Rigid3d LookAt(const Eigen::Vector3d& center, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - center).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x;
  R.row(1) = y;
  R.row(2) = z;
  return Rigid3d::FromMatrix(R, -R * center);
}

// A synthetic water surface z = level with floating Gaussian particles advected by a known field.
struct ParticleScene {
  Camera camera;
  Rigid3d cam_from_world;
  double level = 0;
  // Surface velocity field (m/s): u = u0 + shear * y (east), v = 0.
  double u0 = 0.6, shear = 0.05;
  std::vector<Eigen::Vector2d> particles;  // world XY at t = 0
  Eigen::Vector2d Velocity(const Eigen::Vector2d& xy) const { return {u0 + shear * xy.y(), 0.0}; }
  // Position at time t (exact: the field does not vary along x, so the path is a straight line).
  Eigen::Vector2d At(const Eigen::Vector2d& xy0, double t) const { return xy0 + Velocity(xy0) * t; }
  cv::Mat Render(double t, const cv::Mat& background) const {
    cv::Mat f;
    background.convertTo(f, CV_32F);
    for (const auto& p0 : particles) {
      const Eigen::Vector2d p = At(p0, t);
      const Eigen::Vector3d pc = cam_from_world.Apply(Eigen::Vector3d(p.x(), p.y(), level));
      if (pc.z() <= 0) continue;
      const Eigen::Vector2d uv = camera.Project(pc);
      if (!uv.allFinite()) continue;
      const double sigma = 1.6;
      const int x0 = int(std::floor(uv.x())) - 5, y0 = int(std::floor(uv.y())) - 5;
      for (int y = y0; y <= y0 + 11; ++y)
        for (int x = x0; x <= x0 + 11; ++x) {
          if (x < 0 || y < 0 || x >= f.cols || y >= f.rows) continue;
          const double d2 = (x - uv.x()) * (x - uv.x()) + (y - uv.y()) * (y - uv.y());
          float& v = f.at<float>(y, x);
          v = float(v + (230.0 - v) * std::exp(-d2 / (2 * sigma * sigma)));
        }
    }
    cv::Mat out;
    f.convertTo(out, CV_8U);
    return out;
  }
};

}  // namespace rivermetry::testing
