// `rivermetry rating` — the stage-discharge rating curve of a gauging station: a segmented power law (1 to 3
// controls, BaRatin's formulation) fitted to gaugings weighted by their u(Q), with a Bayesian (MCMC) 95 % band,
// residuals and outliers per gauging, and the gauged range. Library: discharge/rating_stage.h (RunRatingStage).
// Outputs: rating.json, rating_curve.csv, gaugings_residuals.csv, rating.svg and options.json in --out.
#include <algorithm>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>

#include "apps/command.h"
#include "apps/option_flags.h"
#include "core/config.h"
#include "core/error.h"
#include "discharge/rating_stage.h"

namespace rivermetry {
namespace {

void SetupRating(CLI::App* sub) {
  struct Args {
    discharge::RatingStageInputs in;
    std::string out, config;
    discharge::RatingOptions options;
    OptionTable table;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("--gaugings", a->in.gaugings_csv,
                  "gaugings CSV: [time,]h_m|level_m|h,Q_m3s|Q,u_Q_m3s|u_Q_percent[,u_h_m][,use]")
      ->required();
  sub->add_option("--profile", a->in.profile_csv,
                  "section profile CSV ([section|id,][station|station_m,]X,Y,Z): its lowest bed point is the prior of "
                  "h0 of the first control");
  sub->add_option("--section", a->in.section_id, "section id when the profile CSV holds several (column section|id)");
  sub->add_option("--out", a->out, "output directory")->required();
  sub->add_option("--config", a->config,
                  "YAML file with rating options (keys as in options.json; the flags given override it)");
  discharge::DescribeOptions(a->table.Root(), a->options);
  auto flags = std::make_shared<OptionFlags>(sub, a->table);
  sub->callback([a, flags]() {
    discharge::RatingOptions o = a->options;
    if (!a->config.empty()) {
      o = discharge::ReadRatingConfigFile(a->config);
      OptionTable t;
      discharge::DescribeOptions(t.Root(), o);
      flags->ApplyGiven(t);
    }
    o.Check();
    const discharge::RatingReport r = discharge::RunRatingStage(a->in, o, a->out);
    std::string params;
    for (const auto& c : r.control)
      params += fmt::format("; {} a = {:.4g}, b = {:.3f}, h0 = {:.3f} m", discharge::ControlTypeName(c.type), c.a, c.b,
                            c.h0_m);
    std::cout << fmt::format(
        "{} control(s) ({}){}; {} of {} gaugings used ({} outliers), gauged range [{:.3f}, {:.3f}] "
        "m, max R-hat {:.3f}, {} warnings; wrote {}\n",
        r.controls, r.controls_choice, params, r.gaugings_used, r.gaugings_total,
        std::count_if(r.gaugings.begin(), r.gaugings.end(),
                      [](const discharge::GaugingResidual& g) { return g.outlier; }),
        r.h_min_m, r.h_max_m, r.mcmc.max_rhat, r.warnings.size(), a->out);
  });
}

const bool kRating = RegisterCommand(
    {"rating", "Stage-discharge rating curve from gaugings (segmented power law, Bayesian 95 % band)", SetupRating});

}  // namespace
}  // namespace rivermetry
