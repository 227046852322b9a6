// `rivermetry section` — cross sections cut from the surface mesh and/or taken from a surveyed profile,
// with the hydraulic geometry at the water level (area, top width, wetted perimeter, hydraulic radius,
// mean and max depth, sub-channels, gaps) and its sensitivity to the level (+-1, 2, 3 cm).
// Library: bathymetry/stages.h (RunSectionStage). Outputs in --out: <name>_profile.csv, <name>.svg,
// [<name>_survey_profile.csv], sections.json, options.json.
#include <cmath>
#include <iostream>
#include <limits>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "apps/option_flags.h"
#include "core/geodesy.h"
#include "bathymetry/stages.h"
#include "core/config.h"

namespace rivermetry {
namespace {

void SetupSection(CLI::App* sub) {
  struct Args {
    SectionStageInputs in;
    SectionStageOptions options;
    OptionTable table;
    std::string out, lines_file, name = "section", crs;
    std::vector<std::string> lines;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("--mesh", a->in.mesh_ply, "surface mesh PLY");
  sub->add_option("--survey", a->in.survey_csv, "surveyed profile: CSV x,y,z or GeoJSON Points (RTK / total station)");
  sub->add_option("--crs", a->crs, "project CRS EPSG:code (projects geographic GeoJSON survey points)");
  sub->add_option("--line", a->lines, "section line x0,y0,x1,y1 (repeatable)");
  sub->add_option("--name", a->name, "name of the --line section(s)")->capture_default_str();
  sub->add_option("--lines", a->lines_file, "section lines: GeoJSON LineStrings or CSV name,x0,y0,x1,y1");
  sub->add_option("--water-level", a->in.water_level_m, "water level, m (same datum as the mesh)");
  sub->add_option("--water-level-json", a->in.water_level_json, "water_level.json of the water-level stage");
  sub->add_option("--out", a->out, "output directory")->required();
  DescribeOptions(a->table.Root(), a->options);
  OptionFlags flags(sub, a->table);
  sub->callback([a]() {
    if (!a->crs.empty()) a->in.epsg = EpsgCode(a->crs, "--crs");
    for (const auto& l : SectionLinesOf(a->lines, a->name, a->lines_file)) a->in.lines.push_back(l);
    const SectionStageReport r = RunSectionStage(a->in, a->options, a->out);
    for (const auto& s : r.sections)
      std::cout << fmt::format("{}: A = {:.4f} m2, B = {:.3f} m, P = {:.3f} m, R = {:.4f} m, mean depth {:.3f} m, "
                               "max depth {:.3f} m, {} sub-channel(s){}\n",
                               s.profile.line.name, s.geometry.area_m2, s.geometry.top_width_m,
                               s.geometry.wetted_perimeter_m, s.geometry.hydraulic_radius_m, s.geometry.mean_depth_m,
                               s.geometry.max_depth_m, s.geometry.parts.size(),
                               s.geometry.complete ? "" : " (INCOMPLETE: see warnings)");
    std::cout << fmt::format("water level {:.4f} m, {} warning(s); wrote {}\n", r.water_level_m, r.warnings.size(), a->out);
  });
}

const bool kSection = RegisterCommand(
    {"section", "Cross sections from the mesh or a survey: wetted area, width, perimeter, sensitivity", SetupSection});

}  // namespace
}  // namespace rivermetry
