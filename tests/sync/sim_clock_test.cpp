#include "sync/sim_clock.h"

#include <gtest/gtest.h>

#include <cmath>

namespace wallsync::sync {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

constexpr std::int64_t kThirtyDaysNs = 30LL * 24 * 3600 * 1'000'000'000;

TEST(FakeClockTest, MovesOnlyWhenSetOrAdvanced) {
  FakeClock clock(from_ns(5));
  EXPECT_EQ(to_ns(clock.now()), 5);
  clock.advance(Duration(10));
  EXPECT_EQ(to_ns(clock.now()), 15);
  clock.set(from_ns(-3));
  EXPECT_EQ(to_ns(clock.now()), -3);
}

TEST(SimulatedPcClockTest, AppliesOffsetAndDriftToTheBaseClock) {
  FakeClock base;
  SimulatedPcClock pc(base, milliseconds(7), 100.0);
  EXPECT_EQ(to_ns(pc.now()), 7'000'000);
  base.set(from_ns(1'000'000'000));
  // 1 s at +100 ppm is 1 s + 100 µs.
  EXPECT_EQ(to_ns(pc.now()), 7'000'000 + 1'000'100'000);
}

TEST(SimulatedPcClockTest, IsExactOverThirtyDaysAtExtremeDrift) {
  FakeClock base;
  for (double ppm : {-1000.0, -200.0, 0.0, 123.456789, 1000.0}) {
    SimulatedPcClock pc(base, Duration(0), ppm);
    const std::int64_t local = to_ns(pc.to_local(from_ns(kThirtyDaysNs)));
    // Exact: 30 days · (1 + ppm·1e-6), computed here in long double.
    const long double expected =
        static_cast<long double>(kThirtyDaysNs) * (1.0L + static_cast<long double>(ppm) * 1e-6L);
    EXPECT_LE(std::fabs(static_cast<long double>(local) - expected), 1.0L) << ppm;
  }
}

TEST(SimulatedPcClockTest, ToBaseIsTheExactInverse) {
  FakeClock base;
  SimulatedPcClock pc(base, milliseconds(-250), -733.25, from_ns(123));
  for (std::int64_t b : {std::int64_t{-5'000'000'000}, std::int64_t{0}, std::int64_t{1},
                         std::int64_t{999'999'937}, kThirtyDaysNs}) {
    const TimePoint local = pc.to_local(from_ns(b));
    const TimePoint back = pc.to_base(local);
    EXPECT_LE(to_ns(back), b);
    EXPECT_EQ(pc.to_local(back), local);
    // The earliest such base time: one ns earlier reads less.
    EXPECT_LT(pc.to_local(back - Duration(1)), local);
  }
}

TEST(SimulatedPcClockTest, IsMonotonicNanosecondByNanosecond) {
  FakeClock base;
  SimulatedPcClock fast(base, Duration(0), 999'999.0);  // runs almost twice as fast
  SimulatedPcClock slow(base, Duration(0), -999'999.0);
  for (std::int64_t b = kThirtyDaysNs; b < kThirtyDaysNs + 2000; ++b) {
    EXPECT_LT(fast.to_local(from_ns(b)), fast.to_local(from_ns(b + 1)));
    EXPECT_LE(slow.to_local(from_ns(b)), slow.to_local(from_ns(b + 1)));
  }
}

TEST(SimulatedPcClockTest, StepShiftsEveryLaterReading) {
  FakeClock base(from_ns(1'000'000'000));
  SimulatedPcClock pc(base, Duration(0), 50.0);
  const TimePoint before = pc.now();
  pc.step(milliseconds(10));
  EXPECT_EQ(pc.now() - before, milliseconds(10));
  EXPECT_EQ(pc.offset(), milliseconds(10));
  pc.step(-seconds(1));
  EXPECT_EQ(pc.now() - before, milliseconds(10) - seconds(1));
}

}  // namespace
}  // namespace wallsync::sync
