// PI servo that aligns a node's retrace phase to the master's house sync,
// in the manner of linuxptp's pi.c.
//
// Input: the measured phase error of the node's retrace against the house
// sync (node retrace − nearest house retrace, in master time, wrapped to
// ±period/2; RetraceClock::phase_error_of gives it) at a local time.
// Positive means the node's retrace is late.
// Output: a phase step to apply to the node's retrace clock now, the
// frequency adjustment in ppm (positive = faster retraces) to set, and the
// state.
// Behaviour:
//  - the first sample is only remembered; the second estimates the frequency
//    error from the two and, when |error| > first_step_threshold, steps the
//    phase once (then LOCKING);
//  - afterwards ppb = kp·e/Δt + I, and I += ki·e/Δt only while the output is
//    not clamped to ±max_slew_ppm (anti-windup);
//  - |error| > step_threshold after the first step is a sanity limit: the
//    servo resets to UNLOCKED and starts over (e.g. after a clock step);
//  - LOCKING → LOCKED after lock_samples consecutive |e| <= lock_threshold;
//    LOCKED → LOCKING after unlock_samples consecutive |e| > unlock_threshold.
// Lock needs |display drift relative to the house| < max_slew_ppm.
// Thread safety: none; one owner.
#pragma once

#include <cstdint>

#include "sync/genlock_state.h"
#include "sync/time.h"

namespace wallsync::sync {

struct GenlockServoParams {
  double kp = 0.7;  // linuxptp defaults for a 1 s interval
  double ki = 0.3;
  double max_slew_ppm = 1000.0;  // config::SyncConfig::genlock_max_slew_ppm
  Duration first_step_threshold = std::chrono::microseconds(20);
  Duration step_threshold = std::chrono::milliseconds(2);
  Duration lock_threshold = std::chrono::microseconds(200);
  Duration unlock_threshold = std::chrono::milliseconds(1);
  int lock_samples = 3;
  int unlock_samples = 2;
  std::int64_t period_fs = 0;  // house period; used to unwrap differences (0: none)
};

struct GenlockCorrection {
  Duration phase_step{0};             // apply with RetraceClock::step_phase
  double frequency_adjust_ppm = 0.0;  // apply with RetraceClock::set_frequency_adjust_ppm
  GenlockState state = GenlockState::kUnlocked;
};

class GenlockServo {
 public:
  explicit GenlockServo(GenlockServoParams params = {});

  // Requires: t_local strictly increasing between calls (equal times are
  // ignored and return the previous output).
  GenlockCorrection update(Duration phase_error, TimePoint t_local);
  void reset();

  GenlockState state() const { return state_; }
  double frequency_adjust_ppm() const { return freq_ppm_; }
  std::int64_t resets() const { return resets_; }  // sanity-limit resets so far
  const GenlockServoParams& params() const { return params_; }

 private:
  GenlockCorrection output(Duration step) const;
  void track_lock(Duration abs_error);

  GenlockServoParams params_;
  int count_ = 0;
  Duration first_error_{0};
  TimePoint first_time_{};
  TimePoint last_time_{};
  double integral_ppb_ = 0.0;
  double freq_ppm_ = 0.0;
  GenlockState state_ = GenlockState::kUnlocked;
  int good_ = 0;
  int bad_ = 0;
  std::int64_t resets_ = 0;
};

// `raw` wrapped into [−period/2, +period/2). Requires: period_fs > 0.
Duration wrap_phase_error(Duration raw, std::int64_t period_fs);

}  // namespace wallsync::sync
