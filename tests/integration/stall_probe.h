// An independent witness of machine stalls during a run.
//
// One thread per CPU, pinned to it and at SCHED_FIFO 30 (above every wallsync
// thread), sleeps 1 ms at a time to absolute CLOCK_MONOTONIC deadlines and
// records each wake-up later than `threshold`: while such a thread cannot run,
// nothing of lower priority on that CPU can either, so a stall it saw is the
// machine's (a virtual CPU not scheduled, an interrupt storm), not wallsync's.
// Where real-time priority or pinning is refused the probe runs as it can and
// realtime() is false: its stalls then explain nothing. Thread safety: stalls() after stop() only.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>
#include <vector>

namespace wallsync::integration {

struct Stall {
  std::int64_t from_ns = 0;  // CLOCK_MONOTONIC: the deadline it should have woken at
  std::int64_t to_ns = 0;    // when it woke
  int cpu = 0;
};

class StallProbe {
 public:
  explicit StallProbe(std::chrono::microseconds threshold = std::chrono::microseconds(1000));
  ~StallProbe();
  StallProbe(const StallProbe&) = delete;
  StallProbe& operator=(const StallProbe&) = delete;

  void stop();
  bool realtime() const { return realtime_; }
  const std::vector<Stall>& stalls() const { return stalls_; }
  // A recorded stall of at least min_ns overlapping [from_ns, to_ns].
  bool stalled_within(std::int64_t from_ns, std::int64_t to_ns, std::int64_t min_ns = 0) const;

 private:
  void run(int cpu, std::vector<Stall>* out);

  std::int64_t threshold_ns_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> realtime_{true};
  std::vector<std::thread> threads_;
  std::vector<std::vector<Stall>> per_cpu_;
  std::vector<Stall> stalls_;
};

}  // namespace wallsync::integration
