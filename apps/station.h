// The station file of `rivermetry batch` (YAML; a commented example is examples/station.yaml): one survey, reused
// for every video of a monitoring station, and the videos with their times and water levels.
//
//   name: my-station                 (optional: the file's stem)
//   crs: EPSG:32633
//   output_dir: station_out          (relative to the station file)
//   survey:                          a `rivermetry run` project's keys (inputs: photos, gcps, sections ...; the option
//     inputs: {...}                  blocks sfm, ptv, lspiv, stiv, discharge ...) without videos, or the path of a
//     ptv: {...}                     project file (whose videos are then ignored, with a warning)
//   videos:                          entries of one `file:` or a `glob:` each, with the video settings of a project's
//     - glob: videos/cam1_*.mp4      videos (camera, gcp_observations or pose, method, intrinsics, moving) and:
//       time: {from: filename, pattern: "cam1_%Y%m%dT%H%M%SZ"}   | {from: container} (the recording time the camera
//                                    wrote) | {from: csv, file: times.csv} (columns file,time) | "2026-06-01T12:00:00Z"
//       level: gauge                 gauge (default when levels.gauge is set) | survey (the survey's own water level,
//                                    for survey-day videos) | a number in m (with level_std_m)
//   levels:
//     gauge: gauge.csv               time,level_m[,u_level_m] (core/level_series.h)
//     std_m: 0.005                   added in quadrature to the gauge's own uncertainty (datum, sensor); required
//                                    when the file has no uncertainty column
//     max_gap_s: 3600                a video between two gauge readings farther apart has no level
//     tolerance_s: 0                 how far before the first / after the last reading a video may be
//   section: best                    which section's discharge is the station's: a section name, or best (per video
//                                    the one with the largest measured share of Q)
//   rating: {...}                    options of the rating curve (`rivermetry rating`)
//
// Problems of one video (no time found, a duplicate, no gauge level at its time) do not stop the batch: the video is
// listed with the problem and not processed. Problems of the file itself are InputErrors naming file and key.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "apps/project.h"
#include "core/config.h"

namespace rivermetry {

struct StationVideo {
  std::string name;          // its folder: <output_dir>/videos/<name> (the file's stem, made unique)
  ProjectVideo video;        // settings; video.name == name, video.file the absolute path
  std::string entry;         // "videos[i]" of the station file
  std::optional<double> time_unix_s;
  std::string time_source;   // "filename", "container", "csv" or "given"
  std::string level_from;    // "gauge", "survey" or "given"
  double level_m = 0, level_std_m = 0;  // level_from == "given"
  std::string problem;       // non-empty: not processed (the reason)
};

struct Station {
  std::string file, base_dir, name, crs, output_dir;
  Project survey;                   // survey.output_dir = <output_dir>/survey; no videos
  std::vector<StationVideo> videos; // by time (videos without a time last), then name
  std::string gauge_csv;            // "" when no gauge
  double gauge_std_m = 0, gauge_max_gap_s = 3600, gauge_tolerance_s = 0;
  std::string section = "best";
  YAML::Node rating;                // the rating options block
};

Station ReadStation(const std::string& path);

}  // namespace rivermetry
