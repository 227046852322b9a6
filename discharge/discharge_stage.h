// The discharge stage as the CLI (`rivermetry discharge`) and the pipeline (`rivermetry run`) call it:
// read the inputs, compute, write the outputs and the effective options.
//
// Inputs
//   profile CSV   station?,X,Y,Z (the bathymetry stage's profile CSV station_m,x,y,z works; see section_profile.h)
//   tracks CSV    x,y,vx,vy or the velocimetry stage's velocities.csv (see tracks.h)
//   water level   a number with its standard uncertainty, or the bathymetry water-level JSON
//                 {"water_level_m": ..., "standard_uncertainty_m": ...}
// Outputs in out_dir: discharge.json, stations.csv, discharge.svg, options.json.
#pragma once

#include <limits>
#include <string>

#include "core/config.h"
#include "discharge/discharge.h"

namespace rivermetry::discharge {

struct DischargeStageInputs {
  std::string profile_csv;        // section profile (required)
  std::string section_id;         // selects one section when the profile CSV holds several (optional)
  std::string tracks_csv;         // surface-velocity tracks (required)
  std::string water_level_json;   // water-level stage output (optional if water_level_m is given)
  double water_level_m = std::numeric_limits<double>::quiet_NaN();      // overrides the JSON when finite
  double water_level_std_m = std::numeric_limits<double>::quiet_NaN();  // overrides the JSON when finite
};

// The water-level file (core/water_level_file.h, ReadWaterLevelFile) as the discharge computation's level; the
// standard uncertainty is required here. InputError naming the file and key.
WaterLevel ReadWaterLevelJson(const std::string& path);

// Options from a YAML mapping with the keys of DischargeOptions::ToJson() (nested `coefficient:` mapping);
// absent keys keep their defaults, unknown keys are an InputError.
DischargeOptions DischargeOptionsFromYaml(const YamlReader& node);
// A --config YAML file: its `discharge:` mapping when it has one, else the whole file (DischargeOptionsFromYaml).
DischargeOptions ReadDischargeConfigFile(const std::string& path);
// Same from JSON (e.g. the pipeline's stage options).
DischargeOptions DischargeOptionsFromJson(const Json& j, const std::string& what);

DischargeReport RunDischargeStage(const DischargeStageInputs& inputs, const DischargeOptions& options,
                                  const std::string& out_dir);

// Several sections with the same tracks and water level: every section of every profile CSV (a CSV with a
// `section`/`id` column holds several) goes to <out_dir>/<section id>/ (discharge.json, stations.csv,
// discharge.svg, options.json), and <out_dir>/discharge_summary.json + discharge_summary.csv list Q, u(Q) and
// the 95 % interval per section, their mean and spread (mass conservation: all sections should agree), and
// warn about sections more than 2 u(Q) from the median. Section ids must be unique. A section failing with an
// InputError is listed in `failed` (and the JSON); an InputError is thrown only when every section fails.
struct SectionsSummary {
  std::vector<DischargeReport> sections;
  std::vector<std::string> folders;  // per section: its folder under out_dir
  double mean_discharge_m3s = 0;
  double median_discharge_m3s = 0;
  double spread_std_m3s = 0;       // standard deviation of the section discharges
  std::vector<std::string> warnings;
  std::vector<std::pair<std::string, std::string>> failed;  // section id, error: a section whose input is unusable
                                                            // (e.g. no track near it) does not stop the others
  Json ToJson() const;
};
// `names` (empty, or one per profile CSV) names the folder of a CSV that holds one section (default: its
// section id, or the file's stem); a CSV of several sections uses their ids.
// Whether `rivermetry discharge` runs RunDischargeStageSections: no section id selected and several profile
// CSVs, or one CSV that holds several sections.
bool HoldsSeveralSections(const std::vector<std::string>& profile_csvs, const std::string& section_id);

SectionsSummary RunDischargeStageSections(const std::vector<std::string>& profile_csvs,
                                          const DischargeStageInputs& common, const DischargeOptions& options,
                                          const std::string& out_dir, const std::vector<std::string>& names = {});

}  // namespace rivermetry::discharge
