#include "apps/command.h"

namespace rivermetry {
namespace {
std::vector<CommandSpec>& Registry() {
  static std::vector<CommandSpec> r;  // function-local: safe from static initialisation order
  return r;
}
}  // namespace

bool RegisterCommand(CommandSpec spec) {
  Registry().push_back(std::move(spec));
  return true;
}
const std::vector<CommandSpec>& RegisteredCommands() { return Registry(); }

}  // namespace rivermetry
