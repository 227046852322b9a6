#include "core/water_level_file.h"

#include <cmath>

#include "core/error.h"

namespace rivermetry {
namespace {

constexpr const char* kUncertaintyKeys[] = {"standard_uncertainty_m", "water_level_std_m", "std_m", "uncertainty_m"};

double FiniteNumber(const Json& j, const char* key, const std::string& what) {
  const Json& v = j.at(key);
  if (!v.is_number()) ThrowInput("{}: key '{}' must be a number (got {})", what, key, v.dump());
  const double x = v.get<double>();
  if (!std::isfinite(x)) ThrowInput("{}: key '{}' = {} is not finite", what, key, x);
  return x;
}

}  // namespace

WaterLevelFile WaterLevelFileFromJson(const Json& j, const std::string& what) {
  if (!j.is_object()) ThrowInput("{}: a water-level file must be a JSON object", what);
  WaterLevelFile w;
  if (!j.contains("water_level_m")) ThrowInput("{}: missing key 'water_level_m'", what);
  w.water_level_m = FiniteNumber(j, "water_level_m", what);
  for (const char* key : kUncertaintyKeys) {
    if (!j.contains(key)) continue;
    w.standard_uncertainty_m = FiniteNumber(j, key, what);
    if (w.standard_uncertainty_m < 0)
      ThrowInput("{}: key '{}': standard uncertainty {} m is negative", what, key, w.standard_uncertainty_m);
    break;
  }
  if (j.contains("source")) {
    if (!j.at("source").is_string()) ThrowInput("{}: key 'source' must be a string", what);
    w.source = j.at("source").get<std::string>();
  }
  return w;
}

WaterLevelFile ReadWaterLevelFile(const std::string& path) {
  return WaterLevelFileFromJson(LoadJsonFile(path, uint64_t(16) << 20), path);
}

Json WaterLevelFileToJson(const WaterLevelFile& level, const Json& details) {
  if (!std::isfinite(level.water_level_m)) ThrowInput("water-level file: the level {} is not finite", level.water_level_m);
  if (level.has_standard_uncertainty() && !(std::isfinite(level.standard_uncertainty_m) && level.standard_uncertainty_m >= 0))
    ThrowInput("water-level file: the standard uncertainty {} m is not a finite number >= 0", level.standard_uncertainty_m);
  if (!details.is_object()) ThrowInput("water-level file: the details must be a JSON object");
  Json j;
  j["water_level_m"] = level.water_level_m;
  if (level.has_standard_uncertainty()) j["standard_uncertainty_m"] = level.standard_uncertainty_m;
  if (!level.source.empty()) j["source"] = level.source;
  for (auto it = details.begin(); it != details.end(); ++it) {
    const std::string& k = it.key();
    bool core_key = k == "water_level_m" || k == "source";
    for (const char* u : kUncertaintyKeys) core_key = core_key || k == u;
    if (!core_key) j[k] = it.value();
  }
  return j;
}

void WriteWaterLevelFile(const std::string& path, const WaterLevelFile& level, const Json& details) {
  WriteJsonFile(path, WaterLevelFileToJson(level, details));
}

}  // namespace rivermetry
