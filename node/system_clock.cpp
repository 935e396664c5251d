#include "node/system_clock.h"

#include <time.h>

#include <cstdint>

namespace wallsync::node {

sync::TimePoint SystemClock::read() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return sync::from_ns(static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec);
}

}  // namespace wallsync::node
