// `rivermetry batch station.yaml` — a monitoring station: the survey once, then velocimetry and discharge per video,
// then the discharge time series, the rating curve and the station report (apps/batch.h; docs/station.md).
//
//   rivermetry batch station.yaml                          everything here, videos one after the other
//   rivermetry batch station.yaml --engine snakemake --cores 8          the videos as Snakemake jobs
//   rivermetry batch station.yaml --engine snakemake --profile slurm    ... on a Slurm cluster (scripts/snakemake/)
//   rivermetry batch station.yaml --step survey | --step video --video NAME | --step collect   (what a job runs)
//   rivermetry batch station.yaml --list-videos            one name per line (times and problems in the log)
#include <iostream>

#include <CLI/CLI.hpp>

#include "apps/batch.h"
#include "apps/command.h"
#include "core/error.h"
#include "core/log.h"
#include "core/time_util.h"

namespace rivermetry {
namespace {

void SetupBatch(CLI::App* sub) {
  struct Args {
    std::string station, step = "all", video, engine = "local";
    bool list = false;
    BatchOptions options;
    SnakemakeEngineOptions snakemake;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("station", a->station, "station file (YAML; examples/station.yaml)")->required();
  sub->add_option("--step", a->step, "all (default), survey, video (one, --video) or collect")
      ->check(CLI::IsMember({"all", "survey", "video", "collect"}));
  sub->add_option("--video", a->video, "the video of --step video (a name from --list-videos)");
  sub->add_flag("--list-videos", a->list,
                "print the names of the videos, one per line, and exit (their times and any problem go to the log)");
  sub->add_flag("--force", a->options.force, "run every stage again, unchanged or not");
  sub->add_flag("--retry-failed", a->options.retry_failed, "run the videos that failed again (inputs unchanged)");
  sub->add_option("--engine", a->engine, "local (this process) or snakemake (one job per video)")
      ->check(CLI::IsMember({"local", "snakemake"}));
  sub->add_option("--cores", a->snakemake.cores, "snakemake: cores for the jobs (--cores)")->check(CLI::PositiveNumber);
  sub->add_option("--profile", a->snakemake.profile,
                  "snakemake: a profile folder (e.g. scripts/snakemake/slurm for a Slurm cluster)");
  sub->add_option("--jobs", a->snakemake.jobs, "snakemake with a profile: jobs at once (--jobs)")
      ->check(CLI::PositiveNumber);
  sub->callback([a]() {
    const Station s = ReadStation(a->station);
    if (a->list) {
      for (const auto& v : s.videos) {
        std::cout << v.name << "\n";
        LogInfo("{}: {}, level from {}, {}{}", v.name, v.time_unix_s ? FormatIsoTime(*v.time_unix_s) : "no time",
                v.level_from, v.video.method, v.problem.empty() ? "" : "; not processed: " + v.problem);
      }
      return;
    }
    if (a->step != "video" && !a->video.empty()) ThrowInput("--video is for --step video");
    if (a->engine == "snakemake") {
      if (a->step != "all") ThrowInput("--engine snakemake runs the whole batch (no --step)");
      const BatchResult r = RunSnakemakeEngine(s, a->options, a->snakemake);
      std::cout << fmt::format("{} videos: {} with a discharge, {} failed; {}\n", r.videos.size(), r.ok, r.failed,
                               r.report_html);
      return;
    }
    if (a->step == "survey") {
      RunSurveyStep(s, a->options);
      std::cout << "survey complete: " << s.survey.output_dir << "\n";
    } else if (a->step == "video") {
      if (a->video.empty()) ThrowInput("--step video needs --video NAME (see --list-videos)");
      const VideoOutcome o = RunVideoStep(s, a->video, a->options);
      std::cout << fmt::format("video '{}': {}{}{}\n", o.name, o.status, o.reason.empty() ? "" : ": ", o.reason);
    } else {
      const BatchResult r = a->step == "collect" ? RunCollectStep(s) : RunBatch(s, a->options);
      for (const auto& v : r.videos)
        if (v.status != "ok") std::cerr << fmt::format("video '{}': {}: {}\n", v.name, v.status, v.reason);
      std::cout << fmt::format("{} videos ({} run now): {} with a discharge, {} failed; wrote {} and {}\n",
                               r.videos.size(), r.ran, r.ok, r.failed, r.timeseries_csv, r.report_html);
    }
  });
}

const bool kBatch = RegisterCommand(
    {"batch", "A monitoring station: many videos -> discharge time series, rating curve, station report", SetupBatch});

}  // namespace
}  // namespace rivermetry
