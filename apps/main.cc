// rivermetry: one binary, one subcommand per stage (see apps/command.h).
#include <algorithm>
#include <cstdio>
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "apps/exit_status.h"
#include "core/log.h"

int main(int argc, char** argv) {
  using namespace rivermetry;
  CLI::App app{"rivermetry " RIVERMETRY_VERSION
               " - photogrammetric river hydrometry: topography, bathymetry, water level, cross sections, "
               "surface velocities (PTV) and discharge from field imagery"};
  app.set_version_flag("--version", std::string("rivermetry ") + RIVERMETRY_VERSION);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "debug, info, warning, error or quiet")->capture_default_str();
  app.require_subcommand(1);
  auto cmds = RegisteredCommands();
  std::sort(cmds.begin(), cmds.end(), [](const CommandSpec& a, const CommandSpec& b) { return a.name < b.name; });
  for (const auto& c : cmds) {
    CLI::App* sub = app.add_subcommand(c.name, c.description);
    c.setup(sub);
  }
  // An unknown first word gets a clear message instead of CLI11's "A subcommand is required".
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    for (const auto& c : cmds) known = known || c.name == argv[1];
    if (!known) {
      std::fprintf(stderr, "rivermetry: error: unknown subcommand '%s'. Run 'rivermetry --help' for the list.\n", argv[1]);
      return 1;
    }
  }
  app.parse_complete_callback([&]() { SetLogLevel(ParseLogLevel(log_level)); });
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "rivermetry: error: %s\n", e.what());
    std::fprintf(stderr, "Run 'rivermetry --help' for usage.\n");
    return 1;
  } catch (const std::exception&) {  // InputError 1, ProcessingError 2, InternalError (a bug) 3: exit_status.h
    const ExitStatus status = ExitStatusFor(std::current_exception());
    std::fprintf(stderr, "rivermetry: %s\n", status.message.c_str());
    return status.code;
  }
  return 0;
}
