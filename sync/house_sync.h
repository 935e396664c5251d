// The house sync: the master's reference retrace train, on master time.
//
// Retrace k is at epoch + k·period exactly, the period held in femtoseconds
// and every product done in __int128, so index 10^11 (30 days at 1000 Hz, or
// far beyond) is still exact to the nanosecond (a time is the floor of the exact femtosecond
// time, as in RetraceClock).
// Master and nodes compute it from the same two numbers (Welcome carries them),
// so both sides agree on every index. No drift: master time is the reference.
// Thread safety: a plain value.
#pragma once

#include <cstdint>

#include "sync/time.h"

namespace wallsync::sync {

struct HouseSync {
  std::int64_t epoch_ns = 0;   // master time of retrace 0
  std::int64_t period_fs = 0;  // > 0

  // Requires: refresh_hz > 0 and finite.
  static HouseSync from_refresh(double refresh_hz, TimePoint epoch);

  Duration period() const;  // rounded to ns
  TimePoint time_of(std::int64_t index) const;
  // Smallest index whose time is >= t.
  std::int64_t index_at_or_after(TimePoint t) const;
  // Index whose time is nearest t (ties go to the later one).
  std::int64_t nearest_index(TimePoint t) const;
  // t minus the nearest retrace, in (−period/2, period/2].
  Duration phase_of(TimePoint t) const;
};

}  // namespace wallsync::sync
