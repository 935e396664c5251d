// Time types and the Clock interface for the whole timing core.
//
// Every timestamp is int64 nanoseconds (DESIGN.md, "Time"): a time point on
// some clock's own timeline, and a Duration between two of them. A double
// appears only for a short difference or a reported statistic. Nothing in
// sync/ reads a global clock: time comes in through a Clock or as an argument.
// Thread safety: the types are values; a Clock implementation says its own.
#pragma once

#include <chrono>
#include <cstdint>

namespace wallsync::sync {

using Duration = std::chrono::duration<std::int64_t, std::nano>;

// The tag clock of all wallsync time points. Which physical timeline a
// TimePoint lies on (machine, a node's simulated PC clock, master time) is
// said by the variable's name, e.g. `t_local`, `t_master`, `t_true`.
struct TimeBase {
  using rep = std::int64_t;
  using period = std::nano;
  using duration = Duration;
  using time_point = std::chrono::time_point<TimeBase, Duration>;
  static constexpr bool is_steady = true;
};
using TimePoint = TimeBase::time_point;

constexpr TimePoint from_ns(std::int64_t ns) { return TimePoint(Duration(ns)); }
constexpr std::int64_t to_ns(TimePoint t) { return t.time_since_epoch().count(); }
constexpr std::int64_t to_ns(Duration d) { return d.count(); }
constexpr double to_ms(Duration d) { return static_cast<double>(d.count()) * 1e-6; }
constexpr double to_us(Duration d) { return static_cast<double>(d.count()) * 1e-3; }

// A source of "now". Implementations: a real monotonic clock (node/, master/),
// a simulated PC clock over a base clock, a fake clock for tests.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual TimePoint now() const = 0;
};

struct FrameNumber {
  std::int64_t value = 0;
  friend bool operator==(FrameNumber, FrameNumber) = default;
  friend auto operator<=>(FrameNumber, FrameNumber) = default;
};

}  // namespace wallsync::sync
