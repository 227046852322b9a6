#include "refraction/multimedia.h"

#include <algorithm>
#include <cmath>

#include <ceres/ceres.h>

#include "core/constants.h"
#include "core/error.h"

namespace rivermetry {

namespace {

// Reprojection residual of an underwater point through the flat surface into one image (pixels). The
// parameter is the offset from the closed-form point `reference`: numeric differentiation steps relative to
// the parameter's magnitude, which for projected-CRS coordinates (5.6e6 m) would be metres.
struct ThroughSurfaceResidual {
  const Camera* camera;
  const Rigid3d* cam_from_world;
  const Plane* plane;
  const RefractiveIndices* indices;
  Eigen::Vector2d observed;
  Eigen::Vector3d reference;
  bool operator()(const double* const offset, double* residual) const {
    Eigen::Vector2d px;
    const Eigen::Vector3d p = reference + Eigen::Vector3d(offset[0], offset[1], offset[2]);
    if (!ProjectThroughSurface(*camera, *cam_from_world, p, *plane, *indices, &px)) return false;
    residual[0] = px.x() - observed.x();
    residual[1] = px.y() - observed.y();
    return true;
  }
};

bool Refine(const CameraSet& cameras, const MultimediaScratch& s, const Plane& plane, const RefractiveIndices& ind,
            Eigen::Vector3d* point) {
  ceres::Problem::Options popt;
  popt.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(popt);
  const Eigen::Vector3d reference = *point;
  double p[3] = {0.0, 0.0, 0.0};
  for (size_t k = 0; k < s.image_indices.size(); ++k) {
    const RegisteredImage& im = cameras.image(s.image_indices[k]);
    auto* f = new ThroughSurfaceResidual{&im.camera, &im.cam_from_world, &plane, &ind, s.pixels[k], reference};
    problem.AddResidualBlock(new ceres::NumericDiffCostFunction<ThroughSurfaceResidual, ceres::CENTRAL, 2, 3>(f),
                             nullptr, p);
  }
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::DENSE_QR;
  opt.max_num_iterations = 20;
  opt.logging_type = ceres::SILENT;
  opt.minimizer_progress_to_stdout = false;
  opt.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);
  if (!summary.IsSolutionUsable()) return false;
  const Eigen::Vector3d refined = reference + Eigen::Vector3d(p[0], p[1], p[2]);
  if (!refined.allFinite() || !(plane.SignedDistance(refined) < 0)) return false;
  *point = refined;
  return true;
}
}  // namespace

void MultimediaOptions::Check() const {
  RM_CHECK_OPTION(max_incidence_deg > 0 && max_incidence_deg < 90, "max_incidence_deg", max_incidence_deg);
  RM_CHECK_OPTION(preferred_max_incidence_deg >= 0 && preferred_max_incidence_deg < 90, "preferred_max_incidence_deg",
                  preferred_max_incidence_deg);
  RM_CHECK_OPTION(min_rays >= 2, "min_rays", min_rays);
  RM_CHECK_OPTION(min_triangulation_angle_deg >= 0 && min_triangulation_angle_deg < 90, "min_triangulation_angle_deg",
                  min_triangulation_angle_deg);
  RM_CHECK_OPTION(std::isfinite(max_ray_distance_m) && max_ray_distance_m >= 0, "max_ray_distance_m",
                  max_ray_distance_m);
}

const char* ToString(MultimediaStatus s) {
  switch (s) {
    case MultimediaStatus::kCorrected: return "corrected";
    case MultimediaStatus::kNoObservations: return "no observations";
    case MultimediaStatus::kTooFewRays: return "too few usable rays";
    case MultimediaStatus::kDegenerate: return "triangulation angle too small";
    case MultimediaStatus::kAboveSurface: return "refracted rays meet above the water surface";
    case MultimediaStatus::kLargeResidual: return "ray distance above the limit";
  }
  return "?";
}

bool IntersectRaysLeastSquares(const std::vector<Ray>& rays, Eigen::Vector3d* point, double* rms) {
  if (rays.size() < 2) return false;
  // Origins relative to the first ray's origin: keeps projected-CRS coordinates exact.
  const Eigen::Vector3d ref = rays[0].origin;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Ray& r : rays) {
    const Eigen::Vector3d& d = r.direction;
    const Eigen::Vector3d o = r.origin - ref;
    // P = I - d d^T ;  A += P ; b += P o
    A.noalias() -= d * d.transpose();
    A.diagonal().array() += 1.0;
    b += o - d * d.dot(o);
  }
  const double det = A.determinant();
  const double scale = A.trace();
  if (!(std::abs(det) > 1e-14 * scale * scale * scale)) return false;
  const Eigen::Vector3d x = A.inverse() * b;
  if (!x.allFinite()) return false;
  *point = x + ref;
  if (rms) {
    double sum = 0;
    for (const Ray& r : rays) {
      const Eigen::Vector3d v = x - (r.origin - ref);
      sum += (v - r.direction * r.direction.dot(v)).squaredNorm();
    }
    *rms = std::sqrt(sum / rays.size());
  }
  return true;
}

