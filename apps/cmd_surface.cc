// `rivermetry surface` — the topo-bathymetric DEM (GeoTIFF with CRS, elevation + mask bands) and the
// triangulated surface mesh (PLY) from the merged dry + corrected underwater cloud.
// Library: bathymetry/stages.h (RunSurfaceStage). Outputs in --out: dem.tif, mesh.ply, surface.json,
// options.json.
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "apps/option_flags.h"
#include "bathymetry/stages.h"
#include "core/config.h"
#include "core/geodesy.h"

namespace rivermetry {
namespace {

void SetupSurface(CLI::App* sub) {
  struct Args {
    SurfaceStageOptions options;
    OptionTable table;
    std::string cloud, out, config, crs;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("--cloud", a->cloud, "merged cloud PLY (dry + corrected underwater points)")->required();
  sub->add_option("--out", a->out, "output directory")->required();
  sub->add_option("--crs", a->crs, "CRS of the cloud as EPSG:code (e.g. EPSG:32633), written into the GeoTIFF "
                                   "(sets dem.epsg)");
  sub->add_option("--config", a->config,
                  "YAML with keys dem: {...}, tin: {...}, mesh_from (as in options.json; the flags given override it)");
  DescribeOptions(a->table.Root(), a->options);
  auto flags = std::make_shared<OptionFlags>(sub, a->table);
  sub->callback([a, flags]() {
    SurfaceStageOptions o = WithConfigFile(a->options, *flags, a->config, "surface");
    if (!a->crs.empty()) o.dem.epsg = EpsgCode(a->crs, "--crs");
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
