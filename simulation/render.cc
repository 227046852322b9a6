#include "simulation/render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include <opencv2/core.hpp>

#include "core/constants.h"
#include "core/error.h"

namespace rivermetry {
namespace {


inline uint32_t Hash(int32_t x, int32_t y, uint32_t salt) {
  uint32_t h = uint32_t(x) * 0x8da6b343u ^ uint32_t(y) * 0xd8163841u ^ salt * 0xcb1ab31fu;
  h ^= h >> 16;
  h *= 0x7feb352du;
  h ^= h >> 15;
  h *= 0x846ca68bu;
  h ^= h >> 16;
  return h;
}
inline double Unit(uint32_t h) { return (h >> 8) * (1.0 / 16777216.0); }

inline double Smooth(double t) { return t * t * (3.0 - 2.0 * t); }

// Value noise in [-1, 1] on a lattice of spacing 1.
double ValueNoise(double x, double y, uint32_t salt) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int32_t ix = int32_t(fx), iy = int32_t(fy);
  const double tx = Smooth(x - fx), ty = Smooth(y - fy);
  const double a = Unit(Hash(ix, iy, salt)), b = Unit(Hash(ix + 1, iy, salt));
  const double c = Unit(Hash(ix, iy + 1, salt)), d = Unit(Hash(ix + 1, iy + 1, salt));
  return 2.0 * ((a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty) - 1.0;
}

// Fade factor for a texture feature of size `size_m` seen with sample footprint `footprint_m`.
inline double Lod(double size_m, double footprint_m) {
  const double r = size_m / (2.5 * footprint_m);
  return r >= 1.0 ? 1.0 : (r <= 0.5 ? 0.0 : Smooth((r - 0.5) / 0.5));
}

Eigen::Vector3d Mix(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double t) { return a + (b - a) * t; }

}  // namespace

void AppearanceOptions::Check() const {
  RM_CHECK_OPTION(target_half_size_m > 0 && target_half_size_m < 5, "target_half_size_m", target_half_size_m);
  RM_CHECK_OPTION(target_disc_radius_m > 0 && target_disc_radius_m < target_half_size_m, "target_disc_radius_m",
                  target_disc_radius_m);
  RM_CHECK_OPTION(water_attenuation_per_m.minCoeff() >= 0, "water_attenuation_per_m",
                  water_attenuation_per_m.minCoeff());
  RM_CHECK_OPTION(sun_elevation_deg > 0 && sun_elevation_deg <= 90, "sun_elevation_deg", sun_elevation_deg);
}

void RenderOptions::Check() const {
  RM_CHECK_OPTION(supersampling >= 1 && supersampling <= 8, "supersampling", supersampling);
  RM_CHECK_OPTION(threads >= 1 && threads <= 256, "threads", threads);
}

Appearance::Appearance(const VirtualRiver& river, const AppearanceOptions& options)
    : river_(river), options_(options) {
  options_.Check();
  for (const Gcp& g : river.Gcps()) targets_.push_back(g.point_in_world);
  const double az = options_.sun_azimuth_deg * kPi / 180.0, el = options_.sun_elevation_deg * kPi / 180.0;
  sun_dir_ = Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
}

double Appearance::Fbm(double x, double y, double footprint_m, uint32_t salt, double finest_m, int octaves) const {
  double sum = 0.0, amp = 1.0, norm = 0.0;
  double wl = finest_m * std::pow(2.0, octaves - 1);
  for (int o = 0; o < octaves; ++o, wl *= 0.5, amp *= 0.75) {
    const double lod = Lod(wl, footprint_m);
    norm += amp;
    if (lod <= 0.0) continue;
    sum += amp * lod * ValueNoise(x / wl + 17.3 * o, y / wl - 5.1 * o, salt + 101u * o);
  }
  return sum / norm;
}

// Random discs on a lattice of cells: returns coverage in [0, 1] and a per-disc tone in [0, 1].
double Appearance::Dots(double x, double y, double cell_m, double prob, double r_min, double r_max, uint32_t salt,
                        double footprint_m, double* tone) const {
  const double fx = std::floor(x / cell_m), fy = std::floor(y / cell_m);
  double cover = 0.0;
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      const int32_t cx = int32_t(fx) + dx, cy = int32_t(fy) + dy;
      const uint32_t h = Hash(cx, cy, salt);
      if (Unit(h) >= prob) continue;
      const uint32_t h2 = Hash(cx, cy, salt + 7u), h3 = Hash(cx, cy, salt + 13u);
      const double px = (cx + Unit(h2)) * cell_m, py = (cy + Unit(h3)) * cell_m;
      const double r = r_min + (r_max - r_min) * Unit(Hash(cx, cy, salt + 29u));
      const double lod = Lod(2.0 * r, footprint_m);
      if (lod <= 0) continue;
      const double dist = std::hypot(x - px, y - py);
      const double edge = std::max(0.25 * footprint_m, 0.004);
      const double c = lod * std::clamp((r - dist) / edge + 0.5, 0.0, 1.0);
      if (c > cover) {
        cover = c;
        *tone = Unit(Hash(cx, cy, salt + 31u));
      }
    }
  }
  return cover;
}

