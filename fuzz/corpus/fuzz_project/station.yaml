# rivermetry station file: `rivermetry batch station.yaml` (docs/station.md)
#
# A monitoring station: the site is surveyed once (photos, GCPs, water line, sections), then a fixed camera records a
# clip every 15 minutes (or a UAV team comes back every week). The batch runs the survey stages once, then
# velocimetry + discharge per video, each video in its own cached folder of output_dir/videos/, then writes the
# discharge time series (timeseries.csv), the rating curve (rating/) and the station report (report/station.html).
# Adding videos runs only the new ones; a killed batch resumes. Paths are relative to this file; unknown keys are
# errors.

name: Freiberger Mulde gauge 2           # the report's title (default: this file's stem)
crs: EPSG:32633                          # projected CRS of the GCPs (overrides the survey's)
output_dir: station_out

# The survey: the keys of a `rivermetry run` project file (examples/project.yaml: inputs and the option blocks sfm,
# water_level, refraction, surface, sections, ptv, lspiv, stiv, discharge) without videos; or the path of a project
# file (`survey: project.yaml`, whose own videos are then ignored). The ptv/lspiv/stiv/discharge blocks apply to every
# video of the station.
survey:
  inputs:
    photos: photos
    camera: cameras/survey_camera.yaml
    gcps: gcps.csv
    gcp_observations: gcp_observations.csv
    waterline_observations: waterline_observations.csv   # the survey day's level (or water_level_m)
    sections: sections.geojson           # the sections must reach above the highest level of the station: a level
                                         # above a section's surveyed ends is not extrapolated (that video is failed)
  ptv:
    background: auto                     # a fixed camera: static background removed
  discharge:
    station_count: 25                    # verticals across the section

# The videos: entries of one `file:` or a `glob:` each, with the settings of a project's videos (camera,
# gcp_observations or pose, method ptv | lspiv | stiv, intrinsics given | estimate, moving) and their time and level.
videos:
  - glob: videos/cam1_*.mp4              # sorted by time; the folder name is the file's stem
    time: {from: filename, pattern: "cam1_%Y%m%dT%H%M%SZ"}   # %Y %m %d %j %H %M %S, * for any text; UTC
    camera: cameras/cam1.yaml
    gcp_observations: cam1_gcps.csv      # GCP pixels in the first frame: the camera's pose is resected per video
    # pose: cam1_pose.json               # or its pose, when it is known and the camera does not move
    method: ptv
  - file: videos/survey_day.mp4
    time: 2026-06-01T10:30:00Z           # one video: its time as ISO 8601
    camera: cameras/cam1.yaml
    gcp_observations: cam1_gcps.csv
    level: survey                        # the survey's own water level (from the water line)
  # - glob: uav/*.MP4
  #   time: {from: container}            # the recording time the camera wrote into the file (creation_time)
  #   time: {from: csv, file: times.csv} # or a CSV with columns file,time
  #   level_m: 100.62                    # or a level measured by hand, with its standard uncertainty
  #   level_std_m: 0.01

# Water levels for the videos (the default source of every video without level / level_m).
levels:
  gauge: gauge.csv                       # time,level_m[,u_level_m]: a logger's export, same datum as the GCPs
  std_m: 0.005                           # added in quadrature to the gauge's u_level_m (datum tie, sensor drift)
  max_gap_s: 3600                        # a video between readings farther apart than this has no level (failed)
  tolerance_s: 0                         # how far before the first / after the last reading a video may be

section: best                            # the station's section: a section's name, or best (per video the section
                                         # with the largest measured share of Q)

rating:                                  # the rating curve (`rivermetry rating`; docs/discharge.md)
  controls: auto
