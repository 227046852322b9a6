// Report writers of the discharge stage: JSON, station table CSV, SVG plot.
#include <algorithm>
#include <cmath>

#include "core/csv.h"
#include "core/file_util.h"
#include "core/svg_plot.h"
#include "discharge/discharge.h"

namespace rivermetry::discharge {

Json DischargeReport::ToJson() const {
  Json j;
  j["section_id"] = section_id;
  j["discharge_m3s"] = discharge_m3s;
  j["method"] = IntegrationMethodName(method);
  j["discharge_mid_section_m3s"] = discharge_mid_section_m3s;
  j["discharge_mean_section_m3s"] = discharge_mean_section_m3s;
  j["uncertainty"] = {{"draws", uncertainty.draws},
                      {"mean_m3s", uncertainty.mean_m3s},
                      {"standard_uncertainty_m3s", uncertainty.std_m3s},
                      {"relative_standard_uncertainty",
                       discharge_m3s > 0 ? uncertainty.std_m3s / discharge_m3s : 0.0},
                      {"expanded_uncertainty_k2_m3s", uncertainty.expanded_k2_m3s},
                      {"interval_95_m3s", {uncertainty.p025_m3s, uncertainty.p975_m3s}},
                      {"budget_standard_uncertainty_m3s",
                       {{"water_level", uncertainty.std_water_level_m3s},
                        {"velocity", uncertainty.std_velocity_m3s},
                        {"coefficient", uncertainty.std_coefficient_m3s},
                        {"bed", uncertainty.std_bed_m3s}}}};
  j["water_level_m"] = water_level.level_m;
  j["water_level_std_m"] = water_level.std_m;
  j["velocity_coefficient_model"] = coefficient_model;
  {
    double cmin = 1e9, cmax = -1e9;
    for (const auto& s : stations)
      if (s.depth_m > 0) { cmin = std::min(cmin, s.coefficient); cmax = std::max(cmax, s.coefficient); }
    j["velocity_coefficient_range"] = {cmin <= cmax ? cmin : 0.0, cmin <= cmax ? cmax : 0.0};
  }
  j["wetted_area_m2"] = area_m2;
  j["top_width_m"] = top_width_m;
  j["wetted_intervals"] = wetted_intervals;
  j["left_edge_station_m"] = left_edge_station_m;
  j["right_edge_station_m"] = right_edge_station_m;
  j["mean_velocity_mps"] = mean_velocity_m_s;
  j["mean_surface_velocity_mps"] = mean_surface_velocity_m_s;
  j["flow_normal_in_world"] = {normal_in_world.x(), normal_in_world.y()};
  j["normal_flipped"] = normal_flipped;
  j["stations"] = static_cast<int>(stations.size());
  j["measured_stations"] = measured_stations;
  j["filled_stations"] = filled_stations;
  j["measured_share_of_discharge"] = measured_share;
  j["tracks"] = {{"total", tracks_total}, {"near_section", tracks_near_section}, {"used", tracks_used}};
  Json sens = Json::array();
  for (const auto& s : sensitivity)
    sens.push_back({{"delta_level_m", s.delta_level_m},
                    {"discharge_m3s", s.discharge_m3s},
                    {"relative_change", s.relative_change}});
  j["water_level_sensitivity"] = sens;
  j["warnings"] = warnings;
  return j;
}

std::vector<std::string> StationTableHeader() {
  return {"station_m", "x", "y", "bed_z_m", "depth_m", "width_m", "area_m2", "tracks", "measured_velocity_m_s",
          "spread_mad_m_s", "spread_std_m_s", "velocity_uncertainty_m_s", "surface_velocity_m_s", "coefficient",
          "mean_velocity_m_s", "discharge_m3s", "share", "edge", "flag"};
}

std::vector<std::vector<std::string>> StationTableRows(const DischargeReport& r) {
  std::vector<std::vector<std::string>> rows;
  for (const auto& s : r.stations)
    rows.push_back({fmt::format("{:.4f}", s.station_m), fmt::format("{:.4f}", s.point_in_world.x()),
                    fmt::format("{:.4f}", s.point_in_world.y()), fmt::format("{:.4f}", s.bed_elevation_m),
                    fmt::format("{:.4f}", s.depth_m), fmt::format("{:.4f}", s.width_m),
                    fmt::format("{:.5f}", s.area_m2), fmt::format("{}", s.track_count),
                    fmt::format("{:.5f}", s.measured_surface_velocity_m_s), fmt::format("{:.5f}", s.spread_mad_m_s),
                    fmt::format("{:.5f}", s.spread_std_m_s), fmt::format("{:.5f}", s.velocity_uncertainty_m_s),
                    fmt::format("{:.5f}", s.surface_velocity_m_s), fmt::format("{:.5f}", s.coefficient),
                    fmt::format("{:.5f}", s.mean_velocity_m_s), fmt::format("{:.6f}", s.discharge_m3s),
                    fmt::format("{:.5f}", s.discharge_share), s.is_edge ? "1" : "0", StationFlagName(s.flag)});
  return rows;
}

std::string DischargePlotSvg(const DischargeReport& r, const SectionProfile& profile) {
  const std::string title_id = r.section_id.empty() ? std::string() : " " + r.section_id;
  SvgPlot vel(fmt::format("Section{}: Q = {:.3f} m3/s (95 %: {:.3f}..{:.3f}), {}, alpha {}", title_id,
                          r.discharge_m3s, r.uncertainty.p025_m3s, r.uncertainty.p975_m3s,
                          IntegrationMethodName(r.method), r.coefficient_model),
              "station (m)", "velocity normal to the section (m/s)");
  std::vector<double> ms, mv, fs, fv, all_s, all_v, mean_v;
  for (const auto& s : r.stations) {
    all_s.push_back(s.station_m);
    all_v.push_back(s.surface_velocity_m_s);
    mean_v.push_back(s.mean_velocity_m_s);
    if (s.flag == StationFlag::kMeasured) {
      ms.push_back(s.station_m);
      mv.push_back(s.surface_velocity_m_s);
    } else {
      fs.push_back(s.station_m);
      fv.push_back(s.surface_velocity_m_s);
    }
  }
  vel.AddLine(all_s, all_v, "#1f77b4", 1.5, "surface velocity used");
  vel.AddLine(all_s, mean_v, "#2ca02c", 1.5, "depth-averaged velocity", true);
  for (const auto& s : r.stations)
    if (s.flag == StationFlag::kMeasured && s.spread_mad_m_s > 0)
      vel.AddLine({s.station_m, s.station_m},
                  {s.measured_surface_velocity_m_s - s.spread_mad_m_s, s.measured_surface_velocity_m_s + s.spread_mad_m_s},
                  "#9ecae1", 1.0);
  vel.AddPoints(ms, mv, "#1f77b4", 3.5, "measured (median, +-1.4826 MAD)");
  if (!fs.empty()) vel.AddPoints(fs, fv, "#d62728", 3.5, "filled / unmeasured");

  SvgPlot sec("Cross section and water surface", "station (m)", "elevation (m)");
  std::vector<double> ps, pz;
  const double margin = 0.15 * (r.right_edge_station_m - r.left_edge_station_m);
  for (const auto& p : profile.points()) {
    if (p.station_m < r.left_edge_station_m - margin || p.station_m > r.right_edge_station_m + margin) continue;
    ps.push_back(p.station_m);
    pz.push_back(p.point_in_world.z());
  }
  // Wetted polygon: water surface from left to right edge, back along the bed.
  std::vector<double> polx, poly;
  polx.push_back(r.left_edge_station_m);
  poly.push_back(r.water_level.level_m);
  polx.push_back(r.right_edge_station_m);
  poly.push_back(r.water_level.level_m);
  for (auto it = profile.points().rbegin(); it != profile.points().rend(); ++it)
    if (it->station_m >= r.left_edge_station_m && it->station_m <= r.right_edge_station_m) {
      polx.push_back(it->station_m);
      poly.push_back(std::min(it->point_in_world.z(), r.water_level.level_m));
    }
  sec.AddPolygon(polx, poly, "#9ecae1", 0.6, "wetted area");
  sec.AddLine(ps, pz, "#8c564b", 2.0, "bed / banks");
  sec.AddLine({r.left_edge_station_m, r.right_edge_station_m}, {r.water_level.level_m, r.water_level.level_m},
              "#1f77b4", 1.5, fmt::format("water level {:.3f} m", r.water_level.level_m));
  std::vector<double> vms, vmz, vfs, vfz;
  for (const auto& s : r.stations) {
    sec.AddLine({s.station_m, s.station_m}, {s.bed_elevation_m, r.water_level.level_m},
                s.flag == StationFlag::kMeasured ? "#6baed6" : "#fc9272", 0.8);
    if (s.flag == StationFlag::kMeasured) {
      vms.push_back(s.station_m);
      vmz.push_back(r.water_level.level_m);
    } else {
      vfs.push_back(s.station_m);
      vfz.push_back(r.water_level.level_m);
    }
  }
  sec.AddPoints(vms, vmz, "#1f77b4", 3.0, "measured vertical");
  if (!vfs.empty()) sec.AddPoints(vfs, vfz, "#d62728", 3.0, "filled vertical");

  const int w = 900, h = 420;
  std::string top = vel.Render(w, h), bottom = sec.Render(w, h);
  bottom.insert(4, fmt::format(" y=\"{}\"", h));
  return fmt::format("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\">\n",
                     w, 2 * h, w, 2 * h) +
         top + bottom + "</svg>\n";
}

void WriteDischargeOutputs(const DischargeReport& r, const SectionProfile& profile, const std::string& dir) {
  EnsureDirectory(dir);
  WriteJsonFile(JoinPath(dir, "discharge.json"), r.ToJson());
  WriteCsv(JoinPath(dir, "stations.csv"), StationTableHeader(), StationTableRows(r));
  WriteFileAtomic(JoinPath(dir, "discharge.svg"), DischargePlotSvg(r, profile));
}

}  // namespace rivermetry::discharge
