// The master's clock: the machine's CLOCK_MONOTONIC, the run's reference time.
//
// In a local run every process reads the same CLOCK_MONOTONIC, so master time
// is also "true time" (DESIGN.md, "Time"); std::chrono::steady_clock (and so
// asio::steady_timer) reads the same clock, so its time points convert 1:1.
// Thread safety: stateless; share freely.
#pragma once

#include <time.h>

#include <chrono>

#include "sync/time.h"

namespace wallsync::master {

class MonotonicClock final : public sync::Clock {
 public:
  sync::TimePoint now() const override { return read(); }
  static sync::TimePoint read() {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return sync::from_ns(static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec);
  }
  static std::chrono::steady_clock::time_point to_steady(sync::TimePoint t) {
    return std::chrono::steady_clock::time_point(
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(t.time_since_epoch()));
  }
};

}  // namespace wallsync::master
