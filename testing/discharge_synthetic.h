// Synthetic discharge inputs from the virtual river (simulation/scene.h), for tests and benchmarks: a profile cut
// from the true bed and surface-velocity tracks drawn from the true surface velocity field with realistic noise,
// outliers and unmeasured shallow margins. Test support (testing/): no library includes it.
#pragma once

#include <cstdint>
#include <vector>

#include "discharge/section_profile.h"
#include "discharge/tracks.h"
#include "simulation/scene.h"

namespace rivermetry::discharge {

struct SyntheticTrackOptions {
  int count = 400;                  // tracks drawn per section
  double band_m = 0.5;              // tracks lie within +-band_m of the section line (perpendicular to it)
  double velocity_noise_mps = 0.03;  // Gaussian noise per velocity component
  double outlier_fraction = 0.02;   // share of wild tracks (random direction, up to 3x the local speed)
  double min_depth_m = 0.15;        // no tracks where the water is shallower (slow margins go unmeasured)
  double gap_from = -1, gap_to = -1;  // optional unmeasured stretch as fractions of the line (e.g. 0.2..0.3)
  uint64_t seed = 7;                // random seed
  void Check() const;
};

std::vector<SurfaceTrack> SampleSyntheticTracks(const VirtualRiver& river, const SectionLine& line,
                                                const SyntheticTrackOptions& options);

// Profile along the line from the true bed/bank surface every `step_m` (stations from line.a), optionally with
// Gaussian bed noise (seeded).
SectionProfile ProfileFromVirtualRiver(const VirtualRiver& river, const SectionLine& line, double step_m,
                                       double bed_noise_m = 0.0, uint64_t seed = 11);

}  // namespace rivermetry::discharge
