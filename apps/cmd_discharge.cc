// `rivermetry discharge` — discharge by the velocity-area method (ISO 748) with the velocity coefficient and
// a Monte Carlo uncertainty budget, from a section profile, surface-velocity tracks and the water level.
// Library: discharge/discharge_stage.h (RunDischargeStage). Outputs: discharge.json, stations.csv,
// discharge.svg and options.json in --out.
#include <iostream>
#include <map>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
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
    std::string fill, method, model;
    int stations = 0, min_tracks = 0, draws = 0;
    double z0 = 0;
    double spacing = 0, max_distance = 0, window = 0, coefficient = 0, coefficient_std = 0, ks = 0,
           power_exponent = 0, bed_std = 0;
    uint64_t seed = 0;
    bool no_budget = false;
  };
  auto a = std::make_shared<Args>();
  std::map<std::string, CLI::Option*> opt;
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
  sub->add_option("--config", a->config, "YAML file with discharge options (keys as in options.json)");
  opt["stations"] = sub->add_option("--stations", a->stations, "number of verticals including both water edges (default 25)");
  opt["spacing"] = sub->add_option("--spacing", a->spacing, "vertical spacing in m (overrides --stations)");
  opt["max-distance"] = sub->add_option("--max-distance", a->max_distance, "max distance of a track from the section line, m (default 1)");
  opt["window"] = sub->add_option("--window", a->window, "half-width of a station's track window along the section, m (0: half spacing)");
  opt["min-tracks"] = sub->add_option("--min-tracks", a->min_tracks, "tracks needed for a measured station (default 3)");
  sub->add_option("--fill", a->fill, "unmeasured stations: depth-law, interpolate or zero")
      ->check(CLI::IsMember({"depth-law", "interpolate", "zero"}));
  sub->add_option("--method", a->method, "integration: mid or mean (section)")->check(CLI::IsMember({"mid", "mean"}));
  sub->add_option("--coefficient-model", a->model, "velocity coefficient: constant, power or log")
      ->check(CLI::IsMember({"constant", "power", "log"}));
  opt["coefficient"] = sub->add_option("--coefficient", a->coefficient, "constant velocity coefficient in (0, 1.2] (default 0.85)");
  opt["coefficient-std"] = sub->add_option("--coefficient-std", a->coefficient_std, "standard uncertainty of the coefficient (default 0.03)");
  opt["ks"] = sub->add_option("--ks", a->ks, "log law: equivalent sand roughness ks in m (default 0.05)");
  opt["z0"] = sub->add_option("--z0", a->z0, "log law: roughness length z0 in m (overrides --ks)");
  opt["power-exponent"] = sub->add_option("--power-exponent", a->power_exponent, "power law: exponent 1/m (default 1/7)");
  opt["draws"] = sub->add_option("--draws", a->draws, "Monte Carlo draws (default 2000, 0 = none)");
  opt["seed"] = sub->add_option("--seed", a->seed, "Monte Carlo seed (default 1)");
  opt["bed-std"] = sub->add_option("--bed-std", a->bed_std, "bed elevation standard uncertainty, m (default 0.02)");
  sub->add_flag("--no-budget", a->no_budget, "skip the one-source-at-a-time uncertainty budget");
  sub->callback([a, opt]() {
    auto given = [&](const char* n) { return opt.at(n)->count() > 0; };
    discharge::DischargeOptions o;
    if (!a->config.empty()) {
      const YAML::Node root = LoadYamlFile(a->config);
      YamlReader y(root, a->config);
      o = discharge::DischargeOptionsFromYaml(y.Has("discharge") ? y.Child("discharge") : y);
    }
    if (given("stations")) o.station_count = a->stations;
    if (given("spacing")) o.station_spacing_m = a->spacing;
    if (given("max-distance")) o.max_distance_to_section_m = a->max_distance;
    if (given("window")) o.station_window_m = a->window;
    if (given("min-tracks")) o.min_tracks_per_station = a->min_tracks;
    if (!a->fill.empty()) o.fill = discharge::ParseFillMethod(a->fill);
    if (!a->method.empty()) o.method = discharge::ParseIntegrationMethod(a->method);
    if (!a->model.empty()) o.coefficient.model = discharge::ParseCoefficientModel(a->model);
    if (given("coefficient")) o.coefficient.constant = a->coefficient;
    if (given("coefficient-std")) o.coefficient.standard_uncertainty = a->coefficient_std;
    if (given("ks")) o.coefficient.roughness_ks_m = a->ks;
    if (given("z0")) o.coefficient.roughness_z0_m = a->z0;
    if (given("power-exponent")) o.coefficient.power_law_exponent = a->power_exponent;
    if (given("draws")) o.monte_carlo_draws = a->draws;
    if (given("seed")) o.seed = a->seed;
    if (given("bed-std")) o.bed_std_m = a->bed_std;
    if (a->no_budget) o.uncertainty_budget = false;
    const bool several = a->in.section_id.empty() &&
                         (a->profiles.size() > 1 || discharge::ProfileCsvSectionIds(a->profiles.front()).size() > 1);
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
