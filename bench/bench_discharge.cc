// Discharge benchmark: time of 10,000 Monte Carlo draws on a 50-station section (virtual river XS2,
// 800 synthetic tracks), with and without the one-source-at-a-time budget, plus the deterministic part.
#include <cstdio>

#include "core/log.h"
#include "discharge/discharge.h"
#include "simulation/scene.h"
#include "testing/discharge_synthetic.h"

using namespace rivermetry;
using namespace rivermetry::discharge;

int main() {
  SetLogLevel(LogLevel::kWarning);
  const VirtualRiver river(SceneOptions{});
  const SectionLine line = river.TruthSections()[1];
  SyntheticTrackOptions to;
  to.count = 800;
  const auto tracks = SampleSyntheticTracks(river, line, to);
  const SectionProfile profile = ProfileFromVirtualRiver(river, line, 0.02);
  const WaterLevel wl{river.WaterLevel(), 0.01};
  const double truth = river.TrueSection(line).discharge_m3s;

  DischargeOptions o;
  o.station_count = 50;
  o.coefficient.constant = river.VelocityCoefficient();
  o.monte_carlo_draws = 0;
  Timer t0;
  const int reps = 200;
  DischargeReport r;
  for (int i = 0; i < reps; ++i) r = ComputeDischarge(profile, tracks, wl, o);
  const double det_ms = 1000 * t0.Seconds() / reps;

  o.monte_carlo_draws = 10000;
  o.uncertainty_budget = false;
  Timer t1;
  r = ComputeDischarge(profile, tracks, wl, o);
  const double mc_s = t1.Seconds();

  o.uncertainty_budget = true;
  Timer t2;
  const DischargeReport rb = ComputeDischarge(profile, tracks, wl, o);
  const double mcb_s = t2.Seconds();

  std::printf("bench_discharge: section %s, %zu profile points, %zu tracks, %zu stations\n", line.id.c_str(),
              profile.points().size(), tracks.size(), r.stations.size());
  std::printf("  deterministic (stations, fill, integration, sensitivity): %.3f ms per section\n", det_ms);
  std::printf("  Monte Carlo 10,000 draws, 50 stations: %.3f s (%.1f us per draw)\n", mc_s, 1e6 * mc_s / 10000);
  std::printf("  Monte Carlo 10,000 draws + budget (5 x 10,000 draws): %.3f s\n", mcb_s);
  std::printf("  Q %.4f m3/s (truth %.4f, %+.2f %%), u(Q) %.4f, 95 %% [%.4f, %.4f]\n", r.discharge_m3s, truth,
              100 * (r.discharge_m3s / truth - 1), r.uncertainty.std_m3s, r.uncertainty.p025_m3s,
              r.uncertainty.p975_m3s);
  std::printf("  budget u: level %.4f velocity %.4f coefficient %.4f bed %.4f\n", rb.uncertainty.std_water_level_m3s,
              rb.uncertainty.std_velocity_m3s, rb.uncertainty.std_coefficient_m3s, rb.uncertainty.std_bed_m3s);
  std::printf("  peak memory %.1f MiB\n", PeakMemoryMiB());
  return 0;
}
