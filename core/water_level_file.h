// The water-level file `water_level.json`, the water-level stage's output (bathymetry/stages.h) and the
// level every later stage (sections, refraction, ptv, discharge) uses. This is the format's only reader
// and writer:
//
//   { "water_level_m": 100.352,            water surface elevation, m, in the project's vertical datum
//     "standard_uncertainty_m": 0.004,     its standard uncertainty (k = 1), m, >= 0 (optional)
//     "source": "water-line observations", how it was obtained (optional)
//     ... }                                the stage's details (points used, rejected, cross-check, warnings)
//
// Older spellings of the uncertainty are read too: water_level_std_m, std_m, uncertainty_m (in that order,
// after standard_uncertainty_m); the writer uses standard_uncertainty_m only.
#pragma once

#include <cmath>
#include <limits>
#include <string>

#include "core/config.h"

namespace rivermetry {

struct WaterLevelFile {
  double water_level_m = std::numeric_limits<double>::quiet_NaN();
  // NaN when the file gives none (callers that need it check has_standard_uncertainty()).
  double standard_uncertainty_m = std::numeric_limits<double>::quiet_NaN();
  std::string source;  // "" when the file gives none
  bool has_standard_uncertainty() const { return !std::isnan(standard_uncertainty_m); }
};

// Throws InputError naming `what` (the file) and the key: not a JSON object, water_level_m missing, not a
// number or not finite, an uncertainty that is not a finite number >= 0, a source that is not a string.
WaterLevelFile WaterLevelFileFromJson(const Json& j, const std::string& what);
// The file is bounded to 16 MB (LoadJsonFile).
WaterLevelFile ReadWaterLevelFile(const std::string& path);

// The keys above first (source only when not empty, the uncertainty only when known), then every key of
// `details` (an object) not among them. Throws InputError for a non-finite level or a negative uncertainty.
Json WaterLevelFileToJson(const WaterLevelFile& level, const Json& details = Json::object());
void WriteWaterLevelFile(const std::string& path, const WaterLevelFile& level, const Json& details = Json::object());

}  // namespace rivermetry
