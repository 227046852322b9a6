// `rivermetry simulate --preset station`: a gauging station on the virtual river. The same reach (same bed,
// banks and GCPs) is seen at several stages (SceneOptions::stage_offset_m) by one fixed bank camera that
// never moves, with a water-level gauge and the true rating curve.
//
// Output layout (documented in docs/simulation.md):
//   DIR/photos, gcps.csv, gcp_observations.csv, gnss.csv, waterline_observations.csv, cameras/survey_camera.yaml
//                                          the survey day at water_level_m: exactly the "small" preset's
//                                          survey (no survey videos), truth/truth.json as GenerateSurvey writes it
//   DIR/sections.geojson                   the truth's section lines (XS1..XS5) as LineStrings (property "name")
//   DIR/videos/station_<YYYYmmddTHHMMSS>Z.mp4   the station videos, one pose for all
//   DIR/videos/station_<time>Z_gcps.csv    image,id,x,y: noise-free projections (as the survey videos' GCP
//                                          files) of the GCPs dry at that video's stage (by gcp_dry_margin_m)
//                                          and visible in its frame 0
//   DIR/videos/station_gcp_observations.csv     the same for the survey day (reference level): the camera does
//                                          not move, so these pixels hold for every video, also where a GCP is
//                                          flooded later (at high stages only far-bank GCPs stay dry, nearly
//                                          collinear in this view: no resection from them alone)
//   DIR/cameras/station_camera.yaml        OpenCV intrinsics of the station camera
//   DIR/cameras/station_pose.json          its true pose {"qvec_wxyz", "tvec"} (cam_from_world)
//   DIR/gauge.csv                          time,level_m,u_level_m every gauge_interval_min (noisy gauge)
//   DIR/station.yaml                       a station project (survey inputs, the video glob, the gauge)
//   DIR/truth/station.json                 per video: file, time, true level, true Q, pose, dry GCPs; rating
//   DIR/truth/rating_curve.csv             h_m,Q_m3s from h0 to bank-full (1 cm steps)
//   DIR/truth/tracks_station_<time>Z.csv   particle tracks per video (as truth/tracks_<view>.csv)
//   DIR/frames/station_<time>Z_0000.png    first frame of each video (lossless)
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "simulation/survey.h"

namespace rivermetry {

struct StationOptions {
  // The survey day (photos, GCPs, water line at water_level_m): the "small" preset without its videos.
  // Its scene (bed, banks, discharge at water_level_m) is the station's; its video_* fields give the
  // station camera (the survey's fixed bank view), its `video` block the station videos' content.
  SurveyOptions survey = SurveyPreset("small");
  // Stages of the station videos, metres above water_level_m, ascending. The flood wave visits them rising,
  // then (videos_per_level = 2) falling again: each level is filmed once on each limb.
  std::vector<double> stage_offsets_m = {-0.25, 0.0, 0.3, 0.55, 0.8};
  int videos_per_level = 2;                          // 1 (rising limb only) or 2 (rising and falling)
  std::string start_time = "2026-06-01T00:00:00Z";   // UTC time of the first video (ISO 8601, ...Z)
  double video_interval_h = 6.0;                     // time between successive videos
  double gauge_interval_min = 15.0;                  // gauge.csv sampling interval
  double gauge_sigma_m = 0.003;                      // Gaussian noise of the gauge readings (= u_level_m)
  double gcp_dry_margin_m = 0.05;                    // a GCP counts as dry when this far above the water
  int min_dry_gcps = 4;                              // fewer dry visible GCPs on the survey day: InputError
  bool survey_photos = true;                         // false: skip the survey (tests of the station part only)
  uint64_t seed = 1;                                 // all random draws (survey, particles per video, gauge)
  int threads = 2;                                   // rendering threads
  void Check() const;                                // throws InputError naming the field and value
};

// The station preset's defaults (the "small" survey, 5 levels x 2 videos of 2.5 s at 640x360).
StationOptions StationPreset();

struct StationVideoTruth {
  std::string file;          // relative to the output directory
  std::string time;          // ISO 8601 UTC
  double stage_offset_m = 0;
  double level_m = 0;        // true water level
  double discharge_m3s = 0;  // true discharge Q(level) of the rating curve
  std::vector<std::string> dry_gcps;  // GCPs above the water (by gcp_dry_margin_m) at this stage
};

struct StationReport {
  std::string out_dir;
  std::vector<StationVideoTruth> videos;
  int gauge_readings = 0;
  int gcp_observations = 0;
  double bank_full_level_m = 0;
  double seconds_survey = 0;
  double seconds_videos = 0;
  double seconds_total = 0;
};

// `rivermetry simulate --preset station`'s flags over StationPreset(): seed, threads, water_level_m,
// discharge_m3s (both at the reference stage), duration_s, video_content, texture_renewal_s. A request
// without videos is an InputError (the station is its videos).
StationOptions StationOptionsOf(const SimulateRequest& request);

// Generates the station into out_dir (created if needed).
StationReport GenerateStation(const StationOptions& options, const std::string& out_dir);

}  // namespace rivermetry
