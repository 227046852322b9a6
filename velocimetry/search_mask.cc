#include "velocimetry/search_mask.h"

#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/csv.h"
#include "core/error.h"

namespace rivermetry {

void SearchMaskOptions::Check() const {
  RM_CHECK_OPTION(std::isfinite(water_level_m), "mask.water_level_m", water_level_m);
  RM_CHECK_OPTION(std::isfinite(buffer_m) && buffer_m >= 0, "mask.buffer_m", buffer_m);
  RM_CHECK_OPTION(point_radius_px >= 1, "mask.point_radius_px", point_radius_px);
  RM_CHECK_OPTION(closing_px >= 0, "mask.closing_px", closing_px);
  RM_CHECK_OPTION(erode_px >= 0, "mask.erode_px", erode_px);
}

namespace {

bool ProjectPoint(const Camera& camera, const Rigid3d& cam_from_world, const Eigen::Vector3d& x, cv::Point* out) {
  const Eigen::Vector3d pc = cam_from_world.Apply(x);
  if (!(pc.z() > 1e-6)) return false;
  const Eigen::Vector2d p = camera.Project(pc);
  if (!p.allFinite() || std::abs(p.x()) > 1e6 || std::abs(p.y()) > 1e6) return false;
  *out = cv::Point(int(std::lround(p.x())), int(std::lround(p.y())));
  return true;
}

cv::Mat Finish(cv::Mat mask, const SearchMaskOptions& o, SearchMaskReport* rep) {
  if (o.closing_px > 0)
    cv::morphologyEx(mask, mask, cv::MORPH_CLOSE,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * o.closing_px + 1, 2 * o.closing_px + 1)));
  if (o.largest_contour_only) {
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    if (!contours.empty()) {
      size_t best = 0;
      double best_area = -1;
      for (size_t i = 0; i < contours.size(); ++i) {
        const double a = cv::contourArea(contours[i]);
        if (a > best_area) {
          best_area = a;
          best = i;
        }
      }
      cv::Mat largest(mask.size(), CV_8U, cv::Scalar(0));
      cv::drawContours(largest, contours, int(best), cv::Scalar(255), cv::FILLED);
      mask = largest & mask;
      // Holes inside the largest contour (e.g. unmodelled spots) stay water: fill them back.
      cv::drawContours(mask, contours, int(best), cv::Scalar(255), cv::FILLED);
    }
  }
  if (o.erode_px > 0)
    cv::erode(mask, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * o.erode_px + 1, 2 * o.erode_px + 1)));
  if (rep) {
    rep->mask_pixels = cv::countNonZero(mask);
    rep->mask_fraction = double(rep->mask_pixels) / double(mask.total());
    rep->bounding_box = rep->mask_pixels > 0 ? cv::boundingRect(mask) : cv::Rect();
  }
  return mask;
}

}  // namespace

cv::Mat MaskFromMesh(const Camera& camera, const Rigid3d& cam_from_world, const TriangleMesh& mesh,
                     const SearchMaskOptions& options, SearchMaskReport* report) {
  options.Check();
  mesh.Check("mask mesh");
  SearchMaskReport rep;
  rep.source = "mesh";
  cv::Mat mask(camera.height, camera.width, CV_8U, cv::Scalar(0));
  const double level = options.water_level_m - options.buffer_m;
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d& a = mesh.vertices[f(0)];
    const Eigen::Vector3d& b = mesh.vertices[f(1)];
    const Eigen::Vector3d& c = mesh.vertices[f(2)];
    if (!(a.z() < level && b.z() < level && c.z() < level)) continue;
    // The water surface above the triangle is what the camera sees: project at the water level.
    cv::Point p[3];
    bool ok = true;
    const Eigen::Vector3d v[3] = {a, b, c};
    for (int k = 0; k < 3 && ok; ++k)
      ok = ProjectPoint(camera, cam_from_world, Eigen::Vector3d(v[k].x(), v[k].y(), options.water_level_m), &p[k]);
    if (!ok) {
      ++rep.elements_behind;
      continue;
    }
    cv::fillConvexPoly(mask, p, 3, cv::Scalar(255));
    ++rep.elements_used;
  }
  mask = Finish(mask, options, &rep);
  if (report) *report = rep;
  return mask;
}

