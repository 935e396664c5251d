// The simulator's random numbers: std::mt19937_64 (its output sequence is
// fixed by the C++ standard) with distributions implemented here, because the
// standard library's distributions may differ between implementations and the
// simulator promises byte-identical reports for a seed everywhere.
// Only integer arithmetic and exact double scaling are used (no libm).
// Thread safety: none; one owner.
#pragma once

#include <cstdint>
#include <random>

namespace wallsync::sync::sim {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}

  std::uint64_t next_u64() { return engine_(); }
  // Uniform in [0, 1) with 53 random bits.
  double uniform01() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  // Uniform in [lo, hi) (lo when hi <= lo).
  double uniform(double lo, double hi) { return hi <= lo ? lo : lo + (hi - lo) * uniform01(); }
  // True with probability p (never for p <= 0, always for p >= 1).
  bool bernoulli(double p) { return p > 0.0 && (p >= 1.0 || uniform01() < p); }
  // Uniform integer in [0, n); Requires: n > 0. Rejection sampling, no modulo bias.
  std::uint64_t below(std::uint64_t n) {
    const std::uint64_t limit = UINT64_MAX - UINT64_MAX % n;
    std::uint64_t x = engine_();
    while (x >= limit) x = engine_();
    return x % n;
  }

 private:
  std::mt19937_64 engine_;
};

}  // namespace wallsync::sync::sim
