// A small synthetic survey for the sfm tests: cameras looking down on a ground surface with relief, tie
// points with tracks, GCPs with pixel observations. Exact truth in world (projected CRS) coordinates.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "core/camera.h"
#include "core/csv.h"
#include "core/geometry.h"
#include "sfm/colmap_model.h"

namespace rivermetry::testing {

struct SyntheticSurvey {
  Eigen::Vector3d offset{400000.0, 5600000.0, 100.0};
  Camera camera;
  std::vector<Rigid3d> cam_from_world;     // true poses (world)
  std::vector<std::string> names;
  std::vector<Eigen::Vector3d> points;     // true tie points (world)
  std::vector<Gcp> gcps;
  std::vector<ImageObservation> gcp_obs;
  ColmapModel model_true;                  // in world coordinates
};

inline double GroundZ(double x, double y) { return 0.8 * std::sin(x / 7.0) + 0.5 * std::cos(y / 5.0) + 0.02 * x; }

// Camera at `center` looking straight down (x of the image along world +x, y of the image along world -y).
inline Rigid3d NadirPose(const Eigen::Vector3d& center, double tilt_rad = 0.0) {
  Eigen::Matrix3d R;  // rows: camera axes in world
  R << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(tilt_rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d Rc = tilt * R;
  return Rigid3d::FromMatrix(Rc, -Rc * center);
}

// (Re)builds `model_true` and `gcp_obs` from the survey's camera, poses, names, points and GCPs: every point
// seen in two or more images becomes a track (observations with `pixel_noise` px Gaussian noise).
inline void BuildTrueModel(SyntheticSurvey* survey, double pixel_noise, std::mt19937* rng_ptr) {
  SyntheticSurvey& s = *survey;
  std::mt19937& rng = *rng_ptr;
  std::normal_distribution<double> noise(0.0, pixel_noise > 0 ? pixel_noise : 1.0);
  s.model_true = ColmapModel();
  s.gcp_obs.clear();
  ColmapModel& m = s.model_true;
  m.cameras[1] = ColmapCamera::FromCamera(s.camera, 1);
  for (size_t i = 0; i < s.cam_from_world.size(); ++i) {
    ColmapImage im;
    im.image_id = static_cast<uint32_t>(i + 1);
    im.camera_id = 1;
    im.name = s.names[i];
    im.SetCamFromWorld(s.cam_from_world[i]);
    m.images[im.image_id] = im;
  }
  for (size_t p = 0; p < s.points.size(); ++p) {
    ColmapPoint3D pt;
    pt.point3d_id = p + 1;
    pt.xyz = s.points[p];
    pt.r = 100;
    pt.g = 120;
    pt.b = 90;
    for (auto& [id, im] : m.images) {
      const Eigen::Vector2d px = s.camera.Project(im.CamFromWorld().Apply(s.points[p]));
      if (!px.allFinite() || !s.camera.IsInImage(px, 2.0)) continue;
      Eigen::Vector2d obs = px;
      if (pixel_noise > 0) obs += Eigen::Vector2d(noise(rng), noise(rng));
      ColmapPoint2D p2;
      p2.xy = PixelToKeypoint(obs);
      p2.point3d_id = static_cast<int64_t>(pt.point3d_id);
      pt.track.push_back({id, static_cast<uint32_t>(im.points2d.size())});
      im.points2d.push_back(p2);
    }
    if (pt.track.size() >= 2) {
      m.points3d[pt.point3d_id] = pt;
    } else {
      for (const auto& t : pt.track) m.images[t.image_id].points2d[t.point2d_idx].point3d_id = -1;
    }
  }
  for (const auto& g : s.gcps)
    for (const auto& [id, im] : m.images) {
      const Eigen::Vector2d px = s.camera.Project(im.CamFromWorld().Apply(g.point_in_world));
      if (!px.allFinite() || !s.camera.IsInImage(px, 2.0)) continue;
      Eigen::Vector2d obs = px;
      if (pixel_noise > 0) obs += Eigen::Vector2d(noise(rng), noise(rng)) * 0.5;
      s.gcp_obs.push_back({im.name, g.id, obs});
    }
}

// `image_scale` scales the 1000x750 camera (f = 850 px) for cheaper rendering.
inline SyntheticSurvey MakeSyntheticSurvey(int n_points = 600, double pixel_noise = 0.0, unsigned seed = 7,
                                           double image_scale = 1.0) {
  SyntheticSurvey s;
  s.camera.width = static_cast<int>(std::lround(1000 * image_scale));
  s.camera.height = static_cast<int>(std::lround(750 * image_scale));
  s.camera.fx = s.camera.fy = 850 * image_scale;
  s.camera.cx = (s.camera.width - 1) / 2.0;
  s.camera.cy = (s.camera.height - 1) / 2.0;
  s.camera.k1 = -0.05;
  s.camera.k2 = 0.01;
  std::mt19937 rng(seed);
  int k = 0;
  for (int iy = 0; iy < 3; ++iy)
    for (int ix = 0; ix < 4; ++ix) {
      const Eigen::Vector3d c(ix * 10.0, iy * 9.0, 40.0 + 0.7 * ((ix + iy) % 2));
      s.cam_from_world.push_back(NadirPose(c + s.offset, 0.05 * ((k % 3) - 1)));
      s.names.push_back("img_" + std::to_string(k++) + ".jpg");
    }
  std::uniform_real_distribution<double> ux(-12, 42), uy(-12, 30);
  for (int i = 0; i < n_points; ++i) {
    const double x = ux(rng), y = uy(rng);
    s.points.push_back(Eigen::Vector3d(x, y, GroundZ(x, y)) + s.offset);
  }
  const double gxy[][2] = {{-5, -5}, {35, -5}, {35, 24}, {-5, 24}, {15, 10}, {5, 18}, {28, 4}, {20, 20}, {0, 8}, {30, 15}};
  for (int i = 0; i < 10; ++i) {
    Gcp g;
    g.id = "G" + std::to_string(i + 1);
    g.point_in_world = Eigen::Vector3d(gxy[i][0], gxy[i][1], GroundZ(gxy[i][0], gxy[i][1])) + s.offset;
    g.sigma_xy_m = 0.005;
    g.sigma_z_m = 0.01;
    g.is_check = i >= 7;
    s.gcps.push_back(g);
  }
  BuildTrueModel(&s, pixel_noise, &rng);
  return s;
}

// The same model in an arbitrary SfM frame: model = model_from_world(world), poses and points.
inline ColmapModel ToArbitraryFrame(const ColmapModel& world_model, const Sim3d& model_from_world) {
  ColmapModel m = world_model;
  m.Transform(model_from_world);
  return m;
}

inline Sim3d SomeSimilarity(const Eigen::Vector3d& offset) {
  Sim3d s;
  s.scale = 0.137;
  s.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()));
  s.translation = Eigen::Vector3d(1.5, -2.0, 0.3) - s.scale * (s.rotation * offset);
  return s;
}

}  // namespace rivermetry::testing
