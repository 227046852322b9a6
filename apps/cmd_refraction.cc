// `rivermetry refraction` - corrects the underwater part of a cloud for refraction at the water surface
// (multimedia triangulation from the points' observations, Dietrich's multi-view angle correction, or the
// constant correction), filters the corrected bed (PCL SOR + MLS) and writes the classified cloud, a report
// and the effective options. Maps flags onto RefractionOptions and calls RunRefraction (refraction_stage.h).
#include <cmath>
#include <functional>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "apps/option_flags.h"
#include "core/config.h"
#include "core/error.h"
#include "refraction/refraction_stage.h"

namespace rivermetry {
namespace {

void SetupRefraction(CLI::App* sub) {
  struct Args {
    std::string cloud, cameras, out, config;
    RefractionOptions options;
    OptionTable table;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("--cloud", a->cloud, "input cloud PLY (with an observation element for multimedia)")->required();
  sub->add_option("--cameras", a->cameras, "camera set JSON (cameras.json of the sfm stage); not needed for constant");
  sub->add_option("--out", a->out, "output directory")->required();
  sub->add_option("--config", a->config, "YAML file with refraction options (keys as in options.json); flags override it");
  DescribeOptions(a->table.Root(), a->options);
  auto flags = std::make_shared<OptionFlags>(sub, a->table);
  sub->callback([a, flags]() {
    const RefractionOptions opt = WithConfigFile(a->options, *flags, a->config, "refraction");
    const RefractionReport rep = RunRefraction(a->cloud, a->cameras, a->out, opt);
    std::cout << rep.Summary();
  });
}

const bool kRegistered = RegisterCommand(
    {"refraction", "Correct underwater points for refraction (multimedia / angle / constant) and filter the bed",
     SetupRefraction});

}  // namespace
}  // namespace rivermetry
