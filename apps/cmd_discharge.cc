// `rivermetry discharge` — discharge by the velocity-area method (ISO 748) with the velocity coefficient and
// a Monte Carlo uncertainty budget, from a section profile, surface-velocity tracks and the water level.
// Library: discharge/discharge_stage.h (RunDischargeStage). Outputs: discharge.json, stations.csv,
// discharge.svg and options.json in --out.
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "apps/option_flags.h"
#include "core/config.h"
#include "core/error.h"
#include "discharge/discharge_stage.h"

namespace rivermetry {
namespace {

void SetupDischarge(CLI::App* sub) {
  struct Args {
    discharge::DischargeStageInputs in;
    std::vector<std::string> profiles;
    std::string out, config;
    discharge::DischargeOptions options;
    OptionTable table;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("--profile", a->profiles,
                  "section profile CSV(s): [section|id,][station|station_m,]X,Y,Z; several sections go to "
                  "--out/<section id>/ plus a summary")
      ->required();
  sub->add_option("--section", a->in.section_id, "section id when the profile CSV holds several (column section|id)");
  sub->add_option("--tracks", a->in.tracks_csv, "tracks CSV: x,y,vx,vy (or velocimetry velocities.csv)")->required();
  sub->add_option("--water-level-json", a->in.water_level_json,
                  "water-level JSON {water_level_m, standard_uncertainty_m} (bathymetry stage output)");
  sub->add_option("--water-level", a->in.water_level_m, "water level (m, same datum as the profile)");
  sub->add_option("--water-level-std", a->in.water_level_std_m, "standard uncertainty of the water level (m)");
  sub->add_option("--out", a->out, "output directory")->required();
  sub->add_option("--config", a->config,
                  "YAML file with discharge options (keys as in options.json; the flags given override it)");
  discharge::DescribeOptions(a->table.Root(), a->options);
  auto flags = std::make_shared<OptionFlags>(sub, a->table);
  sub->callback([a, flags]() {
    discharge::DischargeOptions o = a->options;
    if (!a->config.empty()) {
      o = discharge::ReadDischargeConfigFile(a->config);
      OptionTable t;
      discharge::DescribeOptions(t.Root(), o);
      flags->ApplyGiven(t);
    }
    o.Check();
    const bool several = discharge::HoldsSeveralSections(a->profiles, a->in.section_id);
    if (several) {
      const discharge::SectionsSummary s = discharge::RunDischargeStageSections(a->profiles, a->in, o, a->out);
      for (const auto& r : s.sections)
        std::cout << fmt::format("{}: Q = {:.4f} m^3/s, u(Q) = {:.4f}, 95 % [{:.4f}, {:.4f}], {} warnings\n",
                                 r.section_id, r.discharge_m3s, r.uncertainty.std_m3s, r.uncertainty.p025_m3s,
                                 r.uncertainty.p975_m3s, r.warnings.size());
      for (const auto& [id, err] : s.failed) std::cout << fmt::format("{}: skipped: {}\n", id, err);
      std::cout << fmt::format("{} sections: mean Q = {:.4f} m^3/s, spread {:.4f}; wrote {}\n", s.sections.size(),
                               s.mean_discharge_m3s, s.spread_std_m3s, a->out);
      return;
    }
    a->in.profile_csv = a->profiles.front();
    const discharge::DischargeReport r = discharge::RunDischargeStage(a->in, o, a->out);
    std::cout << fmt::format("Q = {:.4f} m^3/s ({}), u(Q) = {:.4f} m^3/s, 95 % interval [{:.4f}, {:.4f}], "
                             "{} of {} stations measured, {} warnings; wrote {}\n",
                             r.discharge_m3s, discharge::IntegrationMethodName(r.method), r.uncertainty.std_m3s,
                             r.uncertainty.p025_m3s, r.uncertainty.p975_m3s, r.measured_stations, r.stations.size(),
                             r.warnings.size(), a->out);
  });
}

const bool kDischarge = RegisterCommand(
    {"discharge", "Discharge by the velocity-area method with uncertainty (profile + tracks + water level)",
     SetupDischarge});

}  // namespace
}  // namespace rivermetry