MultimediaPoint TriangulateMultimediaPoint(const Observation* obs, size_t count, const CameraSet& cameras,
                                           const Plane& plane, const RefractiveIndices& indices,
                                           const MultimediaOptions& options, MultimediaScratch* s) {
  MultimediaPoint out;
  if (count == 0) return out;
  s->rays.clear();
  s->incidence_rad.clear();
  s->image_indices.clear();
  s->pixels.clear();
  const double max_incidence_rad = options.max_incidence_deg * kDegToRad;
  for (size_t k = 0; k < count; ++k) {
    const int index = cameras.IndexOf(obs[k].image_id);
    if (index < 0) {
      ++out.rejected_unknown_image;
      continue;
    }
    const Eigen::Vector2d pixel(obs[k].x, obs[k].y);
    if (!pixel.allFinite()) {
      ++out.rejected_other;
      continue;
    }
    const Ray air = cameras.PixelRay(index, pixel);
    const UnderwaterRay uw = RefractRayAtSurface(air, plane, indices, max_incidence_rad);
    if (!uw.ok()) {
      if (uw.status == SurfaceRayStatus::kGrazing) ++out.rejected_grazing; else ++out.rejected_other;
      continue;
    }
    s->rays.push_back(uw.ray_in_world);
    s->incidence_rad.push_back(uw.incidence_angle_rad);
    s->image_indices.push_back(index);
    s->pixels.push_back(pixel);
  }
  if (options.preferred_max_incidence_deg > 0) {
    const double preferred_rad = options.preferred_max_incidence_deg * kDegToRad;
    const int near_vertical = static_cast<int>(std::count_if(s->incidence_rad.begin(), s->incidence_rad.end(),
                                                             [&](double a) { return a <= preferred_rad; }));
    if (near_vertical >= options.min_rays && near_vertical < static_cast<int>(s->rays.size())) {
      size_t w = 0;
      for (size_t k = 0; k < s->rays.size(); ++k) {
        if (s->incidence_rad[k] > preferred_rad) continue;
        s->rays[w] = s->rays[k];
        s->incidence_rad[w] = s->incidence_rad[k];
        s->image_indices[w] = s->image_indices[k];
        s->pixels[w] = s->pixels[k];
        ++w;
      }
      out.dropped_oblique = static_cast<int>(s->rays.size() - w);
      s->rays.resize(w);
      s->incidence_rad.resize(w);
      s->image_indices.resize(w);
      s->pixels.resize(w);
    }
  }
  out.ray_count = static_cast<int>(s->rays.size());
  if (out.ray_count < options.min_rays) {
    out.status = MultimediaStatus::kTooFewRays;
    return out;
  }
  if (options.min_triangulation_angle_deg > 0) {
    const double min_cos = std::cos(options.min_triangulation_angle_deg * kDegToRad);
    bool wide = false;
    for (size_t k = 1; k < s->rays.size() && !wide; ++k) wide = s->rays[0].direction.dot(s->rays[k].direction) <= min_cos;
    if (!wide) {
      out.status = MultimediaStatus::kDegenerate;
      return out;
    }
  }
  Eigen::Vector3d point;
  if (!IntersectRaysLeastSquares(s->rays, &point, &out.rms_ray_distance_m)) {
    out.status = MultimediaStatus::kDegenerate;
    return out;
  }
  if (!(plane.SignedDistance(point) < 0)) {
    out.status = MultimediaStatus::kAboveSurface;
    out.point_in_world = point;
    return out;
  }
  if (options.refine_reprojection) {
    Eigen::Vector3d refined = point;
    if (Refine(cameras, *s, plane, indices, &refined)) {
      point = refined;
      double sum = 0;
      for (const Ray& r : s->rays) {
        const Eigen::Vector3d v = point - r.origin;
        sum += (v - r.direction * r.direction.dot(v)).squaredNorm();
      }
      out.rms_ray_distance_m = std::sqrt(sum / s->rays.size());
    }
  }
  out.point_in_world = point;
  if (options.max_ray_distance_m > 0 && out.rms_ray_distance_m > options.max_ray_distance_m) {
    out.status = MultimediaStatus::kLargeResidual;
    return out;
  }
  if (options.refine_reprojection || options.compute_reprojection_error) {
    double sum = 0;
    int n = 0;
    for (size_t k = 0; k < s->image_indices.size(); ++k) {
      const RegisteredImage& im = cameras.image(s->image_indices[k]);
      Eigen::Vector2d px;
      if (ProjectThroughSurface(im.camera, im.cam_from_world, point, plane, indices, &px)) {
        sum += (px - s->pixels[k]).squaredNorm();
        ++n;
      }
    }
    if (n > 0) out.reprojection_rms_px = std::sqrt(sum / n);
  }
  out.status = MultimediaStatus::kCorrected;
  return out;
}

bool TriangulateApparentPoint(const Observation* obs, size_t count, const CameraSet& cameras, Eigen::Vector3d* point,
                              double* rms) {
  std::vector<Ray> rays;
  rays.reserve(count);
  for (size_t k = 0; k < count; ++k) {
    const int index = cameras.IndexOf(obs[k].image_id);
    if (index < 0) continue;
    const Eigen::Vector2d pixel(obs[k].x, obs[k].y);
    if (!pixel.allFinite()) continue;
    rays.push_back(cameras.PixelRay(index, pixel));
  }
  return IntersectRaysLeastSquares(rays, point, rms);
}

double ReprojectionRmsThroughSurface(const Eigen::Vector3d& point, const Observation* obs, size_t count,
                                     const CameraSet& cameras, const Plane& plane, const RefractiveIndices& indices) {
  double sum = 0;
  int n = 0;
  for (size_t k = 0; k < count; ++k) {
    const int index = cameras.IndexOf(obs[k].image_id);
    if (index < 0) continue;
    const RegisteredImage& im = cameras.image(index);
    Eigen::Vector2d px;
    if (!ProjectThroughSurface(im.camera, im.cam_from_world, point, plane, indices, &px)) continue;
    sum += (px - Eigen::Vector2d(obs[k].x, obs[k].y)).squaredNorm();
    ++n;
  }
  return n > 0 ? std::sqrt(sum / n) : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace rivermetry
