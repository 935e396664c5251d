#include "sync/sim/genlock_harness.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace wallsync::sync::sim {
namespace {

using std::chrono::microseconds;
using std::chrono::milliseconds;
using std::chrono::seconds;

double ms(Duration d) {
  return static_cast<double>(d.count()) * 1e-6;
}
double us(Duration d) {
  return static_cast<double>(d.count()) * 1e-3;
}

// One row of the genlock table (the README (genlock bounds) states the same bounds).
struct Row {
  GenlockCase c;
  Duration lock_bound;       // first LOCKED no later than this
  Duration phase_bound;      // |true phase error| while locked
  Duration clock_bound_max;  // worst reported clock-sync bound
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
  // Bounds hold for every one of 5 seeds per row; observed worst cases are in
  // the README (genlock bounds).
  const Duration lock_fast = seconds(2);
  const Duration lock_jitter = seconds(5);
  std::vector<Row> rows = {
      {make("ideal", 0, 0, j0, 0, 1), lock_fast, microseconds(20), microseconds(100)},
      {make("display +1000 ppm", 1000, 0, j0, 0, 2), lock_fast, microseconds(20),
       microseconds(100)},
      {make("display -1000 ppm", -1000, 0, j0, 0, 3), lock_fast, microseconds(20),
       microseconds(100)},
      {make("display +1000, clock +200, 100 us jitter", 1000, 200, j100, 0, 4), lock_fast,
       microseconds(100), microseconds(200)},
      {make("display -1000, clock -200, 100 us jitter", -1000, -200, j100, 0, 5), lock_fast,
       microseconds(100), microseconds(200)},
      {make("display +1000, clock -200, 1 ms jitter", 1000, -200, j1ms, 0, 6), lock_jitter,
       microseconds(750), milliseconds(1)},
      {make("display -1000, clock +200, 1 ms jitter", -1000, 200, j1ms, 0, 7), lock_jitter,
       microseconds(750), milliseconds(1)},
      {make("display +500, clock +200, 1 ms jitter, 2 % spikes", 500, 200, j1ms, 0.02, 8),
       lock_jitter, microseconds(750), milliseconds(1)},
      {make("display -700, clock -200, 1 ms jitter, 5 % spikes", -700, -200, j1ms, 0.05, 9),
       lock_jitter, microseconds(750), milliseconds(1)},
  };
  // The config's default slew bound (1000 ppm) with drift just inside it.
  GenlockCase tight = make("display +900, clock +50, slew bound 1000 ppm", 900, 50, j100, 0, 10);
  tight.max_slew_ppm = 1000.0;
  rows.push_back({tight, lock_fast, microseconds(100), microseconds(200)});
  return rows;
}

void print(const GenlockCase& c, const GenlockRun& run) {
  std::printf(
      "%-48s lock %6.2f s  relock %6.2f s  |phase| %8.1f us  clock err %8.1f us  "
      "bound %8.1f us  unlocks %lld resets %lld spikes %lld steps %lld\n",
      c.name.c_str(), run.lock_time ? ms(*run.lock_time) * 1e-3 : -1.0,
      run.relock_time ? ms(*run.relock_time) * 1e-3 : -1.0, us(run.max_phase_error_locked),
      us(run.max_clock_error), us(run.max_clock_bound), static_cast<long long>(run.unlocks),
      static_cast<long long>(run.servo_resets), static_cast<long long>(run.spikes_rejected),
      static_cast<long long>(run.steps_detected));
}

// Mean frequency adjustment over the second half of the run: must hold the
// display's drift (frequency f0·(1+d)·(1+f) = f0 needs f = −d/(1+d)).
double late_mean_frequency(const GenlockRun& run) {
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t i = run.samples.size() / 2; i < run.samples.size(); ++i, ++n)
    sum += run.samples[i].frequency_adjust_ppm;
  return n ? sum / static_cast<double>(n) : 0.0;
}

