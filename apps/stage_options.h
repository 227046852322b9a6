// Every stage's options struct with its registration (core/options.h), by CLI subcommand and project-file
// block: what the round-trip test walks, and what a generated flag <-> key table or a binding lists.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/options.h"

namespace rivermetry {

// An options struct instance (default values) with its table bound to it.
class BoundOptions {
 public:
  virtual ~BoundOptions() = default;
  OptionTable& table() { return table_; }

 protected:
  OptionTable table_;
};

template <typename T>
class BoundOptionsOf : public BoundOptions {
 public:
  BoundOptionsOf() { DescribeOptions(table_.Root(), value); }
  BoundOptionsOf(const BoundOptionsOf&) = delete;
  BoundOptionsOf& operator=(const BoundOptionsOf&) = delete;
  T value;
};

struct StageOptionsSpec {
  std::string command;        // `rivermetry <command>`
  std::string project_block;  // the block of the project file (`rivermetry run`); "" = not a stage of run
  std::string type;           // the options struct, for documentation
  std::function<std::unique_ptr<BoundOptions>()> make;
};

const std::vector<StageOptionsSpec>& StageOptionsSpecs();

}  // namespace rivermetry
