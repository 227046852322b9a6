// YAML and JSON helpers: typed access that names the file and key on error, number parsing, and writing
// the effective options of a stage next to its outputs.
#pragma once

#include <cmath>
#include <optional>
#include <type_traits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "core/error.h"

namespace rivermetry {

using Json = nlohmann::ordered_json;

// Strict number parsing: the whole string must be a finite number. `what` names the field in the error.
double ParseDouble(const std::string& text, const std::string& what);
int64_t ParseInt(const std::string& text, const std::string& what);

// Loads a YAML file; InputError "<file>:<line>:<col>: <yaml error>" on syntax errors.
YAML::Node LoadYamlFile(const std::string& path);

// Typed, error-naming access to a YAML mapping. Keys are reported as "file: key 'a.b'".
class YamlReader {
 public:
  YamlReader(YAML::Node node, std::string file, std::string prefix = "")
      : node_(std::move(node)), file_(std::move(file)), prefix_(std::move(prefix)) {
    if (node_ && !node_.IsNull() && !node_.IsMap())
      ThrowInput("{}: {} must be a mapping", file_, prefix_.empty() ? std::string("document") : "'" + prefix_ + "'");
  }
  bool Has(const std::string& key) const { return node_ && node_.IsMap() && node_[key]; }
  template <typename T>
  T Required(const std::string& key) const {
    if (!Has(key)) ThrowInput("{}: missing required key '{}'", file_, Full(key));
    return Convert<T>(key);
  }
  template <typename T>
  T Optional(const std::string& key, const T& fallback) const {
    if (!Has(key)) return fallback;
    return Convert<T>(key);
  }
  // Sub-mapping (may be absent: then every Optional() gives its default).
  YamlReader Child(const std::string& key) const {
    return YamlReader(Has(key) ? node_[key] : YAML::Node(), file_, Full(key));
  }
  // Keys present in the mapping that are not in `known`: reported as an error (catches typos).
  void RejectUnknownKeys(const std::vector<std::string>& known) const;
  const YAML::Node& node() const { return node_; }
  const std::string& file() const { return file_; }
  const std::string& prefix() const { return prefix_; }

 private:
  std::string Full(const std::string& key) const { return prefix_.empty() ? key : prefix_ + "." + key; }
  template <typename T>
  T Convert(const std::string& key) const {
    const YAML::Node v = node_[key];
    try {
      T out = v.as<T>();
      if constexpr (std::is_floating_point_v<T>) {
        if (!std::isfinite(out)) ThrowInput("{}: key '{}' = {} is not finite", file_, Full(key), out);
      }
      return out;
    } catch (const YAML::Exception&) {
      ThrowInput("{}:{}: key '{}' has the wrong type (value '{}', expected {})", file_, v.Mark().line + 1,
                 Full(key), v.IsScalar() ? v.Scalar() : std::string("<non-scalar>"), TypeName<T>());
    }
  }
  template <typename T>
  static const char* TypeName() {
    if constexpr (std::is_same_v<T, bool>) return "true/false";
    else if constexpr (std::is_integral_v<T>) return "an integer";
    else if constexpr (std::is_floating_point_v<T>) return "a number";
    else if constexpr (std::is_same_v<T, std::string>) return "a string";
    else return "a list or mapping of the right type";
  }
  YAML::Node node_;
  std::string file_;
  std::string prefix_;
};

// Parses a JSON file; InputError naming the file and byte position on syntax errors.
Json LoadJsonFile(const std::string& path, uint64_t max_bytes = uint64_t(256) << 20);
void WriteJsonFile(const std::string& path, const Json& j);
// Writes `<dir>/options.json` with {"rivermetry_version", "command", "options"}: the effective options
// of a stage, next to its outputs.
void WriteEffectiveOptions(const std::string& dir, const std::string& command, const Json& options);

}  // namespace rivermetry
