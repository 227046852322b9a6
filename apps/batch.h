// `rivermetry batch station.yaml`: a monitoring station's videos → a discharge time series and a rating curve.
//
//   <output_dir>/survey/                 the survey stages once (sfm, water_level, refraction, surface, sections;
//                                        apps/run_project.h), done.json when complete
//   <output_dir>/videos/<name>/          per video its own cached stages: water_level (the video's level: gauge,
//                                        survey or given), velocimetry/<name>/, discharge/<section>/; links to the
//                                        survey's folders; report/report.html (the run report of that video);
//                                        done.json, written last: status ok | failed, the reason, Q, u(Q) ...
//   <output_dir>/timeseries.csv          one row per video (failed ones too, with the reason)
//   <output_dir>/rating/                 the rating curve fitted to the videos' gaugings (`rivermetry rating`)
//   <output_dir>/report/station.html     hydrograph, rating curve, table, links to each video's report
//
// Steps (each idempotent; Snakemake's jobs call them one by one): survey, video (one), collect. A video whose
// done.json records the same inputs (file size and time of change, settings, level, survey, options) is not run
// again, failed or not (--retry-failed runs failed ones again); a killed batch resumes at the stage it was in. One
// video failing (its own input, or its processing) does not stop the others: it is recorded failed with the reason.
#pragma once

#include <string>
#include <vector>

#include "apps/station.h"
#include "core/config.h"

namespace rivermetry {

struct BatchOptions {
  bool force = false;         // re-run every stage
  bool retry_failed = false;  // run videos again whose done.json says failed (with unchanged inputs)
};

struct VideoOutcome {
  std::string name;
  std::string status;   // ok, failed
  std::string reason;
  bool ran = false;     // false: its done.json was current
  Json record;          // the done.json content
};

struct BatchResult {
  std::vector<VideoOutcome> videos;
  std::string timeseries_csv, report_html;
  int ok = 0, failed = 0, ran = 0;
  Json rating;          // summary of the rating fit (empty when too few gaugings)
};

// The survey stages; throws (InputError / ProcessingError) when the survey cannot be processed: no video can be then.
void RunSurveyStep(const Station& station, const BatchOptions& options);
// One video (by name); never throws for a problem of that video (it is recorded failed), only when the survey has
// not completed or the station itself is unusable.
VideoOutcome RunVideoStep(const Station& station, const std::string& name, const BatchOptions& options);
// The time series, the rating curve and the station report from every video's done.json (videos not yet processed
// are listed as such).
BatchResult RunCollectStep(const Station& station);
// All three in this process, videos one after the other.
BatchResult RunBatch(const Station& station, const BatchOptions& options);

// The same as Snakemake jobs: writes <output_dir>/snakemake/Snakefile (the shipped scripts/station.smk) and runs
// `snakemake` there (one job per step and video, --keep-going), then reads the results as RunCollectStep does.
struct SnakemakeEngineOptions {
  int cores = 2;            // --cores
  std::string profile;      // --profile (e.g. a Slurm profile); "" = local jobs
  int jobs = 0;             // --jobs with a profile (0: snakemake's default)
  std::string executable;   // the rivermetry binary the jobs run ("" = this one, /proc/self/exe)
};
BatchResult RunSnakemakeEngine(const Station& station, const BatchOptions& options, const SnakemakeEngineOptions& engine);

}  // namespace rivermetry