TEST(GenlockHarnessTest, LocksFromHalfAPeriodAndStaysLockedAcrossTheTable) {
  for (bool on_pc : {false, true}) {
    for (const Row& row : table()) {
      for (std::uint64_t seed = 1; seed <= 5; ++seed) {
        GenlockCase c = row.c;
        c.seed = row.c.seed * 100 + seed;
        c.display_on_pc_clock = on_pc;
        if (on_pc) c.name += " [display on PC clock]";
        const GenlockRun run = run_genlock_case(c);
        if (seed == 1) print(c, run);
        const std::string what = c.name + " seed " + std::to_string(c.seed);
        ASSERT_TRUE(run.lock_time.has_value()) << what;
        EXPECT_LE(*run.lock_time, row.lock_bound) << what;
        EXPECT_LE(run.max_phase_error_locked, row.phase_bound) << what;
        EXPECT_EQ(run.unlocks, 0) << what;  // never oscillates out of lock
        EXPECT_EQ(run.servo_resets, 0) << what;
        EXPECT_EQ(run.bound_violations, 0) << what;  // clock sync within its own bound
        EXPECT_LE(run.max_clock_bound, row.clock_bound_max) << what;
        // Converged, not diverging: the mean adjustment holds the drift against the house.
        double rate = 1.0 + c.display_drift_ppm * 1e-6;
        if (on_pc) rate *= 1.0 + c.clock_drift_ppm * 1e-6;
        EXPECT_NEAR(late_mean_frequency(run), (1.0 / rate - 1.0) * 1e6, 60.0) << what;
      }
    }
  }
}

TEST(GenlockHarnessTest, RecoversFromATenMillisecondClockStep) {
  for (Duration step : {milliseconds(10), -milliseconds(10)}) {
    GenlockCase c = make("clock step", 400, 150, microseconds(100), 0.0, 11);
    c.name = step > Duration(0) ? "clock step +10 ms at 30 s" : "clock step -10 ms at 30 s";
    c.clock_step = step;
    c.clock_step_at = seconds(30);
    const GenlockRun run = run_genlock_case(c);
    print(c, run);
    ASSERT_TRUE(run.lock_time.has_value());
    EXPECT_LE(*run.lock_time, seconds(5));
    EXPECT_GE(run.steps_detected, 1);     // clock sync saw the step and started over
    EXPECT_EQ(run.unlocks, 1) << c.name;  // the servo restarts with it, once
    ASSERT_TRUE(run.relock_time.has_value()) << c.name;
    EXPECT_LE(*run.relock_time, seconds(5)) << c.name;
    EXPECT_LE(run.max_phase_error_locked, microseconds(100)) << c.name;
    EXPECT_EQ(run.bound_violations, 0) << c.name;
  }
}

// With the display on the PC clock a clock step moves every retrace by the
// step: the servo starts over, steps the phase back and relocks.
TEST(GenlockHarnessTest, RelocksAfterAClockStepMovesADisplayOnThePcClock) {
  for (Duration step : {milliseconds(10), -milliseconds(10)}) {
    GenlockCase c = make("clock step", 400, 150, microseconds(100), 0.0, 12);
    c.name = step > Duration(0) ? "clock step +10 ms [display on PC clock]"
                                : "clock step -10 ms [display on PC clock]";
    c.display_on_pc_clock = true;
    c.clock_step = step;
    c.clock_step_at = seconds(30);
    const GenlockRun run = run_genlock_case(c);
    print(c, run);
    ASSERT_TRUE(run.lock_time.has_value());
    // The step really moved the retraces by milliseconds …
    Duration worst_after_step{0};
    for (const GenlockSample& g : run.samples)
      if (g.t_true >= TimePoint{} + c.clock_step_at)
        worst_after_step =
            std::max(worst_after_step,
                     g.true_phase_error < Duration(0) ? -g.true_phase_error : g.true_phase_error);
    EXPECT_GT(worst_after_step, milliseconds(5)) << c.name;
    // … and the servo, reset by the detected step, pulled them back once.
    EXPECT_EQ(run.unlocks, 1) << c.name;
    ASSERT_TRUE(run.relock_time.has_value()) << c.name;
    EXPECT_LE(*run.relock_time, seconds(5)) << c.name;
    EXPECT_LE(run.max_phase_error_locked, microseconds(100)) << c.name;
    EXPECT_EQ(run.bound_violations, 0) << c.name;
  }
}

