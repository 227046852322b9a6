#include "apps/demo.h"

#include <algorithm>
#include <filesystem>

#include "apps/project.h"
#include "apps/report.h"
#include "apps/run_project.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/profile.h"
#include "core/svg_plot.h"
#include "simulation/scene.h"
#include "simulation/survey.h"

namespace fs = std::filesystem;

namespace rivermetry {

std::string WriteVirtualRiverProject(const std::string& survey_dir, const std::string& run_dir) {
  const Json truth = LoadJsonFile(JoinPath(survey_dir, "truth/truth.json"));
  // Section lines as a user draws them in QGIS: a GeoJSON FeatureCollection of LineStrings.
  Json fc;
  fc["type"] = "FeatureCollection";
  fc["crs"] = {{"type", "name"}, {"properties", {{"name", "urn:ogc:def:crs:EPSG::" + truth.value("crs", std::string("EPSG:32633")).substr(5)}}}};
  fc["features"] = Json::array();
  for (const auto& s : truth["sections"])
    fc["features"].push_back({{"type", "Feature"},
                              {"properties", {{"name", s["id"]}}},
                              {"geometry", {{"type", "LineString"}, {"coordinates", {s["a"], s["b"]}}}}});
  WriteJsonFile(JoinPath(survey_dir, "sections.geojson"), fc);
  std::string y = fmt::format(
      "# rivermetry project for the virtual river (written by `rivermetry demo`; see examples/project.yaml)\n"
      "project:\n  name: virtual river ({} preset, seed {})\n  crs: {}\n  output_dir: {}\n"
      "inputs:\n  photos: photos\n  camera: cameras/survey_camera.yaml\n  gcps: gcps.csv\n"
      "  gcp_observations: gcp_observations.csv\n  waterline_observations: waterline_observations.csv\n"
      "  sections: sections.geojson\n  videos:\n",
      truth.value("preset", std::string("?")), truth.value("seed", 0), truth.value("crs", std::string("EPSG:32633")),
      fs::relative(fs::absolute(run_dir), fs::absolute(survey_dir)).string());
  for (const auto& v : truth["videos"]) {
    y += fmt::format("    - name: {}\n      file: {}\n      camera: {}\n      gcp_observations: {}\n", v["name"].get<std::string>(),
                     v["video"].get<std::string>(), v["camera_file"].get<std::string>(),
                     v["gcp_observations"].get<std::string>());
    if (v.value("jittered", false)) y += "      moving: true\n";
  }
  // A DEM cell a few times the dense point spacing, gaps bridged up to 1 m (each filled cell is flagged).
  // The photos are taken strip by strip: sequential matching (measured: 34/34 registered on the reach preset)
  // instead of exhaustive (561 pairs for 34 photos, about 10 min of CPU matching on 2 cores). SIFT from the
  // image's own size with one orientation per keypoint: extraction ~3x and matching ~2.5x faster than
  // COLMAP's defaults, check points and dense cloud as accurate (docs/sfm.md, "Survey scale").
  y += "sfm:\n  colmap:\n    matcher: sequential\n    max_num_features: 2500\n    sift_first_octave: 0\n"
       "    sift_max_orientations: 1\n";
  y += "surface:\n  dem:\n    cell_size_m: 0.2\n    max_gap_fill_m: 1.0\n";
  const std::string path = JoinPath(survey_dir, "project.yaml");
  WriteFileAtomic(path, y);
  return path;
}

namespace {
VirtualRiver TrueRiver(const Json& truth) {
  SurveyOptions so = SurveyPreset(truth.value("preset", std::string("small")));
  so.seed = truth.value("seed", 1);
  so.scene.seed = so.seed;
  return VirtualRiver(so.scene);
}
}  // namespace

Json CompareWithTruth(const std::string& survey_dir, const Json& s, std::string* text) {
  const Json truth = LoadJsonFile(JoinPath(survey_dir, "truth/truth.json"));
  Json rows = Json::array();
  auto row = [&](const std::string& q, double m, double t, const std::string& err) {
    rows.push_back({{"quantity", q}, {"measured", m}, {"true", t}, {"error", err}});
  };
  const double wl_true = truth["water_level_m"];
  const double wl = s["water_level"].value("water_level_m", std::nan(""));
  row("water level (m)", wl, wl_true, fmt::format("{:+.1f} cm", 100 * (wl - wl_true)));
  for (const auto& ts : truth["sections"]) {
    const std::string id = ts["id"];
    for (const auto& ms : s["sections"]) {
      if (ms.value("id", "") != id) continue;
      if (ms.contains("geometry")) {
        const double a = ms["geometry"].value("wetted_area_m2", std::nan("")), at = ts["wetted_area_m2"];
        row(id + " wetted area (m²)", a, at, fmt::format("{:+.1f} %", 100 * (a - at) / at));
        const double w = ms["geometry"].value("top_width_m", std::nan("")), wt = ts["top_width_m"];
        row(id + " top width (m)", w, wt, fmt::format("{:+.1f} cm", 100 * (w - wt)));
      }
      if (ms.contains("discharge")) {
        const double q = ms["discharge"].value("discharge_m3s", std::nan("")), qt = ts["discharge_m3s"];
        const Json iv = ms["discharge"]["uncertainty"].value("interval_95_m3s", Json());
        std::string in95;
        if (iv.is_array() && iv.size() == 2)
          in95 = (qt >= iv[0].get<double>() && qt <= iv[1].get<double>()) ? ", truth inside the 95 % interval"
                                                                           : ", truth OUTSIDE the 95 % interval";
        row(id + " discharge (m³/s)", q, qt, fmt::format("{:+.1f} %{}", 100 * (q - qt) / qt, in95));
      }
    }
  }
  // Mean surface speed: the filtered tracks against the true field at the same positions.
  const std::string run_dir = fs::path(s.value("project_file", "")).parent_path().string();
  (void)run_dir;
  const std::string vel = s.value("velocities_csv", "");
  if (!vel.empty() && FileExists(vel)) {
    const VirtualRiver river = TrueRiver(truth);
    const CsvTable t = CsvTable::Read(vel);
    const int x = t.Column("X"), y = t.Column("Y"), sp = t.Column("speed_m_s"), status = t.Find("status");
    double sm = 0, st = 0;
    size_t n = 0;
    for (size_t r = 0; r < t.rows(); ++r) {
      if (status >= 0 && t.Cell(r, status) != "kept") continue;  // rejected by the track filters
      sm += t.Number(r, sp);
      st += river.SurfaceVelocity(t.Number(r, x), t.Number(r, y)).norm();
      ++n;
    }
    if (n > 0) {
      sm /= n;
      st /= n;
      row(fmt::format("mean surface speed at {} track positions (m/s)", n), sm, st,
          fmt::format("{:+.1f} %", 100 * (sm - st) / st));
    }
    // Per video: each kept track's speed against the true field at its position (the PTV issue's measure).
    std::vector<fs::path> views;
    for (const auto& entry : fs::directory_iterator(fs::path(vel).parent_path()))
      if (entry.is_directory() && FileExists((entry.path() / "velocities.csv").string())) views.push_back(entry.path());
    std::sort(views.begin(), views.end());
    for (const fs::path& view : views) {
      const std::string per_view = (view / "velocities.csv").string();
      const CsvTable v = CsvTable::Read(per_view);
      const int vx = v.Column("X"), vy = v.Column("Y"), vs = v.Column("speed_m_s"), vst = v.Find("status");
      std::vector<double> rel;
      for (size_t r = 0; r < v.rows(); ++r) {
        if (vst >= 0 && v.Cell(r, vst) != "kept") continue;
        const double truth_speed = river.SurfaceVelocity(v.Number(r, vx), v.Number(r, vy)).norm();
        if (truth_speed > 1e-6) rel.push_back(std::abs(v.Number(r, vs) - truth_speed) / truth_speed);
      }
      if (rel.empty()) continue;
      std::sort(rel.begin(), rel.end());
      const double med = rel[rel.size() / 2], p90 = rel[size_t(0.9 * (rel.size() - 1))];
      row(fmt::format("{} video: median |speed error| of {} tracks", view.filename().string(), rel.size()),
          med, 0.0, fmt::format("{:.1f} %, p90 {:.1f} %", 100 * med, 100 * p90));
    }
  }
  if (s.contains("discharge_m3s")) {
    const double q = s["discharge_m3s"]["mean_over_sections"], qt = truth["discharge_m3s"];
    row("discharge, mean over sections (m³/s)", q, qt, fmt::format("{:+.1f} %", 100 * (q - qt) / qt));
  }
  Json out;
  out["rows"] = rows;
  out["velocity_coefficient_true"] = truth.value("velocity_coefficient", Json());
  if (text) {
    *text = "\nvirtual river: measured against the exact truth\n";
    for (const auto& r : rows)
      *text += fmt::format("  {:<58} {:>10.4f} {:>10.4f}   {}\n", r["quantity"].get<std::string>(),
                           r["measured"].get<double>(), r["true"].get<double>(), r["error"].get<std::string>());
  }
  return out;
}

Json WriteTrueSectionFigures(const std::string& survey_dir, const std::string& run_dir) {
  const Json truth = LoadJsonFile(JoinPath(survey_dir, "truth/truth.json"));
  const VirtualRiver river = TrueRiver(truth);
  const double level_true = truth["water_level_m"];
  const std::string sections_json = JoinPath(run_dir, "sections/sections.json");
  Json out = Json::object();
  if (!FileExists(sections_json)) return out;
  const Json sj = LoadJsonFile(sections_json);
  const std::string dir = JoinPath(run_dir, "report/truth");
  EnsureDirectory(dir);
  const double level = sj.value("water_level_m", level_true);
  for (const auto& s : sj.value("sections", Json::array())) {
    const std::string id = s.value("name", "");
    if (!s.contains("profile_csv")) continue;
    const std::string csv = JoinPath(JoinPath(run_dir, "sections"), s["profile_csv"].get<std::string>());
    if (!FileExists(csv)) continue;
    const ProfileTable prof = ReadProfileTable(csv);
    std::vector<double> st, zm, zt;
    double ss = 0;
    int n = 0;
    for (const auto& pt : prof.Select("").points) {
      const Eigen::Vector3d& w = pt.point_in_world;
      st.push_back(pt.station_m);
      zm.push_back(w.z());
      zt.push_back(river.BedElevation(w.x(), w.y()));
      if (zt.back() < level_true) ss += (zm.back() - zt.back()) * (zm.back() - zt.back()), ++n;
    }
    Json e = {{"bed_points", n}, {"bed_rms_m", n > 0 ? Json(std::sqrt(ss / n)) : Json()}};
    SvgPlot bed(fmt::format("Section {}: measured profile against the true bed", id), "station (m)", "elevation (m)");
    bed.AddLine(st, zt, "#444444", 2.0, "true bed (virtual river)");
    bed.AddLine(st, zm, "#8c564b", 1.5, "measured (surface mesh)", true);
    if (!st.empty()) {
      bed.AddLine({st.front(), st.back()}, {level_true, level_true}, "#1f77b4", 1.0, "true water level");
      bed.AddLine({st.front(), st.back()}, {level, level}, "#17becf", 1.0, fmt::format("measured water level {:.3f} m", level),
                  true);
    }
    bed.Save(JoinPath(dir, id + "_profile.svg"), 900, 360);
    // Velocity normal to the section at the discharge stations.
    const std::string stations = JoinPath(run_dir, "discharge/" + id + "/stations.csv");
    const std::string dj = JoinPath(run_dir, "discharge/" + id + "/discharge.json");
    if (FileExists(stations) && FileExists(dj)) {
      const Json d = LoadJsonFile(dj);
      const Json nj = d.value("flow_normal_in_world", Json());
      if (nj.is_array() && nj.size() >= 2) {
        const Eigen::Vector2d normal(nj[0].get<double>(), nj[1].get<double>());
        const CsvTable t = CsvTable::Read(stations);
        const int cs = t.Column("station_m"), cx = t.Column("x"), cy = t.Column("y"), cv = t.Column("surface_velocity_m_s"),
                  ctr = t.Column("tracks");
        std::vector<double> sm, vm, sf, vf, stt, vt;
        double sv = 0;
        int nv = 0;
        for (size_t r = 0; r < t.rows(); ++r) {
          const double vtrue = river.SurfaceVelocity(t.Number(r, cx), t.Number(r, cy)).dot(normal);
          stt.push_back(t.Number(r, cs));
          vt.push_back(vtrue);
          if (t.Number(r, ctr) > 0) {
            sm.push_back(t.Number(r, cs));
            vm.push_back(t.Number(r, cv));
            sv += (vm.back() - vtrue) * (vm.back() - vtrue);
            ++nv;
          } else {
            sf.push_back(t.Number(r, cs));
            vf.push_back(t.Number(r, cv));
          }
        }
        e["stations"] = nv;
        e["velocity_rms_m_s"] = nv > 0 ? Json(std::sqrt(sv / nv)) : Json();
        SvgPlot vel(fmt::format("Section {}: surface velocity normal to the section against the truth", id),
                    "station (m)", "velocity (m/s)");
        vel.AddLine(stt, vt, "#444444", 2.0, "true surface velocity (virtual river)");
        vel.AddPoints(sm, vm, "#1f77b4", 3.0, "measured stations");
        vel.AddPoints(sf, vf, "#d62728", 3.0, "filled stations");
        vel.Save(JoinPath(dir, id + "_velocity.svg"), 900, 360);
      }
    }
    out[id] = e;
  }
  return out;
}

DemoResult RunDemo(const std::string& out_dir, const std::string& preset, uint64_t seed) {
  Timer timer;
  DemoResult d;
  d.survey_dir = JoinPath(out_dir, "survey");
  const std::string run_dir = JoinPath(out_dir, "run");
  EnsureDirectory(out_dir);
  bool reuse = false;
  const std::string truth_path = JoinPath(d.survey_dir, "truth/truth.json");
  if (FileExists(truth_path)) {
    const Json t = LoadJsonFile(truth_path);
    reuse = t.value("preset", "") == preset && t.value("seed", uint64_t(0)) == seed;
  }
  if (reuse) {
    LogInfo("demo: virtual river ({} preset, seed {}) already generated in {}, reusing it", preset, seed, d.survey_dir);
  } else {
    LogInfo("demo: generating the virtual river ({} preset, seed {})", preset, seed);
    // Generated under a temporary name and renamed, so an interrupted generation never looks complete.
    const std::string tmp = d.survey_dir + ".partial";
    std::error_code ec;
    fs::remove_all(tmp, ec);
    SurveyOptions o = SurveyPreset(preset);
    o.seed = seed;
    GenerateSurvey(o, tmp);
    fs::remove_all(d.survey_dir, ec);
    fs::rename(tmp, d.survey_dir);
  }
  d.project_file = WriteVirtualRiverProject(d.survey_dir, run_dir);
  const Project p = ReadProject(d.project_file);
  RunResult r = RunProject(p, {});
  r.summary["velocities_csv"] = JoinPath(p.output_dir, "velocimetry/velocities_all.csv");
  d.comparison = CompareWithTruth(d.survey_dir, r.summary, &d.comparison_text);
  r.summary["truth_comparison"] = d.comparison;
  r.summary["truth_comparison"]["sections"] = WriteTrueSectionFigures(d.survey_dir, p.output_dir);
  WriteJsonFile(r.summary_json, r.summary);
  BuildRunReport(p, r.summary, p.output_dir).Write(r.report_html);
  d.report_html = r.report_html;
  d.comparison_text += fmt::format("demo finished in {:.1f} min; summary: {}\n", timer.Seconds() / 60.0, r.summary_json);
  return d;
}

}  // namespace rivermetry