Eigen::Vector3d Appearance::SurfaceNormal(double easting, double northing, double z) const {
  const double e = 0.02;
  const double gx = (river_.BedElevation(easting + e, northing) - z) / e;
  const double gy = (river_.BedElevation(easting, northing + e) - z) / e;
  return Eigen::Vector3d(-gx, -gy, 1.0).normalized();
}

double Appearance::Shade(const Eigen::Vector3d& normal) const {
  return 0.35 + 0.65 * std::max(0.0, normal.dot(sun_dir_));
}

Eigen::Vector3d Appearance::SurfaceColour(double easting, double northing, double footprint_m) const {
  const double z = river_.BedElevation(easting, northing);
  return Albedo(easting, northing, z, footprint_m) * Shade(SurfaceNormal(easting, northing, z));
}

Eigen::Vector3d Appearance::Albedo(double easting, double northing, double z, double footprint_m) const {
  const SceneOptions& so = river_.options();
  const double x = easting - so.origin_easting_m, y = northing - so.origin_northing_m;
  const uint32_t salt = uint32_t(options_.seed * 2654435761u);
  const double level = river_.WaterLevel();
  const double shade = 1.0;
  // GCP targets (flat paint on the ground, axis-aligned squares with a disc centred on the point).
  for (const Eigen::Vector3d& t : targets_) {
    const double dx = easting - t.x(), dy = northing - t.y();
    const double hs = options_.target_half_size_m;
    if (std::abs(dx) < hs + footprint_m && std::abs(dy) < hs + footprint_m) {
      const double edge = std::max(0.5 * footprint_m, 0.003);
      const double in_sq = std::clamp((hs - std::max(std::abs(dx), std::abs(dy))) / edge + 0.5, 0.0, 1.0);
      const double in_disc =
          std::clamp((options_.target_disc_radius_m - std::hypot(dx, dy)) / edge + 0.5, 0.0, 1.0);
      if (in_sq > 0) {
        const Eigen::Vector3d paint = Mix(Eigen::Vector3d(0.03, 0.03, 0.03), Eigen::Vector3d(0.97, 0.97, 0.95), in_disc);
        // Targets are lit like the ground but with little shading so they stay high-contrast.
        const Eigen::Vector3d ground = 0.3 * Eigen::Vector3d::Ones();
        return Mix(ground, paint * (0.8 + 0.2 * shade), in_sq);
      }
    }
  }

  Eigen::Vector3d colour;
  // Material by the bed geometry (the channel bed lies below water_level_m, the banks above it): at another
  // stage (SceneOptions::stage_offset_m) exposed gravel stays gravel and flooded grass stays grass.
  if (z < so.water_level_m) {
    // Gravel bed: sand base, pebbles of two sizes.
    const double n1 = Fbm(x, y, footprint_m, salt + 1000u, 0.03, 7);
    colour = Mix(Eigen::Vector3d(0.62, 0.55, 0.42), Eigen::Vector3d(0.42, 0.40, 0.36), 0.5 + 0.5 * n1);
    double tone = 0;
    double c = Dots(x, y, 0.16, 0.55, 0.025, 0.07, salt + 2000u, footprint_m, &tone);
    if (c > 0) colour = Mix(colour, Mix(Eigen::Vector3d(0.30, 0.28, 0.26), Eigen::Vector3d(0.80, 0.76, 0.70), tone), c);
    c = Dots(x, y, 0.5, 0.35, 0.06, 0.16, salt + 3000u, footprint_m, &tone);
    if (c > 0) colour = Mix(colour, Mix(Eigen::Vector3d(0.25, 0.25, 0.27), Eigen::Vector3d(0.70, 0.66, 0.58), tone), c);
    colour *= 1.0 + 0.25 * Fbm(x, y, footprint_m, salt + 4000u, 0.012, 4);
  } else {
    // Banks: grass/soil/dry-grass mixture with stones and flowers.
    const double m1 = 0.5 + 0.5 * Fbm(x, y, footprint_m, salt + 5000u, 0.4, 5);
    const double m2 = 0.5 + 0.5 * Fbm(x, y, footprint_m, salt + 6000u, 0.25, 5);
    colour = Mix(Eigen::Vector3d(0.22, 0.40, 0.15), Eigen::Vector3d(0.50, 0.40, 0.26), Smooth(std::clamp(1.6 * m1 - 0.3, 0.0, 1.0)));
    colour = Mix(colour, Eigen::Vector3d(0.66, 0.62, 0.40), 0.5 * Smooth(std::clamp(2.0 * m2 - 1.0, 0.0, 1.0)));
    colour *= 1.0 + 0.45 * Fbm(x, y, footprint_m, salt + 7000u, 0.012, 7);
    double tone = 0;
    double c = Dots(x, y, 0.45, 0.45, 0.04, 0.12, salt + 8000u, footprint_m, &tone);
    if (c > 0) colour = Mix(colour, Mix(Eigen::Vector3d(0.12, 0.12, 0.10), Eigen::Vector3d(0.85, 0.84, 0.78), tone), c);
    c = Dots(x, y, 0.13, 0.30, 0.012, 0.035, salt + 9000u, footprint_m, &tone);
    if (c > 0) colour = Mix(colour, Mix(Eigen::Vector3d(0.15, 0.10, 0.30), Eigen::Vector3d(0.95, 0.85, 0.30), tone), c);
    // Wet soil near the water line.
    const double wet = std::clamp(1.0 - (z - level) / 0.08, 0.0, 1.0);
    colour = Mix(colour, colour.cwiseProduct(Eigen::Vector3d(0.55, 0.5, 0.45)), wet);
  }
  return colour;
}

