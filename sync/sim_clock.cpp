#include "sync/sim_clock.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "sync/retrace_clock.h"

namespace wallsync::sync {
namespace {

constexpr std::int64_t kPico = 1'000'000'000'000;

Int128 floor_div(Int128 a, Int128 b) {
  Int128 q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

Int128 ceil_div(Int128 a, Int128 b) {
  return -floor_div(-a, b);
}

}  // namespace

SimulatedPcClock::SimulatedPcClock(const Clock& base, Duration offset, double drift_ppm,
                                   TimePoint base_t0)
    : base_(&base), offset_(offset), drift_ppm_(drift_ppm), rate_pico_(0), t0_(base_t0) {
  if (!std::isfinite(drift_ppm) || std::fabs(drift_ppm) >= 1e6) {
    std::fprintf(stderr, "wallsync: bug: SimulatedPcClock drift_ppm %g out of range\n", drift_ppm);
    std::abort();
  }
  rate_pico_ = std::llround((1e6 + drift_ppm) * 1e6);
  if (rate_pico_ <= 0) rate_pico_ = 1;  // drift just above -1e6 ppm: slowest positive rate
}

TimePoint SimulatedPcClock::to_local(TimePoint base) const {
  const Int128 elapsed = static_cast<Int128>(to_ns(base) - to_ns(t0_));
  const Int128 scaled = floor_div(elapsed * rate_pico_, kPico);
  return from_ns(to_ns(offset_) + static_cast<std::int64_t>(scaled));
}

TimePoint SimulatedPcClock::to_base(TimePoint local) const {
  const Int128 since = static_cast<Int128>(to_ns(local)) - to_ns(offset_);
  const Int128 elapsed = ceil_div(since * kPico, rate_pico_);
  return from_ns(to_ns(t0_) + static_cast<std::int64_t>(elapsed));
}

}  // namespace wallsync::sync