cv::Mat MaskFromCloud(const Camera& camera, const Rigid3d& cam_from_world, const PointCloud& cloud,
                      const SearchMaskOptions& options, SearchMaskReport* report) {
  options.Check();
  cloud.CheckFinite("mask cloud");
  SearchMaskReport rep;
  rep.source = "cloud";
  cv::Mat mask(camera.height, camera.width, CV_8U, cv::Scalar(0));
  const double level = options.water_level_m - options.buffer_m;
  for (const auto& x : cloud.xyz) {
    if (!(x.z() < level)) continue;
    cv::Point p;
    if (!ProjectPoint(camera, cam_from_world, Eigen::Vector3d(x.x(), x.y(), options.water_level_m), &p)) {
      ++rep.elements_behind;
      continue;
    }
    if (p.x < -options.point_radius_px || p.y < -options.point_radius_px ||
        p.x >= camera.width + options.point_radius_px || p.y >= camera.height + options.point_radius_px)
      continue;
    cv::circle(mask, p, options.point_radius_px, cv::Scalar(255), cv::FILLED);
    ++rep.elements_used;
  }
  mask = Finish(mask, options, &rep);
  if (report) *report = rep;
  return mask;
}

cv::Mat MaskFromWaterPolygon(const Camera& camera, const Rigid3d& cam_from_world,
                             const std::vector<Eigen::Vector2d>& polygon, const SearchMaskOptions& options,
                             SearchMaskReport* report) {
  options.Check();
  if (polygon.size() < 3) ThrowInput("water polygon: {} vertices given, at least 3 are needed", polygon.size());
  SearchMaskReport rep;
  rep.source = "polygon";
  std::vector<cv::Point> outline;
  const int kSteps = 64;  // densify: straight world edges are curved in a distorted image
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[(i + 1) % polygon.size()];
    for (int s = 0; s < kSteps; ++s) {
      const Eigen::Vector2d q = a + (b - a) * (double(s) / kSteps);
      cv::Point p;
      if (ProjectPoint(camera, cam_from_world, Eigen::Vector3d(q.x(), q.y(), options.water_level_m), &p)) {
        outline.push_back(p);
        ++rep.elements_used;
      } else {
        ++rep.elements_behind;
      }
    }
  }
  if (rep.elements_behind > 0)
    ThrowInput("water polygon: {} of {} outline samples lie behind the camera; clip the polygon to the view",
               rep.elements_behind, rep.elements_behind + rep.elements_used);
  cv::Mat mask(camera.height, camera.width, CV_8U, cv::Scalar(0));
  std::vector<std::vector<cv::Point>> polys = {outline};
  cv::fillPoly(mask, polys, cv::Scalar(255));
  SearchMaskOptions o = options;
  o.closing_px = 0;
  mask = Finish(mask, o, &rep);
  if (report) *report = rep;
  return mask;
}

cv::Mat ReadMaskImage(const std::string& path, int width, int height, SearchMaskReport* report) {
  cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (m.empty()) ThrowInput("{}: cannot read the mask image", path);
  if (m.cols != width || m.rows != height)
    ThrowInput("{}: mask size {}x{} differs from the frame size {}x{}", path, m.cols, m.rows, width, height);
  cv::Mat mask = m > 0;
  if (report) {
    report->source = "image";
    report->mask_pixels = cv::countNonZero(mask);
    report->mask_fraction = double(report->mask_pixels) / double(mask.total());
    report->bounding_box = report->mask_pixels > 0 ? cv::boundingRect(mask) : cv::Rect();
  }
  return mask;
}

std::vector<Eigen::Vector2d> ReadPolygonCsv(const std::string& path) {
  const CsvTable t = CsvTable::Read(path);
  const int cx = t.Column("X"), cy = t.Column("Y");
  std::vector<Eigen::Vector2d> out;
  for (size_t r = 0; r < t.rows(); ++r) out.emplace_back(t.Number(r, cx), t.Number(r, cy));
  return out;
}

void RequireNonEmptyMask(const cv::Mat& mask, const std::string& what) {
  if (mask.empty() || cv::countNonZero(mask) == 0)
    ThrowInput("{}: the search mask is empty (no water pixel in the view; check the pose, the water level and the "
               "surface model)",
               what);
}

}  // namespace rivermetry
