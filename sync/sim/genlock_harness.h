// Closed-loop genlock harness: one node against the master's house sync, on
// true (run) time, with the real ClockSync, GenlockServo and RetraceClocks.
//
// The master's clock is true time; its house sync is a drift-free
// RetraceClock. The node has a SimulatedPcClock (offset, drift, optional
// clock-step fault) and a display RetraceClock on true time with its own
// drift and initial phase (a display's pixel clock is its own crystal, not
// the PC's). Every sync_interval the node makes a four-timestamp exchange
// over a link with base latency, uniform jitter and rare delay spikes (seeded
// RNG, identical results for identical cases). Optionally the display runs on
// the PC clock's timeline instead (display_on_pc_clock). After each reply, once clock
// sync is synchronized and a retrace has happened since the last measurement,
// the node measures that retrace (at its local time) against the house sync
// through its clock-sync estimate and feeds the servo, whose
// phase step and frequency adjustment are applied to the display at once.
// When clock sync reports a clock step the servo is reset.
// Used by the genlock tests and to state the bounds in the README (genlock bounds).
// Thread safety: a pure function of its input.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sync/genlock_state.h"
#include "sync/time.h"

namespace wallsync::sync::sim {

struct GenlockCase {
  std::string name;
  double refresh_hz = 60.0;
  double display_drift_ppm = 0.0;
  double clock_drift_ppm = 0.0;
  Duration clock_offset = std::chrono::milliseconds(37);
  // Node retrace 0 minus house retrace 0 on true time.
  Duration initial_phase{0};
  Duration link_latency = std::chrono::microseconds(50);  // one way
  Duration link_jitter{0};                                // uniform extra, one way
  double spike_probability = 0.0;                         // per message
  Duration spike = std::chrono::milliseconds(5);          // extra delay of a spike
  Duration clock_step{0};                                 // 0: no step
  Duration clock_step_at = std::chrono::seconds(30);
  Duration sync_interval = std::chrono::milliseconds(250);
  Duration run_time = std::chrono::seconds(60);
  // True time of the run's first exchange (e.g. 30 days in, for large timestamps);
  // the house retrace 0 stays at true time 0. clock_step_at counts from here.
  Duration start_at{0};
  double max_slew_ppm = 2000.0;
  // The display's retraces on the PC clock's timeline instead of true time
  // (how a process that only has its PC clock simulates its display): the
  // drift against the house is then display and clock drift together, and a
  // clock step moves the retraces, which genlock must then pull back.
  bool display_on_pc_clock = false;
  std::uint64_t seed = 1;
};

struct GenlockSample {
  TimePoint t_true;
  Duration true_phase_error;      // node retrace − nearest house retrace, true time
  Duration measured_phase_error;  // what the servo was fed
  Duration clock_error;           // to_master(local now) − true now
  Duration clock_bound;           // ClockSync::error_bound(local now)
  GenlockState state = GenlockState::kUnlocked;
  double frequency_adjust_ppm = 0.0;
};

struct GenlockRun {
  std::vector<GenlockSample> samples;
  std::optional<Duration> lock_time;  // first LOCKED, from start_at
  // After a clock step: first LOCKED once the servo has left LOCKED (the node
  // resets its servo when clock sync reports kStepDetected), from the step.
  std::optional<Duration> relock_time;
  Duration max_phase_error_locked{0};  // max |true phase error| while locked and settled
  // Clock sync, outside a clock step's blind window (the step is invisible
  // until an exchange spans it): max |error| and max bound once first locked,
  // and |error| > bound over the whole run.
  Duration max_clock_error{0};
  Duration max_clock_bound{0};
  std::int64_t bound_violations = 0;
  std::int64_t unlocks = 0;  // LOCKED → anything else
  std::int64_t servo_resets = 0;
  std::int64_t spikes_rejected = 0;
  std::int64_t steps_detected = 0;
};

GenlockRun run_genlock_case(const GenlockCase& c);

}  // namespace wallsync::sync::sim
