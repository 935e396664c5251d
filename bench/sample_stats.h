// The clock and percentile rule shared by the standalone peers of the
// barrier benchmark (mpi_barrier, loopback_fanout), so their rows are taken
// alike. Header-only: mpi_barrier is built by mpicxx outside CMake.
#pragma once

#include <time.h>

#include <algorithm>
#include <cstdint>
#include <vector>

namespace wallsync::bench {

inline std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// The value at rank round(q·(n−1)) of the sorted samples. Requires: v not empty.
inline double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(k, v.size() - 1)];
}

}  // namespace wallsync::bench
