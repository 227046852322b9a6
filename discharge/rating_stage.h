// The rating-curve stage as the CLI (`rivermetry rating`), Python (rivermetry.rating) and the batch runner call
// it: gaugings (and optionally the section profile for the prior of h0) in, the fitted curve out.
//
// Inputs
//   gaugings CSV   columns (case-insensitive): `time` (optional, ISO 8601, reported only), the stage `h_m` (or
//                  `level_m`, `h`), the discharge `Q_m3s` (or `Q`), its standard uncertainty `u_Q_m3s` (or
//                  `u_Q_percent`, % of Q), optional `u_h_m` (standard uncertainty of the stage) and optional `use`
//                  (0/1: 0 = excluded by the user). Errors are InputErrors naming the file, line, column and
//                  value: non-numeric cells, Q <= 0, u <= 0, u(h) < 0, fewer than 3 usable gaugings, a stage below
//                  the prior h0 (the profile's lowest bed point minus 3 h0_prior_std_m).
//   profile CSV    optional, the discharge stage's section profile (section_profile.h): its lowest bed point is
//                  the prior mean of h0 of the first control.
// Outputs in out_dir: rating.json, rating_curve.csv, gaugings_residuals.csv, rating.svg, options.json.
#pragma once

#include <string>
#include <vector>

#include "core/config.h"
#include "discharge/rating_curve.h"
#include "discharge/section_profile.h"

namespace rivermetry::discharge {

struct RatingStageInputs {
  std::string gaugings_csv;  // required
  std::string profile_csv;   // optional
  std::string section_id;    // selects one section of a profile CSV that holds several (optional)
};

// The gaugings CSV (see above). Each gauging's `source` is "<file>:<line>".
std::vector<Gauging> ReadGaugingsCsv(const std::string& path);

// The files of a fit: rating.json, rating_curve.csv, gaugings_residuals.csv, rating.svg.
void WriteRatingOutputs(const RatingReport& report, const std::string& out_dir);
// rating_curve.csv: h_m,Q_m3s,Q_median_m3s,p025_m3s,p975_m3s,total_p025_m3s,total_p975_m3s,extrapolated.
std::vector<std::string> RatingCurveHeader();
// gaugings_residuals.csv: time,h_m,Q_m3s,u_Q_m3s,u_h_m,Q_fit_m3s,residual_m3s,total_std_m3s,standardised_residual,
// studentised_residual,outlier,status,reason,source.
std::vector<std::string> GaugingResidualsHeader();
std::string RatingPlotSvg(const RatingReport& report);

// Files in, files out.
RatingReport RunRatingStage(const RatingStageInputs& inputs, const RatingOptions& options, const std::string& out_dir);

// Gaugings in memory (the batch runner's own list); `profile` (may be null) gives the prior of h0. Writes the same
// files; `inputs` is recorded in options.json under "inputs".
RatingReport RunRatingStage(const std::vector<Gauging>& gaugings, const SectionProfile* profile,
                            const RatingOptions& options, const std::string& out_dir,
                            const Json& inputs = Json::object());

// The log-log slope of the section's Manning conveyance K(h) = integral of max(0, h - z)^(5/3) d(station) against
// h - h0_m, least squares over 40 stages evenly spread in [h_lo_m, h_hi_m]: the exponent a channel control of this
// section has with one roughness and slope (5/3 for a rectangle, 8/3 for a triangle). InputError when h_lo_m <= h0_m
// or the section is dry at h_lo_m.
double ConveyanceExponent(const SectionProfile& profile, double h0_m, double h_lo_m, double h_hi_m);

// A --config YAML: its `rating:` mapping when it has one, else the whole file (keys as in options.json).
RatingOptions ReadRatingConfigFile(const std::string& path);

}  // namespace rivermetry::discharge
