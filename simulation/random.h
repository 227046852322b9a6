// Small portable random source for the simulation (same seed -> same numbers on every platform, unlike
// the standard distributions whose algorithms are implementation-defined).
#pragma once

#include <cmath>
#include <cstdint>

namespace rivermetry {

class SimRandom {
 public:
  explicit SimRandom(uint64_t seed) : state_(seed * 0x9e3779b97f4a7c15ull + 0x632be59bd9b4e019ull) {}
  uint64_t Next() {  // splitmix64
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double Uniform() { return double(Next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  double Normal() {  // Box-Muller
    double u = Uniform();
    while (u <= 1e-300) u = Uniform();
    const double v = Uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(6.283185307179586 * v);
  }
  // Gaussian truncated at +-k sigma (redrawn beyond).
  double TruncatedNormal(double sigma, double k = 3.0) {
    for (;;) {
      const double x = Normal();
      if (std::abs(x) <= k) return sigma * x;
    }
  }

 private:
  uint64_t state_;
};

}  // namespace rivermetry
