// CLI flags from an options table (core/options.h): one flag per field, its help with the unit, the default
// shown from the bound instance, choices checked by CLI11. A subcommand then only adds its input files.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "core/options.h"

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace rivermetry {

class OptionFlags {
 public:
  // Adds a flag for every field of `table` to `sub`; the flags write into the instance the table is bound to,
  // which must outlive the parse (keep it in the subcommand's shared state).
  OptionFlags(CLI::App* sub, OptionTable& table);
  // Whether the field's flag was given on the command line.
  bool Given(const std::string& key) const;
  // Copies the values of the flags given on the command line into `target` (the same options struct bound
  // to another instance): a YAML file read into `target` first is overridden flag by flag.
  void ApplyGiven(OptionTable& target) const;

 private:
  OptionTable* table_;
  std::map<std::string, CLI::Option*> options_;
};

// Reads a --config YAML over `options`: the file's `block:` mapping when it has one, else the whole file (keys as
// the project file's block; unknown keys and bad values are InputErrors naming the file and line). The CLI's
// --config and the Python functions' config= both read it so.
template <typename T>
void ReadConfigFile(const std::string& config_yaml, const std::string& block, T* options) {
  OptionTable t;
  DescribeOptions(t.Root(), *options);
  const YAML::Node root = LoadYamlFile(config_yaml);
  const bool nested = root.IsMap() && root[block];
  t.ReadYaml(nested ? root[block] : root, config_yaml, nested ? block : "");
}

// The options a subcommand runs with when it has a --config YAML: `options` (what the flags wrote, defaults
// where none was given) with the YAML's keys read over it (the file's `block:` mapping when it has one, else
// the whole file), then the flags given read over that: defaults < config file < command line.
template <typename T>
T WithConfigFile(T options, const OptionFlags& flags, const std::string& config_yaml, const std::string& block) {
  if (config_yaml.empty()) return options;
  ReadConfigFile(config_yaml, block, &options);
  OptionTable t;
  DescribeOptions(t.Root(), options);
  flags.ApplyGiven(t);
  return options;
}

// The command line that sets every field of `table` to its current value (`--flag value`, bool flags as
// `--flag` / `--no-flag`): what the round-trip test parses back.
std::vector<std::string> CommandLineOf(const OptionTable& table);

}  // namespace rivermetry
