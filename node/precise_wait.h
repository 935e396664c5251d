// Precise waiting until an absolute CLOCK_MONOTONIC deadline (a retrace).
//
// wait_until() sleeps with clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)
// after lowering the calling thread's timer slack to 1 ns
// (prctl(PR_SET_TIMERSLACK, 1); the default 50 µs slack would be added to
// every wake-up). An absolute deadline does not accumulate the error of a
// relative sleep that was itself late to start. It never returns before the deadline, unless cancelled: long waits sleep in
// slices so that a cancel flag set by another thread ends them promptly (the
// node must exit within a second of the master's death). The returned wake-up
// error (woke − deadline, >= 0) is what the node records as wake_error_us.
// With `realtime`, the calling thread runs under SCHED_FIFO (a low real-time
// priority) for the wait only and gets its old policy back before returning:
// on a loaded machine an ordinary thread can be scheduled a millisecond or
// more after its timer fires, which misses the retrace. Only the wait is
// raised, never the caller's work (a renderer's worker threads, created
// outside the wait, keep the normal policy). Where the kernel refuses (no
// CAP_SYS_NICE, RLIMIT_RTPRIO 0) the wait runs at normal priority and
// WaitResult::realtime says so.
// Thread safety: reentrant; the timer slack is set per calling thread.
#pragma once

#include <atomic>
#include <chrono>

#include "sync/time.h"

namespace wallsync::node {

struct PreciseWaitOptions {
  const std::atomic<bool>* cancel = nullptr;             // checked between slices
  sync::Duration slice = std::chrono::milliseconds(20);  // longest single sleep
  bool realtime = false;                                 // SCHED_FIFO for the wait, if allowed
};

inline constexpr int kRealtimeWaitPriority =
    10;  // of 1..99: above normal threads, below the kernel's

struct WaitResult {
  sync::TimePoint woke{};  // CLOCK_MONOTONIC when the wait ended
  sync::Duration error{};  // woke − deadline; >= 0 unless cancelled
  bool cancelled = false;
  bool realtime = false;  // the wait ran under SCHED_FIFO
};

// SCHED_FIFO at `priority` for the calling thread while it lives, then the
// thread's previous policy again; raised() is false where the kernel refused.
class RealtimeScope {
 public:
  explicit RealtimeScope(int priority = kRealtimeWaitPriority);
  ~RealtimeScope();
  RealtimeScope(const RealtimeScope&) = delete;
  RealtimeScope& operator=(const RealtimeScope&) = delete;
  bool raised() const { return raised_; }

 private:
  int old_policy_ = 0;
  int old_priority_ = 0;
  bool raised_ = false;
};

// Sets PR_SET_TIMERSLACK to 1 ns for the calling thread. Returns false when
// the kernel refused (the wait still works, with coarser wake-ups).
bool set_minimal_timer_slack();

// Requires: options.slice > 0.
WaitResult wait_until(sync::TimePoint deadline_mono, const PreciseWaitOptions& options = {});

}  // namespace wallsync::node
