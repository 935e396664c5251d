// Clocks for tests and for simulated PCs (DESIGN.md, "Time").
//
// FakeClock: a clock that only moves when told to (tests, the simulator's
// virtual time). SimulatedPcClock: a PC's clock over a base clock,
//   local = offset + (1 + drift_ppm·1e-6)·(base − t0),
// computed exactly in integers: the rate is held as an integer number of
// 1e-12 units (drift resolution 1e-6 ppm) and the product is formed in
// __int128, so a 30-day run at any drift loses no nanosecond and the mapping
// is strictly monotonic. to_base() is its inverse (the earliest base time at
// which the local clock reads at least `local`). step() models a clock-step
// fault (the local reading jumps by the step).
// Thread safety: none; one owner (the simulator or one node thread).
// Invariant: the rate is positive (|drift_ppm| < 1e6 is required).
#pragma once

#include <cstdint>

#include "sync/time.h"

namespace wallsync::sync {

class FakeClock final : public Clock {
 public:
  explicit FakeClock(TimePoint start = TimePoint{}) : now_(start) {}
  TimePoint now() const override { return now_; }
  void set(TimePoint t) { now_ = t; }
  void advance(Duration d) { now_ += d; }

 private:
  TimePoint now_;
};

class SimulatedPcClock final : public Clock {
 public:
  // Requires: |drift_ppm| < 1e6 and finite; `base` outlives this clock.
  SimulatedPcClock(const Clock& base, Duration offset, double drift_ppm,
                   TimePoint base_t0 = TimePoint{});

  TimePoint now() const override { return to_local(base_->now()); }

  // The pure mapping, usable without reading the base clock.
  TimePoint to_local(TimePoint base) const;
  // Earliest base time whose local reading is >= local (exact inverse of
  // to_local on its image: to_base(to_local(b)) <= b, to_local(to_base(l)) >= l).
  TimePoint to_base(TimePoint local) const;

  // Clock-step fault: every later local reading is `d` larger.
  void step(Duration d) { offset_ += d; }

  Duration offset() const { return offset_; }
  double drift_ppm() const { return drift_ppm_; }
  // The rate as used: local ns per base ns, in units of 1e-12.
  std::int64_t rate_pico() const { return rate_pico_; }
  const Clock& base() const { return *base_; }

 private:
  const Clock* base_;
  Duration offset_;
  double drift_ppm_;
  std::int64_t rate_pico_;  // (1 + drift_ppm·1e-6)·1e12, rounded
  TimePoint t0_;
};

}  // namespace wallsync::sync
