#include "node/precise_wait.h"

#include <pthread.h>
#include <sched.h>
#include <sys/prctl.h>
#include <time.h>

#include <cerrno>
#include <cstdint>
#include <optional>

#include "node/system_clock.h"

namespace wallsync::node {
namespace {

timespec to_timespec(sync::TimePoint t) {
  const std::int64_t ns = sync::to_ns(t);
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  return ts;
}

// Sleeps until t (absolute); EINTR just sleeps again.
void sleep_until(sync::TimePoint t) {
  const timespec ts = to_timespec(t);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

bool cancelled(const PreciseWaitOptions& o) {
  return o.cancel != nullptr && o.cancel->load(std::memory_order_relaxed);
}

}  // namespace

RealtimeScope::RealtimeScope(int priority) {
  sched_param old{};
  if (pthread_getschedparam(pthread_self(), &old_policy_, &old) != 0) return;
  old_priority_ = old.sched_priority;
  sched_param p{};
  p.sched_priority = priority;
  raised_ = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) == 0;
}

RealtimeScope::~RealtimeScope() {
  if (!raised_) return;
  sched_param old{};
  old.sched_priority = old_priority_;
  pthread_setschedparam(pthread_self(), old_policy_, &old);
}

bool set_minimal_timer_slack() {
  return prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL) == 0;
}

WaitResult wait_until(sync::TimePoint deadline_mono, const PreciseWaitOptions& options) {
  thread_local const bool slack_set = set_minimal_timer_slack();
  (void)slack_set;
  WaitResult r;
  std::optional<RealtimeScope> rt;
  if (options.realtime) rt.emplace();
  r.realtime = rt && rt->raised();
  for (sync::TimePoint now = SystemClock::read(); now < deadline_mono; now = SystemClock::read()) {
    if (cancelled(options)) {
      r.woke = now;
      r.error = now - deadline_mono;
      r.cancelled = true;
      return r;
    }
    const sync::TimePoint slice_end = now + options.slice;
    sleep_until(slice_end < deadline_mono ? slice_end : deadline_mono);
  }
  const sync::TimePoint now = SystemClock::read();
  r.woke = now;
  r.error = now - deadline_mono;
  return r;
}

}  // namespace wallsync::node
