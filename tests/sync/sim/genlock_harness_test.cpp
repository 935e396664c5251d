#include "sync/sim/genlock_harness.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

namespace wallsync::sync::sim {
namespace {

using std::chrono::microseconds;
using std::chrono::milliseconds;
using std::chrono::seconds;

double ms(Duration d) { return static_cast<double>(d.count()) * 1e-6; }
double us(Duration d) { return static_cast<double>(d.count()) * 1e-3; }

// One row of the genlock table (docs/GENLOCK.md states the same bounds).
struct Row {
  GenlockCase c;
  Duration lock_bound;        // first LOCKED no later than this
  Duration phase_bound;       // |true phase error| while locked
  Duration clock_bound_max;   // worst reported clock-sync bound
};

GenlockCase make(const char* name, double display_ppm, double clock_ppm, Duration jitter,
                 double spikes, std::uint64_t seed) {
  GenlockCase c;
  c.name = name;
  c.display_drift_ppm = display_ppm;
  c.clock_drift_ppm = clock_ppm;
  c.initial_phase = Duration(8'333'333);  // half a 60 Hz period
  c.link_jitter = jitter;
  c.spike_probability = spikes;
  c.seed = seed;
  return c;
}

std::vector<Row> table() {
  const Duration j0{0};
  const Duration j100 = microseconds(100);
  const Duration j1ms = milliseconds(1);
  std::vector<Row> rows = {
      {make("ideal", 0, 0, j0, 0, 1), seconds(5), microseconds(20), microseconds(100)},
      {make("display +1000 ppm", 1000, 0, j0, 0, 2), seconds(5), microseconds(20), microseconds(100)},
      {make("display -1000 ppm", -1000, 0, j0, 0, 3), seconds(5), microseconds(20), microseconds(100)},
      {make("display +1000, clock +200", 1000, 200, j100, 0, 4), seconds(5), microseconds(50), microseconds(200)},
      {make("display -1000, clock -200", -1000, -200, j100, 0, 5), seconds(5), microseconds(50), microseconds(200)},
      {make("display +1000, clock -200, 1 ms jitter", 1000, -200, j1ms, 0, 6), seconds(10), microseconds(500), milliseconds(2)},
      {make("display -1000, clock +200, 1 ms jitter", -1000, 200, j1ms, 0, 7), seconds(10), microseconds(500), milliseconds(2)},
      {make("display +500, clock +200, 1 ms jitter + spikes", 500, 200, j1ms, 0.02, 8), seconds(10), microseconds(500), milliseconds(2)},
      {make("display -700, clock -200, 1 ms jitter + spikes", -700, -200, j1ms, 0.05, 9), seconds(10), microseconds(500), milliseconds(2)},
  };
  return rows;
}

TEST(GenlockHarnessTest, LocksFromHalfAPeriodAndStaysLockedAcrossTheTable) {
  for (const Row& row : table()) {
    const GenlockRun run = run_genlock_case(row.c);
    std::printf("%-48s lock %6.2f s  |phase| %8.1f us  clock err %8.1f us  bound %8.1f us  "
                "unlocks %lld resets %lld spikes %lld\n",
                row.c.name.c_str(), run.lock_time ? ms(*run.lock_time) * 1e-3 : -1.0,
                us(run.max_phase_error_locked), us(run.max_clock_error), us(run.max_clock_bound),
                static_cast<long long>(run.unlocks), static_cast<long long>(run.servo_resets),
                static_cast<long long>(run.spikes_rejected));
    ASSERT_TRUE(run.lock_time.has_value()) << row.c.name;
    EXPECT_LE(*run.lock_time, row.lock_bound) << row.c.name;
    EXPECT_LE(run.max_phase_error_locked, row.phase_bound) << row.c.name;
    EXPECT_EQ(run.unlocks, 0) << row.c.name;
    EXPECT_EQ(run.servo_resets, 0) << row.c.name;
    EXPECT_EQ(run.bound_violations, 0) << row.c.name;
    EXPECT_LE(run.max_clock_bound, row.clock_bound_max) << row.c.name;
  }
}

}  // namespace
}  // namespace wallsync::sync::sim
