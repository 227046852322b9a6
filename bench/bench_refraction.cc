// Benchmark of the refraction stage: points corrected per second for each method (target: a million
// two-ray points per second on 2 cores for the multimedia triangulation), the bed filters, peak memory.
//   bench_refraction [points=1000000] [filter_points=200000]
#include <algorithm>
#include <cstdio>
#include <ctime>
#include <cstdlib>
#include <random>
#include <thread>

#include <fmt/format.h>

#include "core/log.h"
#include "refraction/bed_filter.h"
#include "refraction/refraction_stage.h"
#include "testing/refraction_synthetic.h"

using namespace rivermetry;

int main(int argc, char** argv) {
  SetLogLevel(LogLevel::kWarning);
  const size_t n_points = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 1000000;
  const size_t n_filter = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 200000;
  const int hw = std::max(1u, std::thread::hardware_concurrency());
  const double W = 100.35;
  SurveyGridOptions g;
  g.center_xy = Eigen::Vector2d(412000, 5654000);
  g.ground_z_m = W;
  g.strips = 3;
  g.images_per_strip = 9;
  g.k1 = -0.03;  // distortion on: every pixel ray is undistorted iteratively
  const CameraSet cams(MakeSurveyGrid(g));
  const Plane water = Plane::Horizontal(W);
  RefractiveIndices ind;

  // Two-ray points: neighbouring images of the middle strip, bed 0.05-1.2 m deep.
  Timer gen;
  PointCloud cloud;
  cloud.Reserve(n_points);
  cloud.observations.reserve(n_points);
  std::vector<Eigen::Vector3d> truth;
  truth.reserve(n_points);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> ux(-8, 8), uy(-5, 5), ud(0.05, 1.2);
  std::normal_distribution<double> noise(0.0, 0.4);
  while (cloud.size() < n_points) {
    const Eigen::Vector3d p(g.center_xy.x() + ux(rng), g.center_xy.y() + uy(rng), W - ud(rng));
    const int a = 9 + 3, b = 9 + 5;  // image indices 12 and 14 (10 m baseline)
    std::vector<Observation> obs;
    for (int c : {a, b}) {
      Eigen::Vector2d px;
      if (!ProjectThroughSurface(cams.image(c).camera, cams.image(c).cam_from_world, p, water, ind, &px)) break;
      if (!cams.image(c).camera.IsInImage(px)) break;
      px += Eigen::Vector2d(noise(rng), noise(rng));
      obs.push_back({cams.image(c).image_id, static_cast<float>(px.x()), static_cast<float>(px.y())});
    }
    if (obs.size() != 2) continue;
    Eigen::Vector3d apparent;
    if (!TriangulateApparentPoint(obs.data(), 2, cams, &apparent) || apparent.z() >= W - 0.03) continue;
    cloud.xyz.push_back(apparent);
    cloud.observations.push_back(std::move(obs));
    truth.push_back(p);
  }
  std::printf("bench_refraction: %zu two-ray underwater points, %zu images (k1 = %.2f), generated in %.2f s, "
              "%d hardware threads\n", cloud.size(), cams.size(), g.k1, gen.Seconds(), hw);

  std::printf("Wall-clock rates depend on the machine's load (shared cores); 'points per CPU s' is the rate per busy\n"
              "core (process CPU time), so N free cores give about N times that.\n");
  std::printf("| method | threads | points | wall s | points/s (wall) | points per CPU s | median abs dz (m) |\n"
              "|---|---|---|---|---|---|---|\n");
  auto median_abs_dz = [&](const PointCloud& out) {
    std::vector<double> d;
    d.reserve(out.size());
    for (size_t i = 0; i < out.size(); ++i)
      if (out.classification[i] == static_cast<uint8_t>(PointClass::kUnderwater))
        d.push_back(std::abs(out.xyz[i].z() - truth[i].z()));
    if (d.empty()) return 0.0;
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    return d[d.size() / 2];
  };
  // Raw kernel: TriangulateMultimediaPoint over the cloud, one and all threads.
  for (int threads : {1, hw}) {
    std::vector<std::thread> pool;
    std::vector<size_t> ok(threads, 0);
    Timer t;
    const std::clock_t c0 = std::clock();
    for (int k = 0; k < threads; ++k) {
      pool.emplace_back([&, k]() {
        MultimediaScratch scratch;
        MultimediaOptions mo;
        for (size_t i = cloud.size() * k / threads; i < cloud.size() * (k + 1) / threads; ++i) {
          const auto& o = cloud.observations[i];
          ok[k] += TriangulateMultimediaPoint(o.data(), o.size(), cams, water, ind, mo, &scratch).ok();
        }
      });
    }
    for (auto& th : pool) th.join();
    const double s = t.Seconds(), cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
    size_t total = 0;
    for (size_t v : ok) total += v;
    std::printf("| multimedia kernel (TriangulateMultimediaPoint) | %d | %zu | %.3f | %.0f | %.0f | - |\n", threads,
                total, s, total / s, total / cpu);
  }
  // Ceres refinement through the interface (one thread, a subset).
  {
    const size_t n = std::min<size_t>(cloud.size(), 20000);
    MultimediaScratch scratch;
    MultimediaOptions mo;
    mo.refine_reprojection = true;
    size_t ok = 0;
    Timer t;
    const std::clock_t c0 = std::clock();
    for (size_t i = 0; i < n; ++i) {
      const auto& o = cloud.observations[i];
      ok += TriangulateMultimediaPoint(o.data(), o.size(), cams, water, ind, mo, &scratch).ok();
    }
    const double s = t.Seconds(), cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
    std::printf("| multimedia + Ceres refinement (refine_reprojection) | 1 | %zu | %.3f | %.0f | %.0f | - |\n", ok, s,
                ok / s, ok / cpu);
  }
  // Full stage (classification, attributes, statistics), no filters.
  RefractionOptions opt;
  opt.water_level_m = W;
  opt.filter = false;
  opt.keep_observations = false;
  for (RefractionMethod m : {RefractionMethod::kMultimedia, RefractionMethod::kAngle, RefractionMethod::kConstant}) {
    opt.method = m;
    for (int threads : {1, hw}) {
      opt.num_threads = threads;
      const size_t n = m == RefractionMethod::kAngle ? std::min<size_t>(cloud.size(), 200000) : cloud.size();
      PointCloud sub = cloud;
      if (n < sub.size()) {
        sub.xyz.resize(n);
        sub.observations.resize(n);
      }
      Timer t;
      const std::clock_t c0 = std::clock();
      const RefractionResult r = CorrectRefraction(sub, cams, opt);
      const double s = t.Seconds(), cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
      std::printf("| %s (CorrectRefraction; its correction loop %.0f points/s) | %d | %zu | %.3f | %.0f | %.0f | %.4f |\n",
                  ToString(m), r.report.points_per_second, threads, r.report.corrected, s, r.report.corrected / s,
                  r.report.corrected / cpu, median_abs_dz(r.cloud));
    }
  }

  // Filters on a dense bed: 1000 points per square metre with 5 mm noise.
  {
    PointCloud bed;
    std::uniform_real_distribution<double> fx(0, std::sqrt(n_filter / 1000.0)), fy(0, std::sqrt(n_filter / 1000.0));
    std::normal_distribution<double> fz(0.0, 0.005);
    for (size_t i = 0; i < n_filter; ++i) {
      const double x = fx(rng), y = fy(rng);
      bed.xyz.emplace_back(412000 + x, 5654000 + y, 99.0 + 0.1 * std::sin(x) + fz(rng));
    }
    std::vector<bool> sel(bed.size(), true);
    BedFilterOptions fo;
    fo.mls = false;
    PointCloud a = bed;
    std::vector<bool> sa = sel;
    std::clock_t c0 = std::clock();
    BedFilterReport rs = FilterBed(&a, &sa, fo);
    double cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
    std::printf("| filter: dedup + SOR (k = %d) | 1 | %zu | %.3f | %.0f | %.0f | removed %zu |\n", fo.sor_mean_k,
                rs.input, rs.seconds, rs.input / rs.seconds, rs.input / cpu, rs.sor_removed);
    fo.sor = false;
    fo.mls = true;
    for (int threads : {1, hw}) {
      fo.num_threads = threads;
      PointCloud b = bed;
      std::vector<bool> sb = sel;
      c0 = std::clock();
      BedFilterReport rm = FilterBed(&b, &sb, fo);
      cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
      std::printf("| filter: MLS (r = %.2f m, order %d) | %d | %zu | %.3f | %.0f | %.0f | shift median %.4f m |\n",
                  fo.mls_radius_m, fo.mls_polynomial_order, threads, rm.input, rm.seconds, rm.input / rm.seconds,
                  rm.input / cpu, rm.mls_median_shift_m);
    }
  }
  std::printf("peak memory: %.0f MiB\n", PeakMemoryMiB());
  return 0;
}
