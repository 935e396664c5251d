#include "node/precise_wait.h"

#include <sched.h>
#include <sys/prctl.h>

#include <atomic>
#include <thread>

#include <gtest/gtest.h>

#include "node/system_clock.h"

namespace wallsync::node {
namespace {

using std::chrono::microseconds;
using std::chrono::milliseconds;

TEST(PreciseWait, NeverWakesBeforeTheDeadlineAndReportsTheWakeError) {
  for (const sync::Duration ahead :
       {sync::Duration(microseconds(50)), sync::Duration(microseconds(700)),
        sync::Duration(milliseconds(3))}) {
    const sync::TimePoint deadline = SystemClock::read() + ahead;
    const WaitResult r = wait_until(deadline);
    EXPECT_FALSE(r.cancelled);
    EXPECT_GE(r.woke, deadline);
    EXPECT_EQ(r.error, r.woke - deadline);
    EXPECT_GE(r.error, sync::Duration::zero());
    EXPECT_LE(r.woke, SystemClock::read());
  }
}

TEST(PreciseWait, DeadlineInThePastReturnsAtOnceWithItsLateness) {
  const sync::TimePoint deadline = SystemClock::read() - milliseconds(5);
  const WaitResult r = wait_until(deadline);
  EXPECT_FALSE(r.cancelled);
  EXPECT_GE(r.error, milliseconds(5));
}

TEST(PreciseWait, SlicedLongWaitStillEndsAfterTheDeadline) {
  PreciseWaitOptions o;
  o.slice = microseconds(300);  // many slices inside one wait
  const sync::TimePoint deadline = SystemClock::read() + milliseconds(4);
  const WaitResult r = wait_until(deadline, o);
  EXPECT_GE(r.woke, deadline);
}

TEST(PreciseWait, CancelFlagEndsALongWaitEarly) {
  std::atomic<bool> cancel{false};
  PreciseWaitOptions o;
  o.cancel = &cancel;
  o.slice = milliseconds(5);
  const sync::TimePoint deadline = SystemClock::read() + std::chrono::seconds(60);
  std::thread setter([&] {
    std::this_thread::sleep_for(milliseconds(20));
    cancel = true;
  });
  const WaitResult r = wait_until(deadline, o);
  setter.join();
  EXPECT_TRUE(r.cancelled);
  EXPECT_LT(r.woke, deadline);
  EXPECT_LT(r.error, sync::Duration::zero());
}

TEST(PreciseWait, WaitingLowersTheThreadsTimerSlackToOneNanosecond) {
  std::thread t([] {
    (void)wait_until(SystemClock::read() + microseconds(10));
    EXPECT_EQ(prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0), 1);
  });
  t.join();
}

TEST(PreciseWait, RealtimeWaitGivesTheThreadItsNormalPolicyBack) {
  std::thread t([] {
    PreciseWaitOptions o;
    o.realtime = true;
    const sync::TimePoint deadline = SystemClock::read() + microseconds(300);
    const WaitResult r = wait_until(deadline, o);
    EXPECT_GE(r.woke, deadline);
    // Raised or refused, the caller's own work runs under its old policy.
    EXPECT_EQ(sched_getscheduler(0), SCHED_OTHER);
  });
  t.join();
}

}  // namespace
}  // namespace wallsync::node