Eigen::Vector3d Appearance::RayColour(const Ray& ray_in_world, const TerrainHit& hit, double footprint_per_m) const {
  if (!hit.hit) return HitColour(ray_in_world, hit, Eigen::Vector3d::Zero(), 0.0);
  const double footprint = std::max(1e-4, (hit.path_in_air_m + hit.path_in_water_m) * footprint_per_m);
  const Eigen::Vector3d& p = hit.point_in_world;
  return HitColour(ray_in_world, hit, Albedo(p.x(), p.y(), p.z(), footprint), Shade(SurfaceNormal(p.x(), p.y(), p.z())));
}

Eigen::Vector3d Appearance::HitColour(const Ray& ray_in_world, const TerrainHit& hit, const Eigen::Vector3d& albedo,
                                      double shade) const {
  if (!hit.hit) {
    const double up = std::clamp(ray_in_world.direction.z(), 0.0, 1.0);
    return Mix(options_.sky_colour, Eigen::Vector3d(0.45, 0.6, 0.85), up);
  }
  const Eigen::Vector3d ground = albedo * shade;
  if (!hit.underwater) return ground;
  // Light travels down through the depth and back up along the viewing path.
  const double depth = river_.WaterLevel() - hit.point_in_world.z();
  const double optical = std::max(0.0, depth) + hit.path_in_water_m;
  Eigen::Vector3d trans;
  for (int c = 0; c < 3; ++c) trans[c] = std::exp(-options_.water_attenuation_per_m[c] * optical);
  Eigen::Vector3d colour = ground.cwiseProduct(trans) + options_.water_colour.cwiseProduct(Eigen::Vector3d::Ones() - trans);
  // Schlick Fresnel reflection of the sky.
  const double cos_i = std::abs(ray_in_world.direction.z());
  const double r0 = std::pow((river_.RefractiveIndex() - 1.0) / (river_.RefractiveIndex() + 1.0), 2.0);
  const double fresnel = r0 + (1.0 - r0) * std::pow(1.0 - cos_i, 5.0);
  return colour * (1.0 - fresnel) + options_.sky_colour * fresnel;
}

