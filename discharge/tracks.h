// Surface-velocity observations on the water plane, as the discharge stage consumes them.
//
// One record per track (or per track segment): its position on the water surface and its velocity, both in
// the projected world frame (E, N). The velocimetry stage writes its own, richer files; the discharge stage
// reads this minimal CSV:
//
//   x,y,vx_m_s,vy_m_s    (E, N in m; vE, vN in m/s; what WriteTracksCsv writes)
//   aliases accepted (older files): e|east|easting|x_m, n|north|northing|y_m,
//                                   vx|ve|v_e|vx_mps|u_east_ms|u_east_m_s, vy|vn|v_n|vy_mps|u_north_ms|u_north_m_s
// so the velocimetry stage's velocities.csv (track_id,X,Y,Z,vx_m_s,vy_m_s,...) and the virtual river's truth
// tracks (u_east_m_s, u_north_m_s) are read directly.
//
// If a `status` column exists (velocities.csv), only rows with status `kept` are read; the others (tracks
// rejected by the PTV filters, whose fields may be empty) are skipped and counted.
// '#' comment lines are allowed (core CSV rules). Non-finite values are an error naming file and line.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace rivermetry::discharge {

struct SurfaceTrack {
  Eigen::Vector2d position_in_world = Eigen::Vector2d::Zero();  // E, N on the water plane (m)
  Eigen::Vector2d velocity_m_s = Eigen::Vector2d::Zero();       // vE, vN (m/s)
};

std::vector<SurfaceTrack> ReadTracksCsv(const std::string& path, int* skipped_rows = nullptr);
void WriteTracksCsv(const std::string& path, const std::vector<SurfaceTrack>& tracks);

}  // namespace rivermetry::discharge