TEST(GenlockHarnessTest, LocksOneHertzAndOneKilohertzDisplays) {
  GenlockCase slow = make("1 Hz display", 800, -200, microseconds(100), 0.0, 21);
  slow.refresh_hz = 1.0;
  slow.initial_phase = milliseconds(500);
  GenlockCase fast = make("1000 Hz display", -800, 200, microseconds(20), 0.0, 22);
  fast.refresh_hz = 1000.0;
  fast.initial_phase = microseconds(500);
  struct Bound {
    GenlockCase c;
    Duration lock;  // 1 Hz: one servo sample per retrace, so lock takes more seconds
    Duration phase;
  };
  for (const Bound& b :
       {Bound{slow, seconds(10), microseconds(150)}, Bound{fast, seconds(2), microseconds(50)}}) {
    const GenlockCase& c = b.c;
    const GenlockRun run = run_genlock_case(c);
    print(c, run);
    ASSERT_TRUE(run.lock_time.has_value()) << c.name;
    EXPECT_LE(*run.lock_time, b.lock) << c.name;
    EXPECT_LE(run.max_phase_error_locked, b.phase) << c.name;
    EXPECT_EQ(run.unlocks, 0) << c.name;
    EXPECT_EQ(run.bound_violations, 0) << c.name;
  }
}

TEST(GenlockHarnessTest, ThirtyDaysIntoARunNothingOverflows) {
  GenlockCase c = make("30 days in, 1000 Hz", 1000, -200, microseconds(20), 0.0, 31);
  c.refresh_hz = 1000.0;
  c.start_at = std::chrono::hours(24 * 30);
  c.clock_offset = std::chrono::hours(-5);
  const GenlockRun run = run_genlock_case(c);
  print(c, run);
  ASSERT_TRUE(run.lock_time.has_value());
  EXPECT_LE(*run.lock_time, seconds(5));
  EXPECT_LE(run.max_phase_error_locked, microseconds(50));
  EXPECT_EQ(run.bound_violations, 0);
}

TEST(GenlockHarnessTest, HugeJitterNeitherOverflowsNorBreaksTheClockBound) {
  GenlockCase c = make("50 ms jitter, 20 % spikes", 1000, 200, milliseconds(50), 0.2, 41);
  c.spike = milliseconds(200);
  c.run_time = seconds(120);
  const GenlockRun run = run_genlock_case(c);
  print(c, run);
  EXPECT_EQ(run.bound_violations, 0);
  for (const GenlockSample& g : run.samples) {
    ASSERT_TRUE(std::isfinite(g.frequency_adjust_ppm));
    ASSERT_LE(std::fabs(g.frequency_adjust_ppm), c.max_slew_ppm);
    ASSERT_LE(g.true_phase_error, milliseconds(9));  // always a wrapped, sane value
    ASSERT_GE(g.true_phase_error, -milliseconds(9));
  }
}

TEST(GenlockHarnessTest, ZeroJitterLocksToTheNanosecondScale) {
  GenlockCase c = make("zero jitter, no drift", 0, 0, Duration(0), 0.0, 51);
  c.clock_offset = Duration(0);
  const GenlockRun run = run_genlock_case(c);
  ASSERT_TRUE(run.lock_time.has_value());
  EXPECT_LE(run.max_phase_error_locked, microseconds(1));
  EXPECT_LE(run.max_clock_error, microseconds(1));
}

TEST(GenlockHarnessTest, TenMinutesStayLockedWithoutDrifting) {
  GenlockCase c =
      make("10 min, display +900, clock -200, 1 ms jitter", 900, -200, milliseconds(1), 0.01, 61);
  c.run_time = std::chrono::minutes(10);
  const GenlockRun run = run_genlock_case(c);
  print(c, run);
  ASSERT_TRUE(run.lock_time.has_value());
  EXPECT_EQ(run.unlocks, 0);
  EXPECT_EQ(run.bound_violations, 0);
  EXPECT_LE(run.max_phase_error_locked, microseconds(500));
}

TEST(GenlockHarnessTest, SameSeedGivesTheSameRun) {
  const GenlockCase c = make("determinism", 300, 100, milliseconds(1), 0.05, 71);
  const GenlockRun a = run_genlock_case(c);
  const GenlockRun b = run_genlock_case(c);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    EXPECT_EQ(a.samples[i].true_phase_error, b.samples[i].true_phase_error);
    EXPECT_EQ(a.samples[i].clock_error, b.samples[i].clock_error);
  }
  GenlockCase other = c;
  other.seed = 72;
  const GenlockRun d = run_genlock_case(other);
  bool differs = false;
  for (std::size_t i = 0; i < a.samples.size() && i < d.samples.size(); ++i)
    differs = differs || a.samples[i].clock_error != d.samples[i].clock_error;
  EXPECT_TRUE(differs);
}

}  // namespace
}  // namespace wallsync::sync::sim
