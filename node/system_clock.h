// The node's machine clock: CLOCK_MONOTONIC as a sync::Clock.
//
// In a local run every process reads the same CLOCK_MONOTONIC, so this is also
// the run's "true time" (DESIGN.md, "Time"); the node's own timeline is a
// sync::SimulatedPcClock over it. std::chrono::steady_clock (and so
// asio::steady_timer) reads the same clock on Linux, so time points convert 1:1.
// Thread safety: stateless; share freely.
#pragma once

#include <chrono>

#include "sync/time.h"

namespace wallsync::node {

class SystemClock final : public sync::Clock {
 public:
  sync::TimePoint now() const override { return read(); }
  static sync::TimePoint read();
  static std::chrono::steady_clock::time_point to_steady(sync::TimePoint t_mono) {
    return std::chrono::steady_clock::time_point(
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(t_mono.time_since_epoch()));
  }
};

}  // namespace wallsync::node
