// A display's vsync on some timeline (a node's display on true/machine time
// or on its PC clock, or the master's house sync on master time).
//
// Retrace k lies at anchor + (k − anchor_index)·period, with the period in
// femtoseconds and the product formed in __int128: every retrace time is
// computed from its index, never by repeated addition, so 30 days at 1000 Hz
// or at 1 Hz accumulate no rounding. A time in ns is the floor of the exact
// femtosecond time. Indices may be negative (before retrace 0).
//
// The genlock servo steers the period within a bounded slew
// (set_frequency_adjust_ppm, clamped to ±max_slew_ppm) and steps the phase
// (step_phase). Both re-anchor at the first retrace at or after `now`, so
// retraces that already happened keep their times. A step moves that next
// retrace by the step; a frequency change acts at once, as a pixel-clock
// change does: the rest of the frame in progress scales with the new period
// (so the next retrace stays at or after `now`). The segment before the
// latest anchor is kept, so queries about the recent past stay exact; older
// retraces are extrapolated with that previous segment's period. A backward
// step of more than the gap to the previous retrace skips that retrace.
// Thread safety: none; a value owned by one component.
// Invariants: period_fs() > 0; |frequency_adjust_ppm()| <= max_slew_ppm().
// Requires: times and indices asked for fit int64 (±292 years of ns); a
// result outside that range is a bug and aborts.
#pragma once

#include <cstdint>

#include "sync/time.h"

namespace wallsync::sync {

inline constexpr std::int64_t kFemtosPerNano = 1'000'000;
// 128-bit products without a -Wpedantic warning (GCC and Clang both have it).
__extension__ typedef __int128 Int128;

class RetraceClock {
 public:
  // Retrace 0 at `epoch`, fixed nominal period. Requires: period_fs > 0,
  // 0 <= max_slew_ppm <= 1e5 (10 %).
  RetraceClock(TimePoint epoch, std::int64_t period_fs, double max_slew_ppm = 1000.0);

  // A display from config values: refresh·(1 + display_drift_ppm·1e-6) Hz,
  // retrace 0 at t0 + phase. Requires: refresh_hz in (0, 1e6], |drift| < 1e5 ppm.
  static RetraceClock for_display(double refresh_hz, double display_drift_ppm, Duration phase,
                                  double max_slew_ppm = 1000.0, TimePoint t0 = TimePoint{});
  // Rounded femtosecond period of refresh_hz·(1 + drift_ppm·1e-6).
  static std::int64_t period_fs_for(double refresh_hz, double drift_ppm = 0.0);

  TimePoint retrace_time(std::int64_t index) const;
  // Smallest k with retrace_time(k) >= t.
  std::int64_t index_at_or_after(TimePoint t) const;
  TimePoint next_at_or_after(TimePoint t) const { return retrace_time(index_at_or_after(t)); }
  // Largest k with retrace_time(k) <= t (the retrace "showing" at t).
  std::int64_t index_of(TimePoint t) const;
  // Index of the retrace nearest to t (ties to the later one).
  std::int64_t nearest_index(TimePoint t) const;
  // t minus its nearest retrace, in [−period/2, +period/2]: the phase error
  // of an event at t against this clock (genlock measures a node retrace,
  // mapped to master time, against the house clock this way).
  Duration phase_error_of(TimePoint t) const;

  std::int64_t period_fs() const { return period_fs_; }
  // Period before any frequency adjustment (nominal refresh with display drift).
  std::int64_t base_period_fs() const { return base_period_fs_; }
  Duration period_rounded() const;  // nearest ns, for display and margins
  double frequency_adjust_ppm() const { return adjust_ppm_; }
  double max_slew_ppm() const { return max_slew_ppm_; }

  // Frequency becomes base·(1 + ppm·1e-6) from `now` on (the remainder of
  // the current frame included). ppm is clamped to ±max_slew_ppm; a non-finite ppm counts as 0.
  // Returns the ppm applied.
  double set_frequency_adjust_ppm(double ppm, TimePoint now);
  // Moves the first retrace at or after `now`, and all later ones, by d.
  // With d < 0 that retrace may land before `now` (it is then skipped).
  void step_phase(Duration d, TimePoint now);

 private:
  Int128 exact_fs(std::int64_t index) const;

  std::int64_t base_period_fs_;
  std::int64_t period_fs_;
  double max_slew_ppm_;
  double adjust_ppm_ = 0.0;
  void reanchor(std::int64_t index);

  std::int64_t anchor_index_ = 0;
  Int128 anchor_fs_ = 0;  // exact time of retrace anchor_index_, in fs
  // The segment before the anchor (indices < anchor_index_).
  std::int64_t prev_index_ = 0;
  Int128 prev_fs_ = 0;
  std::int64_t prev_period_fs_;
};

}  // namespace wallsync::sync
