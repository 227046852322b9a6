// The PTV stage as `rivermetry ptv` and `rivermetry run` call it (COLMAP's controllers are the model): the
// stage's inputs as files, its options (PTV, search mask, resection), one call that checks every input before
// any work or output, resolves the camera, the water level, the pose and the search mask, runs RunPtv and
// writes the outputs.
//
//   camera      a camera file, or the camera of a pyorc configuration
//   water level a number, a water-level JSON (the water-level stage's), or the pyorc z_0
//   pose        first given of: a pose JSON; GCPs with their pixels (resection, writes resection.json); the
//               pyorc GCPs; per-frame poses (moving camera: also the first frame's pose). With intrinsics =
//               estimate, GCPs on one plane give the focal and the pose (planar pose, planar_pose.json)
//   mask        first given of: a mask image, a surface mesh or cloud clipped at the water level, a water
//               polygon, the pyorc bounding box
//
// Outputs in out_dir: those of WritePtvOutputs (tracks, velocities.csv, pictures, summary.json) and
// options.json with every option of the stage; resection.json when the pose came from GCPs.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/options.h"
#include "velocimetry/planar_pose.h"
#include "velocimetry/ptv.h"
#include "velocimetry/resection.h"
#include "velocimetry/search_mask.h"

namespace rivermetry {

struct PtvStageOptions {
  PtvOptions ptv;
  SearchMaskOptions mask;       // water_level_m comes from the stage's water level
  ResectionOptions resection;
  void Check() const;
};
// PtvOptions' fields at the top level, `mask.*` and `resection.*` below (project file: the `ptv:` block).
void DescribeOptions(OptionGroup g, PtvStageOptions& o);

struct PtvStageInputs {
  std::string video;            // a video file or a folder of frames (required)
  std::string label;            // names the video in messages (default: the video path)
  std::string camera_file;      // OpenCV YAML, interior orientation YAML or a COLMAP camera line
  // "given": the camera file's (or pyorc's) intrinsics; "estimate": planar pose, focal and pose from >= 4 GCPs
  // on one plane (the water surface), camera file optional (its lens is kept, its focal the fallback where the
  // GCPs do not determine one; without it: the video's frame size, square pixels, centred principal point).
  std::string intrinsics = "given";
  std::string pyorc_config;     // pyorc camera configuration JSON: fills camera, GCPs, level, mask and CRS not given
  std::string pose_json;        // given pose (cam_from_world), instead of resection
  std::string gcps_csv;         // GCPs id,X,Y,Z ...
  std::string gcp_pixels_csv;   // ... with their pixels image,id,x,y in the first used frame (resection)
  std::string gcp_image;        // selects the rows of gcp_pixels_csv ("" = all)
  std::string poses_csv;        // per-frame poses frame,qw,qx,qy,qz,tx,ty,tz (moving camera)
  std::string mask_image;       // search mask image (non-zero = water)
  std::string mesh_ply;         // surface mesh (world) clipped below the water level
  std::string cloud_ply;        // surface cloud (world) clipped below the water level
  std::string water_polygon_csv;  // water outline X,Y (world)
  double water_level_m = std::numeric_limits<double>::quiet_NaN();  // wins over water_level_json
  std::string water_level_json;   // {"water_level_m": ...}
  bool moving_camera = false;   // co-register the frames whatever the options say
  std::string crs;              // CRS of the world coordinates for the GeoJSON (default: the pyorc crs)
};

// The inputs of a video stage (ptv, lspiv, stiv) resolved: camera, pose, water plane, search mask.
struct ResolvedVideoInputs {
  PtvInputs inputs;             // camera, cam_from_world (first used frame), per-frame poses, water plane, mask
  double water_level_m = 0;
  bool resected = false;        // the pose came from GCPs: `resection` holds the report (resection.json)
  ResectionReport resection;
  bool planar = false;          // intrinsics = estimate: `planar_pose` holds the report (planar_pose.json)
  PlanarPoseReport planar_pose;
  std::string crs;              // the given CRS, else the pyorc configuration's
  Json summary_extra;           // water level and its source, pose source, resection, search mask
};

// Checks every input of a video stage before any output (`stage` names it in messages: "ptv", "lspiv",
// "stiv"), reads the camera and the water level, resects the camera from GCPs when asked and builds the
// search mask. Writes nothing. InputError naming the file, the field or the value for any unusable input.
ResolvedVideoInputs ResolveVideoInputs(const std::string& stage, const PtvStageInputs& inputs, int first_frame,
                                       const SearchMaskOptions& mask, const ResectionOptions& resection);

// Writes what the resolution computed and other stages or the user read: resection.json when resected,
// planar_pose.json (estimated camera, pose, focal +- std, validity) with intrinsics = estimate.
void WriteResolvedInputs(const std::string& out_dir, const ResolvedVideoInputs& resolved);

struct PtvStageResult {
  PtvReport report;
  Json summary;                 // summary.json: the report, the water level, the pose and the mask used
};

// InputError for any missing or inconsistent input before anything is computed or written; ProcessingError
// when no track survived (after writing the outputs, for diagnosis).
PtvStageResult RunPtvStage(const PtvStageInputs& inputs, const PtvStageOptions& options, const std::string& out_dir);

// Concatenates several videos' velocities.csv (same header) into one file for the discharge stage.
void MergeVelocityFiles(const std::vector<std::string>& files, const std::string& out);

}  // namespace rivermetry