namespace {

// Sub-pixel sample near a traced pixel-centre hit: the sub-ray is intersected with the tangent plane of
// the surface at the centre hit (after exact refraction at the water plane). Returns false when the
// approximation is not trustworthy (different medium, far from the surface); the caller then traces it.
bool TangentSample(const VirtualRiver& river, const Ray& ray, const TerrainHit& centre, const Eigen::Vector3d& normal,
                   double tolerance_m, TerrainHit* out) {
  const double level = river.WaterLevel();
  const Eigen::Vector3d& p = centre.point_in_world;
  *out = centre;
  if (!centre.underwater) {
    const double denom = normal.dot(ray.direction);
    if (denom > -1e-6) return false;
    const double t = normal.dot(p - ray.origin) / denom;
    if (t <= 0) return false;
    const Eigen::Vector3d q = ray.At(t);
    if (q.z() < level) return false;
    if (std::abs(q.z() - river.BedElevation(q.x(), q.y())) > tolerance_m) return false;
    out->point_in_world = q;
    out->path_in_air_m = t;
    return true;
  }
  if (ray.direction.z() >= -1e-9) return false;
  const double tw = (level - ray.origin.z()) / ray.direction.z();
  const Eigen::Vector3d entry = ray.At(tw);
  Eigen::Vector3d dw;
  if (!RefractDirection(ray.direction, Eigen::Vector3d::UnitZ(), 1.0, river.RefractiveIndex(), &dw)) return false;
  const double denom = normal.dot(dw);
  if (denom > -1e-6) return false;
  const double t = normal.dot(p - entry) / denom;
  if (t <= 0) return false;
  const Eigen::Vector3d q = entry + t * dw;
  if (q.z() >= level) return false;
  if (std::abs(q.z() - river.BedElevation(q.x(), q.y())) > tolerance_m) return false;
  out->point_in_world = q;
  out->water_entry_in_world = entry;
  out->direction_in_water = dw;
  out->path_in_air_m = tw;
  out->path_in_water_m = t;
  return true;
}

}  // namespace

