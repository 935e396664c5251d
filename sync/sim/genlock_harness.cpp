#include "sync/sim/genlock_harness.h"

#include <cstdint>
#include <cstdlib>
#include <random>

#include "sync/clock_sync.h"
#include "sync/genlock_servo.h"
#include "sync/retrace_clock.h"
#include "sync/sim_clock.h"

namespace wallsync::sync::sim {
namespace {

// Uniform [0, 1) from raw bits: std:: distributions differ between
// standard libraries, the engine does not.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  Duration scaled(Duration max) {
    return Duration(static_cast<std::int64_t>(uniform() * static_cast<double>(max.count())));
  }

 private:
  std::mt19937_64 engine_;
};

Duration abs(Duration d) {
  return d < Duration(0) ? -d : d;
}

}  // namespace

GenlockRun run_genlock_case(const GenlockCase& c) {
  FakeClock true_clock;
  SimulatedPcClock pc(true_clock, c.clock_offset, c.clock_drift_ppm);
  const bool has_step = c.clock_step != Duration(0);
  const TimePoint start = TimePoint{} + c.start_at;
  const TimePoint step_at = start + c.clock_step_at;
  // The PC clock as read at true time t, including the step fault.
  auto local_at = [&](TimePoint t) {
    TimePoint l = pc.to_local(t);
    if (has_step && t >= step_at) l += c.clock_step;
    return l;
  };

  // The display's own timeline: true time, or the PC clock's readings.
  auto disp_at = [&](TimePoint t) { return c.display_on_pc_clock ? local_at(t) : t; };
  auto true_of_disp = [&](TimePoint x) {
    if (!c.display_on_pc_clock) return x;
    if (has_step && x - c.clock_step >= pc.to_local(step_at)) return pc.to_base(x - c.clock_step);
    return pc.to_base(x);
  };

  RetraceClock house = RetraceClock::for_display(c.refresh_hz, 0.0, Duration(0));
  RetraceClock display = RetraceClock::for_display(
      c.refresh_hz, c.display_drift_ppm, disp_at(TimePoint{} + c.initial_phase) - TimePoint{},
      c.max_slew_ppm);
  ClockSync sync;
  GenlockServoParams sp;
  sp.max_slew_ppm = c.max_slew_ppm;
  sp.period_fs = house.period_fs();
  GenlockServo servo(sp);
  Rng rng(c.seed);
  auto one_way = [&]() {
    Duration d = c.link_latency + rng.scaled(c.link_jitter);
    if (c.spike_probability > 0.0 && rng.uniform() < c.spike_probability)
      d += c.spike / 2 + rng.scaled(c.spike / 2);
    return d;
  };
  constexpr Duration kMasterTurnaround = std::chrono::microseconds(20);

  GenlockRun run;
  GenlockState previous = GenlockState::kUnlocked;
  std::int64_t last_fed_index = INT64_MIN;
  bool unlocked_after_step = false;
  TimePoint settled_after = TimePoint::max();  // LOCKED and not within a step's recovery
  const TimePoint end = start + c.run_time;
  for (TimePoint t = start; t < end; t += c.sync_interval) {
    true_clock.set(t);
    TimeSample s;
    s.t1_local = local_at(t);
    s.t2_master = t + one_way();
    s.t3_master = s.t2_master + kMasterTurnaround;
    const TimePoint arrival = s.t3_master + one_way();
    s.t4_local = local_at(arrival);
    // A detected clock step invalidates what the servo believes: start over.
    if (sync.add_sample(s) == SampleVerdict::kStepDetected) servo.reset();

    GenlockSample g;
    g.t_true = arrival;
    const TimePoint local_now = local_at(arrival);
    g.clock_error = sync.to_master(local_now) - arrival;
    g.clock_bound = sync.error_bound(local_now);
    // The step is invisible to any estimator until a sample spans it.
    const bool blind = has_step && s.t1_local < local_at(step_at) && arrival >= step_at;
    const bool in_step_window = has_step && arrival >= step_at && t < step_at + 2 * c.sync_interval;
    if (!blind && !in_step_window) {
      if (abs(g.clock_error) > g.clock_bound) ++run.bound_violations;
      if (run.lock_time) {
        run.max_clock_error = std::max(run.max_clock_error, abs(g.clock_error));
        run.max_clock_bound = std::max(run.max_clock_bound, g.clock_bound);
      }
    }

    const TimePoint disp_now = disp_at(arrival);
    const std::int64_t r_index = display.index_of(disp_now);
    const TimePoint r_disp = display.retrace_time(r_index);
    const TimePoint r_true = true_of_disp(r_disp);
    g.true_phase_error = house.phase_error_of(r_true);
    // One measurement per retrace, stamped with the retrace's own local
    // time: feeding the same retrace twice would tell the servo time passed
    // while the phase could not have changed (matters at low refresh rates).
    if (sync.synchronized() && r_index != last_fed_index) {
      last_fed_index = r_index;
      const TimePoint r_local = c.display_on_pc_clock ? r_disp : local_at(r_true);
      g.measured_phase_error = house.phase_error_of(sync.to_master(r_local));
      const GenlockCorrection corr = servo.update(g.measured_phase_error, r_local);
      if (corr.phase_step != Duration(0)) display.step_phase(corr.phase_step, disp_now);
      display.set_frequency_adjust_ppm(corr.frequency_adjust_ppm, disp_now);
      g.state = corr.state;
      g.frequency_adjust_ppm = corr.frequency_adjust_ppm;
    } else {
      g.state = servo.state();
      g.frequency_adjust_ppm = servo.frequency_adjust_ppm();
    }

    const Duration since_start = arrival - start;
    if (g.state == GenlockState::kLocked) {
      if (!run.lock_time) run.lock_time = since_start;
      if (unlocked_after_step && !run.relock_time) run.relock_time = arrival - step_at;
      if (settled_after == TimePoint::max()) settled_after = arrival;
    }
    if (has_step && arrival >= step_at && g.state != GenlockState::kLocked)
      unlocked_after_step = true;
    if (previous == GenlockState::kLocked && g.state != GenlockState::kLocked) ++run.unlocks;
    previous = g.state;
    if (has_step && arrival >= step_at && !run.relock_time) settled_after = TimePoint::max();
    if (arrival >= settled_after && g.state == GenlockState::kLocked)
      run.max_phase_error_locked = std::max(run.max_phase_error_locked, abs(g.true_phase_error));
    run.samples.push_back(g);
  }
  run.servo_resets = servo.resets();
  run.spikes_rejected = sync.spikes_rejected();
  run.steps_detected = sync.steps_detected();
  return run;
}

}  // namespace wallsync::sync::sim
