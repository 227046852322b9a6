#include "velocimetry/ortho.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/constants.h"
#include "core/error.h"
#include "core/stats.h"

namespace rivermetry {
namespace {

// Undistorted pixel -> frame pixel (with distortion).
Eigen::Vector2d UndistortedToPixel(const Camera& c, const Eigen::Vector2d& u) {
  const double ny = (u.y() - c.cy) / c.fy;
  const double nx = (u.x() - c.cx - c.skew * ny) / c.fx;
  return c.NormalizedToPixel({nx, ny});
}

}  // namespace

void OrthoOptions::Check() const {
  RM_CHECK_OPTION(cell_size_m >= 0 && std::isfinite(cell_size_m), "ortho.cell_size_m", cell_size_m);
  RM_CHECK_OPTION(max_incidence_deg > 0 && max_incidence_deg < 90, "ortho.max_incidence_deg", max_incidence_deg);
  RM_CHECK_OPTION(max_cells > 0, "ortho.max_cells", max_cells);
  if (!bounds.empty() && (bounds.size() != 4 || !(bounds[2] > bounds[0]) || !(bounds[3] > bounds[1])))
    ThrowInput("option ortho.bounds: expected x_min, y_min, x_max, y_max with max > min (got {} values)",
               bounds.size());
}

Json OrthoReport::ToJson() const {
  return {{"x_min", grid.x_min},
          {"y_max", grid.y_max},
          {"cell_size_m", grid.cell_size_m},
          {"cols", grid.cols},
          {"rows", grid.rows},
          {"water_level_m", grid.z},
          {"cells_valid", cells_valid},
          {"footprint_median_m", footprint_median_m},
          {"footprint_p10_m", footprint_p10_m},
          {"footprint_p90_m", footprint_p90_m},
          {"water_pixels_sampled", water_pixels_sampled},
          {"water_pixels_too_flat", water_pixels_too_flat}};
}

Orthorectifier::Orthorectifier(const Camera& camera, const Rigid3d& cam_from_world, double water_level_m,
                               const cv::Mat& mask, const OrthoOptions& options)
    : camera_(camera), cam_from_world_(cam_from_world) {
  options.Check();
  if (mask.empty() || mask.type() != CV_8UC1 || mask.cols != camera.width || mask.rows != camera.height)
    ThrowInput("ortho: the search mask must be an 8-bit image of the camera's size {}x{} (got {}x{})", camera.width,
               camera.height, mask.cols, mask.rows);
  const Plane plane = Plane::Horizontal(water_level_m);
  const double min_cos = std::cos(options.max_incidence_deg * kPi / 180.0);
  const int64_t mask_pixels = cv::countNonZero(mask);
  if (mask_pixels == 0) ThrowInput("ortho: the search mask is empty");
  // Water pixels sampled on a regular lattice (at most ~40,000): their footprints and the grid's extent.
  const int stride = std::max(1, int(std::sqrt(double(mask_pixels) / 40000.0)));
  std::vector<double> footprints;
  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  auto hit = [&](double x, double y, Eigen::Vector3d* p) {
    const RayPlaneHit h = IntersectRayPlane(PixelRayInWorld(camera, cam_from_world, {x, y}), plane, min_cos);
    if (!h.ok()) return false;
    *p = h.point;
    return true;
  };
  for (int y = 0; y < mask.rows; y += stride)
    for (int x = 0; x < mask.cols; x += stride) {
      if (!mask.at<uint8_t>(y, x)) continue;
      ++report_.water_pixels_sampled;
      Eigen::Vector3d p, px, py;
      if (!hit(x, y, &p) || !hit(x + 1, y, &px) || !hit(x, y + 1, &py)) {
        ++report_.water_pixels_too_flat;
        continue;
      }
      const Eigen::Vector2d a = (px - p).head<2>(), b = (py - p).head<2>();
      footprints.push_back(std::sqrt(std::abs(a.x() * b.y() - a.y() * b.x())));
      lo = lo.cwiseMin(p.head<2>());
      hi = hi.cwiseMax(p.head<2>());
    }
  if (footprints.empty())
    ThrowInput("ortho: no water pixel sees the water plane steeper than {} deg from its normal (ortho.max_incidence_deg)",
               options.max_incidence_deg);
  std::sort(footprints.begin(), footprints.end());
  report_.footprint_median_m = QuantileOfSorted(footprints, 0.5);
  report_.footprint_p10_m = QuantileOfSorted(footprints, 0.1);
  report_.footprint_p90_m = QuantileOfSorted(footprints, 0.9);
  if (options.bounds.size() == 4) {
    lo = lo.cwiseMax(Eigen::Vector2d(options.bounds[0], options.bounds[1]));
    hi = hi.cwiseMin(Eigen::Vector2d(options.bounds[2], options.bounds[3]));
    if (!(hi.x() > lo.x() && hi.y() > lo.y()))
      ThrowInput("ortho: the bounds [{}, {}, {}, {}] do not overlap the water seen by the camera", options.bounds[0],
                 options.bounds[1], options.bounds[2], options.bounds[3]);
  }
  OrthoGrid& g = report_.grid;
  g.cell_size_m = options.cell_size_m > 0 ? options.cell_size_m : report_.footprint_median_m;
  g.z = water_level_m;
  g.x_min = std::floor(lo.x() / g.cell_size_m) * g.cell_size_m;
  g.y_max = std::ceil(hi.y() / g.cell_size_m) * g.cell_size_m;
  const double cols = std::ceil((hi.x() - g.x_min) / g.cell_size_m), rows = std::ceil((g.y_max - lo.y()) / g.cell_size_m);
  if (cols * rows > double(options.max_cells))
    ThrowInput("ortho: a {:.0f} x {:.0f} grid ({:.1f} M cells, {:.0f} x {:.0f} m at {:.4f} m) exceeds ortho.max_cells = "
               "{} ({:.1f} M): set ortho.cell_size_m to at least {:.4f} m, or ortho.bounds to the part that matters",
               cols, rows, cols * rows * 1e-6, hi.x() - g.x_min, g.y_max - lo.y(), g.cell_size_m, options.max_cells,
               options.max_cells * 1e-6, g.cell_size_m * std::sqrt(cols * rows / double(options.max_cells)) * 1.01);
  g.cols = std::max(1, int(cols));
  g.rows = std::max(1, int(rows));

  // Per-cell maps.
  map_x_.create(g.rows, g.cols, CV_32F);
  map_y_.create(g.rows, g.cols, CV_32F);
  ref_undistorted_.create(g.rows, g.cols, CV_64FC2);
  valid_ = cv::Mat::zeros(g.rows, g.cols, CV_8U);
  const Eigen::Matrix3d R = cam_from_world.R();
  const Eigen::Vector3d t = cam_from_world.translation;
  const Eigen::Vector3d centre = CameraCenterInWorld(cam_from_world);
  cv::parallel_for_(cv::Range(0, g.rows), [&](const cv::Range& range) {
    for (int r = range.start; r < range.end; ++r) {
      float* mx = map_x_.ptr<float>(r);
      float* my = map_y_.ptr<float>(r);
      cv::Vec2d* ru = ref_undistorted_.ptr<cv::Vec2d>(r);
      uint8_t* v = valid_.ptr<uint8_t>(r);
      for (int c = 0; c < g.cols; ++c) {
        mx[c] = my[c] = -1e4f;
        ru[c] = cv::Vec2d(-1e9, -1e9);
        const Eigen::Vector2d xy = g.CellCenter(c, r);
        const Eigen::Vector3d X(xy.x(), xy.y(), g.z);
        const Eigen::Vector3d pc = R * X + t;
        if (!(pc.z() > 0)) continue;
        const Eigen::Vector3d d = X - centre;
        if (std::abs(d.z()) / d.norm() < min_cos) continue;
        const Eigen::Vector2d n(pc.x() / pc.z(), pc.y() / pc.z());
        const Eigen::Vector2d px = camera.NormalizedToPixel(n);
        ru[c] = cv::Vec2d(camera.fx * n.x() + camera.skew * n.y() + camera.cx, camera.fy * n.y() + camera.cy);
        if (!camera.IsInImage(px, 0.5)) continue;
        mx[c] = float(px.x());
        my[c] = float(px.y());
        if (mask.at<uint8_t>(int(std::lround(px.y())), int(std::lround(px.x())))) v[c] = 255;
      }
    }
  });
  report_.cells_valid = cv::countNonZero(valid_);
  if (report_.cells_valid == 0) ThrowInput("ortho: no grid cell is water seen by the camera");
  cv::convertMaps(map_x_, map_y_, map_fast_, map_fast_frac_, CV_16SC2);
  // Water spans: bands of kBand rows, each from its first to its last water column.
  constexpr int kBand = 8;
  for (int r0 = 0; r0 < g.rows; r0 += kBand) {
    const int h = std::min(kBand, g.rows - r0);
    int c0 = g.cols, c1 = -1;
    for (int r = r0; r < r0 + h; ++r) {
      const uint8_t* v = valid_.ptr<uint8_t>(r);
      for (int c = 0; c < g.cols; ++c)
        if (v[c]) {
          c0 = std::min(c0, c);
          break;
        }
      for (int c = g.cols - 1; c >= 0; --c)
        if (v[c]) {
          c1 = std::max(c1, c);
          break;
        }
    }
    if (c1 >= c0) water_spans_.emplace_back(c0, r0, c1 - c0 + 1, h);
  }
}

int64_t Orthorectifier::water_span_cells() const {
  int64_t n = 0;
  for (const cv::Rect& r : water_spans_) n += r.area();
  return n;
}

void Orthorectifier::RectifyWater(const cv::Mat& frame, cv::Mat* ortho) const {
  const OrthoGrid& g = report_.grid;
  ortho->create(g.rows, g.cols, frame.type());
  ortho->setTo(cv::Scalar::all(0));
  cv::parallel_for_(cv::Range(0, int(water_spans_.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      const cv::Rect& r = water_spans_[size_t(i)];
      cv::Mat out = (*ortho)(r);
      cv::remap(frame, out, map_fast_(r), map_fast_frac_(r), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
      RM_CHECK(out.data == ortho->ptr(r.y, r.x));  // written in place
    }
  });
}

void Orthorectifier::RectifyWaterPacked(const cv::Mat& frame, uint8_t* packed) const {
  RM_CHECK(frame.type() == CV_8UC1);
  std::vector<int64_t> offset(water_spans_.size() + 1, 0);
  for (size_t i = 0; i < water_spans_.size(); ++i) offset[i + 1] = offset[i] + water_spans_[i].area();
  cv::parallel_for_(cv::Range(0, int(water_spans_.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      const cv::Rect& r = water_spans_[size_t(i)];
      cv::Mat out(r.height, r.width, CV_8U, packed + offset[size_t(i)]);
      cv::remap(frame, out, map_fast_(r), map_fast_frac_(r), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
      RM_CHECK(out.data == packed + offset[size_t(i)]);  // written in place
    }
  });
}

void Orthorectifier::PackWater(const cv::Mat& ortho, uint8_t* packed) const {
  RM_CHECK(ortho.type() == CV_8UC1 && ortho.rows == report_.grid.rows && ortho.cols == report_.grid.cols);
  for (const cv::Rect& r : water_spans_) {
    cv::Mat out(r.height, r.width, CV_8U, packed);
    ortho(r).copyTo(out);
    packed += r.area();
  }
}

void Orthorectifier::Remap(const cv::Mat& frame, const cv::Mat& map_x, const cv::Mat& map_y, cv::Mat* ortho) const {
  cv::remap(frame, *ortho, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
}

void Orthorectifier::Rectify(const cv::Mat& frame, cv::Mat* ortho) const {
  Remap(frame, map_fast_, map_fast_frac_, ortho);
}

void Orthorectifier::RectifyRegistered(const cv::Mat& frame, const Eigen::Matrix3d& ref_from_frame,
                                       cv::Mat* ortho) const {
  const Eigen::Matrix3d frame_from_ref = ref_from_frame.inverse();
  const OrthoGrid& g = report_.grid;
  cv::Mat mx(g.rows, g.cols, CV_32F), my(g.rows, g.cols, CV_32F);
  cv::parallel_for_(cv::Range(0, g.rows), [&](const cv::Range& range) {
    for (int r = range.start; r < range.end; ++r) {
      const cv::Vec2d* ru = ref_undistorted_.ptr<cv::Vec2d>(r);
      float* ox = mx.ptr<float>(r);
      float* oy = my.ptr<float>(r);
      for (int c = 0; c < g.cols; ++c) {
        ox[c] = oy[c] = -1e4f;
        if (ru[c][0] < -1e8) continue;
        const Eigen::Vector3d h = frame_from_ref * Eigen::Vector3d(ru[c][0], ru[c][1], 1.0);
        if (!(h.z() > 0)) continue;
        const Eigen::Vector2d px = UndistortedToPixel(camera_, h.head<2>() / h.z());
        if (!camera_.IsInImage(px, 0.5)) continue;
        ox[c] = float(px.x());
        oy[c] = float(px.y());
      }
    }
  });
  Remap(frame, mx, my, ortho);
}

void Orthorectifier::RectifyWithPose(const cv::Mat& frame, const Rigid3d& pose, cv::Mat* ortho) const {
  const OrthoGrid& g = report_.grid;
  const Eigen::Matrix3d R = pose.R();
  const Eigen::Vector3d t = pose.translation;
  cv::Mat mx(g.rows, g.cols, CV_32F), my(g.rows, g.cols, CV_32F);
  cv::parallel_for_(cv::Range(0, g.rows), [&](const cv::Range& range) {
    for (int r = range.start; r < range.end; ++r) {
      float* ox = mx.ptr<float>(r);
      float* oy = my.ptr<float>(r);
      for (int c = 0; c < g.cols; ++c) {
        ox[c] = oy[c] = -1e4f;
        const Eigen::Vector2d xy = g.CellCenter(c, r);
        const Eigen::Vector2d px = camera_.Project(R * Eigen::Vector3d(xy.x(), xy.y(), g.z) + t);
        if (!camera_.IsInImage(px, 0.5)) continue;
        ox[c] = float(px.x());
        oy[c] = float(px.y());
      }
    }
  });
  Remap(frame, mx, my, ortho);
}

bool Orthorectifier::WorldToPixel(const Eigen::Vector2d& xy, Eigen::Vector2d* pixel) const {
  *pixel = camera_.Project(cam_from_world_.Apply(Eigen::Vector3d(xy.x(), xy.y(), report_.grid.z)));
  return pixel->allFinite();
}

}  // namespace rivermetry
