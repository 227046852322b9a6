// `rivermetry demo [--out DIR] [--preset reach|small]`: generates the virtual river, writes a project file
// for it as a user would (photos, GCPs, water-line clicks, section lines, videos with their GCP clicks),
// runs the whole chain through `rivermetry run`, and prints measured against true values.
#include <filesystem>
#include <iostream>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "apps/demo.h"
#include "core/log.h"

namespace rivermetry {
namespace {

void SetupDemo(CLI::App* sub) {
  struct Args {
    std::string out = "demo";
    std::string preset = "reach";
    uint64_t seed = 1;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("--out", a->out, "output folder (survey/ holds the virtual river, run/ the results)")->capture_default_str();
  sub->add_option("--preset", a->preset, "virtual river preset: reach (the demo) or small (quick look)")
      ->check(CLI::IsMember({"small", "reach"}))->capture_default_str();
  sub->add_option("--seed", a->seed, "random seed of the virtual river")->capture_default_str();
  sub->callback([a]() {
    const DemoResult r = RunDemo(a->out, a->preset, a->seed);
    std::cout << r.comparison_text;
    std::cout << "report: " << r.report_html << "\n";
  });
}

const bool kDemo = RegisterCommand({"demo", "Generate the virtual river, run the whole chain on it and compare with the truth", SetupDemo});

}  // namespace
}  // namespace rivermetry
