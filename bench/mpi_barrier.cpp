// MPI_Barrier latency on one machine, measured the way wallsync measures its
// swap barrier: from the last rank entering the barrier to the last rank
// leaving it, on the shared CLOCK_MONOTONIC of a local run.
// Build: mpicxx -O2 -std=c++20 bench/mpi_barrier.cpp -o mpi_barrier
// Run:   mpirun --allow-run-as-root --oversubscribe -np N --mca btl tcp,self ./mpi_barrier [ITER]
// Prints one line: "mpi_barrier np=N iterations=I p50_us=… p99_us=… mean_us=…".
#include <mpi.h>
#include <time.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "sample_stats.h"

using wallsync::bench::now_ns;
using wallsync::bench::percentile;

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const int iterations = argc > 1 ? std::atoi(argv[1]) : 2000;
  const int warmup = 200;

  std::vector<std::int64_t> enter(static_cast<std::size_t>(iterations));
  std::vector<std::int64_t> leave(static_cast<std::size_t>(iterations));
  for (int i = 0; i < warmup; ++i) MPI_Barrier(MPI_COMM_WORLD);
  for (int i = 0; i < iterations; ++i) {
    // Stagger arrivals a little, as render times do, so the barrier is not
    // just measuring ranks that already wait together.
    const std::int64_t spin_until = now_ns() + 20'000 * ((i + rank) % 3);
    while (now_ns() < spin_until) {
    }
    enter[i] = now_ns();
    MPI_Barrier(MPI_COMM_WORLD);
    leave[i] = now_ns();
  }
  std::vector<std::int64_t> max_enter(enter.size()), max_leave(leave.size());
  MPI_Reduce(enter.data(), max_enter.data(), iterations, MPI_INT64_T, MPI_MAX, 0, MPI_COMM_WORLD);
  MPI_Reduce(leave.data(), max_leave.data(), iterations, MPI_INT64_T, MPI_MAX, 0, MPI_COMM_WORLD);
  if (rank == 0) {
    std::vector<double> us;
    double sum = 0;
    for (int i = 0; i < iterations; ++i) {
      us.push_back(static_cast<double>(max_leave[i] - max_enter[i]) * 1e-3);
      sum += us.back();
    }
    std::printf("mpi_barrier np=%d iterations=%d p50_us=%.1f p99_us=%.1f mean_us=%.1f\n", size,
                iterations, percentile(us, 0.50), percentile(us, 0.99), sum / iterations);
  }
  MPI_Finalize();
  return 0;
}