void RenderView(const VirtualRiver& river, const Appearance& appearance, const Camera& camera,
                const Rigid3d& cam_from_world, const RenderOptions& options, cv::Mat* bgr, cv::Mat* first_surface_z) {
  options.Check();
  camera.Check();
  const int w = camera.width, h = camera.height, ss = options.supersampling;
  bgr->create(h, w, CV_8UC3);
  if (first_surface_z) first_surface_z->create(h, w, CV_64FC1);
  const Rigid3d world_from_cam = cam_from_world.Inverse();
  const Eigen::Vector3d center = world_from_cam.translation;
  const Eigen::Matrix3d R_wc = world_from_cam.R();
  // Sample footprint on the ground per metre of ray length (pixel pitch / focal length / samples).
  const double footprint_per_m = 1.0 / (std::sqrt(camera.fx * camera.fy) * ss);
  auto work = [&](int t) {
    for (int row = t; row < h; row += options.threads) {
      uint8_t* out = bgr->ptr<uint8_t>(row);
      for (int col = 0; col < w; ++col) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        // Pixel centre: full trace; sub-samples: tangent plane of the centre hit (traced when unsure).
        const Eigen::Vector2d xc = camera.PixelToNormalized(Eigen::Vector2d(col, row));
        const Ray centre_ray{center, (R_wc * Eigen::Vector3d(xc.x(), xc.y(), 1.0)).normalized()};
        const TerrainHit centre = river.IntersectRay(centre_ray, options.refract);
        Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
        double shade = 0.0;
        if (centre.hit) {
          const Eigen::Vector3d& p = centre.point_in_world;
          normal = appearance.SurfaceNormal(p.x(), p.y(), p.z());
          shade = appearance.Shade(normal);
        }
        const double pixel_footprint =
            centre.hit ? (centre.path_in_air_m + centre.path_in_water_m) * footprint_per_m * ss : 0.0;
        for (int sy = 0; sy < ss; ++sy) {
          for (int sx = 0; sx < ss; ++sx) {
            TerrainHit hit = centre;
            Ray ray = centre_ray;
            if (ss > 1) {
              const Eigen::Vector2d px(col + (sx + 0.5) / ss - 0.5, row + (sy + 0.5) / ss - 0.5);
              const Eigen::Vector2d xn = camera.PixelToNormalized(px);
              ray.direction = (R_wc * Eigen::Vector3d(xn.x(), xn.y(), 1.0)).normalized();
              if (!centre.hit || !TangentSample(river, ray, centre, normal, 0.05 * pixel_footprint + 1e-4, &hit)) {
                hit = river.IntersectRay(ray, options.refract);
                sum += appearance.RayColour(ray, hit, footprint_per_m);
                continue;
              }
            }
            if (!hit.hit) {
              sum += appearance.HitColour(ray, hit, Eigen::Vector3d::Zero(), 0.0);
              continue;
            }
            const Eigen::Vector3d& p = hit.point_in_world;
            const double footprint = std::max(1e-4, (hit.path_in_air_m + hit.path_in_water_m) * footprint_per_m);
            sum += appearance.HitColour(ray, hit, appearance.Albedo(p.x(), p.y(), p.z(), footprint), shade);
          }
        }
        sum /= double(ss * ss);
        for (int c = 0; c < 3; ++c) out[3 * col + 2 - c] = uint8_t(std::lround(255.0 * std::clamp(sum[c], 0.0, 1.0)));
        if (first_surface_z) {
          first_surface_z->at<double>(row, col) =
              !centre.hit ? std::numeric_limits<double>::quiet_NaN()
                          : (centre.underwater ? centre.water_entry_in_world.z() : centre.point_in_world.z());
        }
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < options.threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (auto& th : pool) th.join();
}

Rigid3d LookAt(const Eigen::Vector3d& center_in_world, const Eigen::Vector3d& target_in_world,
               const Eigen::Vector3d& up_in_world) {
  const Eigen::Vector3d z = (target_in_world - center_in_world).normalized();
  Eigen::Vector3d x = z.cross(up_in_world);  // camera x to the right, y down
  if (x.norm() < 1e-9) x = z.cross(Eigen::Vector3d::UnitY());
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R_cw;  // rows: camera axes in world
  R_cw.row(0) = x.transpose();
  R_cw.row(1) = y.transpose();
  R_cw.row(2) = z.transpose();
  return Rigid3d::FromMatrix(R_cw, -R_cw * center_in_world);
}

bool ProjectIntoImage(const Camera& camera, const Eigen::Vector3d& pc, double margin_px, Eigen::Vector2d* pixel) {
  if (!(pc.z() > 0)) return false;
  const Eigen::Vector2d px = camera.Project(pc);
  if (!camera.IsInImage(px, margin_px)) return false;
  const Eigen::Vector2d back = camera.PixelToNormalized(px);
  if ((back - Eigen::Vector2d(pc.x() / pc.z(), pc.y() / pc.z())).norm() > 1e-6) return false;
  *pixel = px;
  return true;
}

bool PointVisible(const VirtualRiver& river, const Camera& camera, const Rigid3d& cam_from_world,
                  const Eigen::Vector3d& point_in_world, double margin_px, double tolerance_m, Eigen::Vector2d* pixel) {
  Eigen::Vector2d px;
  if (!ProjectIntoImage(camera, cam_from_world.Apply(point_in_world), margin_px, &px)) return false;
  if (pixel) *pixel = px;
  const Eigen::Vector3d center = CameraCenterInWorld(cam_from_world);
  const TerrainHit hit = river.IntersectRay({center, (point_in_world - center).normalized()}, true);
  if (!hit.hit) return false;
  if ((hit.point_in_world - point_in_world).norm() < tolerance_m) return true;
  return hit.underwater && (hit.water_entry_in_world - point_in_world).norm() < tolerance_m;
}

}  // namespace rivermetry
