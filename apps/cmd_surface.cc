// `rivermetry surface` — the topo-bathymetric DEM (GeoTIFF with CRS, elevation + mask bands) and the
// triangulated surface mesh (PLY) from the merged dry + corrected underwater cloud.
// Library: bathymetry/stages.h (RunSurfaceStage). Outputs in --out: dem.tif, mesh.ply, surface.json,
// options.json.
#include <cmath>
#include <iostream>
#include <limits>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "bathymetry/stages.h"
#include "core/config.h"
#include "core/geodesy.h"

namespace rivermetry {
namespace {

// Flags left at these values were not given (every value a user types is passed on and checked).
constexpr double kUnset = std::numeric_limits<double>::quiet_NaN();
constexpr int kUnsetInt = std::numeric_limits<int>::min();

void SetupSurface(CLI::App* sub) {
  struct Args {
    std::string cloud, out, config, crs, statistic, mesh_from;
    double cell = kUnset, gap = kUnset, max_edge_cells = kUnset, max_edge_m = kUnset;
    int min_points = kUnsetInt;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("--cloud", a->cloud, "merged cloud PLY (dry + corrected underwater points)")->required();
  sub->add_option("--out", a->out, "output directory")->required();
  sub->add_option("--crs", a->crs, "CRS of the cloud as EPSG:code (e.g. EPSG:32633), written into the GeoTIFF");
  sub->add_option("--config", a->config, "YAML with keys dem: {...} and tin: {...} (as in options.json)");
  sub->add_option("--cell", a->cell, "DEM cell size, m (default 0.1)");
  sub->add_option("--statistic", a->statistic, "per-cell statistic: median, mean, min, max (default median)")
      ->check(CLI::IsMember({"median", "mean", "min", "max"}));
  sub->add_option("--min-points", a->min_points, "minimum points per DEM cell (default 1)");
  sub->add_option("--max-gap", a->gap, "fill holes up to this size, m (default 0.5; 0 = never)");
  sub->add_option("--mesh-from", a->mesh_from, "mesh the DEM cells (dem) or the points themselves (points)")
      ->check(CLI::IsMember({"dem", "points"}));
  sub->add_option("--max-edge-cells", a->max_edge_cells, "DEM mesh: drop triangles with longer edges, in cells (1.5)");
  sub->add_option("--max-edge", a->max_edge_m, "point mesh: drop triangles with longer edges, m (0.5)");
  sub->callback([a]() {
    SurfaceStageOptions o;
    if (!a->config.empty()) {
      YamlReader y(LoadYamlFile(a->config), a->config);
      const YamlReader s = y.Has("surface") ? y.Child("surface") : y;
      o.dem = DemOptionsFromYaml(s.Child("dem"));
      o.tin = TinOptionsFromYaml(s.Child("tin"));
      o.mesh_from = s.Optional<std::string>("mesh_from", o.mesh_from);
    }
    if (!a->crs.empty()) {
      std::string code = a->crs;
      if (code.rfind("EPSG:", 0) == 0 || code.rfind("epsg:", 0) == 0) code = code.substr(5);
      o.dem.epsg = static_cast<int>(ParseInt(code, "--crs"));
    }
    if (!std::isnan(a->cell)) o.dem.cell_size_m = a->cell;
    if (!a->statistic.empty()) o.dem.statistic = ParseDemStatistic(a->statistic);
    if (a->min_points != kUnsetInt) o.dem.min_points_per_cell = a->min_points;
    if (!std::isnan(a->gap)) o.dem.max_gap_fill_m = a->gap;
    if (!a->mesh_from.empty()) o.mesh_from = a->mesh_from;
    if (!std::isnan(a->max_edge_cells)) o.tin.max_edge_cells = a->max_edge_cells;
    if (!std::isnan(a->max_edge_m)) o.tin.max_edge_m = a->max_edge_m;
    const SurfaceStageReport r = RunSurfaceStage(a->cloud, o, a->out);
    std::cout << fmt::format("DEM {} measured + {} filled cells ({} holes left empty), mesh {} faces; wrote {} and {}\n",
                             r.dem.cells_measured, r.dem.cells_filled, r.dem.holes_left, r.tin.faces, r.dem_path,
                             r.mesh_path);
  });
}

const bool kSurface = RegisterCommand(
    {"surface", "Topo-bathymetric DEM (GeoTIFF) and mesh (PLY) from the merged cloud", SetupSurface});

}  // namespace
}  // namespace rivermetry
