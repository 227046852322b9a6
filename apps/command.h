// Subcommand registry for the single `rivermetry` binary.
//
// Each subcommand lives in its own apps/cmd_<name>.cc and registers itself:
//
//   static const bool kRegistered = RegisterCommand({"simulate", "Generate the virtual river", SetupSimulate});
//
// where Setup(CLI::App* sub) declares the flags and sets sub->callback(...) to a function that maps the
// flags onto the library's option structs and calls the library. Exceptions map to exit codes:
// InputError and CLI parse errors -> 1, ProcessingError and anything else -> 2.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace rivermetry {

struct CommandSpec {
  std::string name;
  std::string description;
  std::function<void(CLI::App*)> setup;
};

bool RegisterCommand(CommandSpec spec);
const std::vector<CommandSpec>& RegisteredCommands();

}  // namespace rivermetry
