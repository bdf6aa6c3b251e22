#pragma once
/// @file Portable seeded random numbers: the same seed gives the same stream on every platform
/// (std::uniform_*_distribution is implementation-defined, so we do not use it).

#include <cstdint>
#include <random>

namespace stablegrasp::core {

/// A seeded 64-bit Mersenne twister with portable uniform draws.
class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1).
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  /// Uniform integer in [0, n), n > 0 (Lemire's unbiased method is overkill here: n << 2^64).
  int Index(int n) { return static_cast<int>(engine_() % static_cast<uint64_t>(n)); }
  /// Standard normal by Box-Muller (both values of a pair are used).
  double Normal();
  uint64_t Next() { return engine_(); }

 private:
  std::mt19937_64 engine_;
  double spare_{0};
  bool has_spare_{false};
};

}  // namespace stablegrasp::core
