// The bathymetry stages as file-in / file-out library calls (the CLI commands `water-level`, `surface`,
// `section` and `rivermetry run` call these). Each writes its outputs atomically into `out_dir` together
// with options.json (the effective options), and returns its report.
//
//   RunWaterLevelStage   observations CSV (image,id,x,y) + cameras.json [+ mesh.ply | dem.tif | a cloud to
//                        grid into a DEM] [+ classified cloud.ply for the cross-check]
//                        -> water_level.json (level, standard uncertainty, points used/rejected, cloud
//                           cross-check), waterline_points.csv
//   RunSurfaceStage      merged cloud PLY (dry + corrected underwater, classes optional)
//                        -> dem.tif (GeoTIFF with CRS, bands elevation + mask), mesh.ply, surface.json
//   RunSectionStage      mesh.ply and/or surveyed profile CSV (x,y,z) + section lines + water level
//                        -> <name>_profile.csv (station_m,x,y,z,segment), <name>_survey_profile.csv,
//                           <name>.svg, sections.json (geometry, sub-channels, gaps, sensitivity +-1,2,3 cm)
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "bathymetry/dem_products.h"
#include "bathymetry/mesh_section.h"
#include "bathymetry/section.h"
#include "bathymetry/surface.h"
#include "bathymetry/water_level.h"
#include "core/config.h"
#include "core/options.h"

namespace rivermetry {

// The options of each stage are registered in bathymetry/options.cc (DescribeOptions, core/options.h): the CLI
// flags, the project file's keys and options.json come from there.

// Section lines from GeoJSON (.geojson/.json) or CSV (columns name|id, x0, y0, x1, y1).
std::vector<ProfileLine> ReadSectionLines(const std::string& path);
// The section stage's lines as `rivermetry section` takes them: each of `lines` "x0,y0,x1,y1" (named `name`, or
// name_1, name_2, ... when several), then those of `lines_file` (ReadSectionLines) when given.
std::vector<ProfileLine> SectionLinesOf(const std::vector<std::string>& lines, const std::string& name,
                                        const std::string& lines_file);

// ---- Water level -------------------------------------------------------------------------------------------
struct WaterLevelStageInputs {
  std::string observations_csv;  // image,id,x,y water-line pixels (required)
  std::string cameras_json;      // rivermetry.cameras/1 (required)
  std::string dem_tif;           // dry-bank surface for single rays (optional)
  std::string mesh_ply;          // dry-bank surface for single rays (optional, preferred over the DEM)
  std::string surface_cloud_ply; // or: a cloud (e.g. the SfM dense cloud) gridded into a median DEM for single rays
  std::string cloud_ply;         // classified cloud for the cross-check (optional)
};
struct WaterLevelStageReport {
  WaterLevelReport level;
  bool has_cloud_check = false;
  CloudLevelReport cloud;
  double cloud_difference_m = 0.0;  // cloud estimate - water-line estimate
};
struct WaterLevelStageOptions {
  WaterLevelOptions level;
  double surface_cell_size_m = 0.10;  // cell of the DEM gridded from surface_cloud_ply
  CloudLevelOptions cloud;           // the cross-check
  void Check() const;
};
void DescribeOptions(OptionGroup g, WaterLevelStageOptions& o);
WaterLevelStageReport RunWaterLevelStage(const WaterLevelStageInputs& in, const WaterLevelStageOptions& options,
                                         const std::string& out_dir);

// ---- Surface -----------------------------------------------------------------------------------------------
struct SurfaceStageOptions {
  DemOptions dem;
  TinOptions tin;
  std::string mesh_from = "dem";  // "dem" (Delaunay of the DEM cells) or "points" (of the cloud itself)
  DemProductsOptions products;    // hillshade and contours beside dem.tif
  void Check() const;
};
void DescribeOptions(OptionGroup g, SurfaceStageOptions& o);
struct SurfaceStageReport {
  DemReport dem;
  TinReport tin;
  std::string dem_path, mesh_path;
  DemProductsReport products;     // empty paths when products.enabled is false
};
SurfaceStageReport RunSurfaceStage(const std::string& cloud_ply, const SurfaceStageOptions& options,
                                   const std::string& out_dir);

// ---- Sections ----------------------------------------------------------------------------------------------
struct SectionStageInputs {
  std::string mesh_ply;                // surface mesh (optional if survey_csv is given)
  std::string survey_csv;              // surveyed profile: CSV x,y,z or GeoJSON Points (optional with a mesh)
  int epsg = 0;                        // project CRS (needed to project geographic GeoJSON survey points)
  std::vector<ProfileLine> lines;      // section lines; with only a survey, empty = the survey's end points
  double water_level_m = std::numeric_limits<double>::quiet_NaN();  // or from water_level_json
  std::string water_level_json;        // {"water_level_m": ...} (the water-level stage's output)
};
struct SectionStageOptions {
  std::vector<double> sensitivity_deltas_m = {0.01, 0.02, 0.03};
  SectionCutOptions cut;               // how mesh cuts are joined (mesh_section.h)
  SurveyProfileOptions survey;
  void Check() const;
};
void DescribeOptions(OptionGroup g, SectionStageOptions& o);
struct SectionResult {
  Profile profile;                     // from the mesh if given, else the survey
  bool has_survey = false;
  Profile survey_profile;
  HydraulicGeometry geometry;          // of `profile`
  HydraulicGeometry survey_geometry;   // when both exist
  std::vector<SensitivityRow> sensitivity;
};
struct SectionStageReport {
  double water_level_m = 0.0;
  std::vector<SectionResult> sections;
  std::vector<std::string> warnings;
};
SectionStageReport RunSectionStage(const SectionStageInputs& in, const SectionStageOptions& options,
                                   const std::string& out_dir);

}  // namespace rivermetry
