#include "sync/retrace_clock.h"

#include <gtest/gtest.h>

#include <cmath>

namespace wallsync::sync {
namespace {

using std::chrono::microseconds;
using std::chrono::milliseconds;

constexpr std::int64_t kDayNs = 24LL * 3600 * 1'000'000'000;

TEST(RetraceClockTest, SixtyHertzRetracesAreOneSixtiethApart) {
  const RetraceClock c = RetraceClock::for_display(60.0, 0.0, Duration(0));
  EXPECT_EQ(c.period_fs(), 16'666'666'666'667);
  EXPECT_EQ(to_ns(c.retrace_time(0)), 0);
  EXPECT_EQ(to_ns(c.retrace_time(1)), 16'666'666);
  EXPECT_EQ(to_ns(c.retrace_time(3)), 50'000'000);
  EXPECT_EQ(to_ns(c.retrace_time(-1)), -16'666'667);
}

TEST(RetraceClockTest, IndexQueriesAgreeWithRetraceTimes) {
  const RetraceClock c = RetraceClock::for_display(59.94, 313.0, microseconds(4321));
  for (std::int64_t k : {-3, 0, 1, 17, 1000}) {
    const TimePoint r = c.retrace_time(k);
    EXPECT_EQ(c.index_at_or_after(r), k);
    EXPECT_EQ(c.index_at_or_after(r + Duration(1)), k + 1);
    EXPECT_EQ(c.index_of(r), k);
    EXPECT_EQ(c.index_of(r - Duration(1)), k - 1);
    EXPECT_EQ(c.next_at_or_after(r - Duration(1)), r);
    EXPECT_EQ(c.nearest_index(r + microseconds(100)), k);
    EXPECT_EQ(c.nearest_index(r - microseconds(100)), k);
  }
}

TEST(RetraceClockTest, PhaseErrorIsTheSignedDistanceToTheNearestRetrace) {
  const RetraceClock c = RetraceClock::for_display(100.0, 0.0, milliseconds(2));
  EXPECT_EQ(c.phase_error_of(from_ns(2'000'000 + 30'000)), microseconds(30));
  EXPECT_EQ(c.phase_error_of(from_ns(12'000'000 - 30'000)), -microseconds(30));
  EXPECT_EQ(c.phase_error_of(from_ns(2'000'000 + 4'999'999)), Duration(4'999'999));
  EXPECT_EQ(c.phase_error_of(from_ns(2'000'000 + 5'000'001)), -Duration(4'999'999));
}

// 30 days at 1000 Hz and at 1 Hz: retrace times come from the index exactly,
// so they equal index·period with nothing lost.
TEST(RetraceClockTest, ThirtyDaysAtOneKilohertzAndOneHertzLoseNothing) {
  for (double hz : {1000.0, 1.0}) {
    const RetraceClock c = RetraceClock::for_display(hz, 0.0, Duration(0));
    const auto per_day = static_cast<std::int64_t>(hz) * 24 * 3600;
    const std::int64_t k = 30 * per_day;
    EXPECT_EQ(to_ns(c.retrace_time(k)), 30 * kDayNs) << hz;
    EXPECT_EQ(c.index_of(from_ns(30 * kDayNs)), k);
    EXPECT_EQ(c.index_of(from_ns(30 * kDayNs - 1)), k - 1);
  }
}

TEST(RetraceClockTest, DriftingDisplayStaysExactOverThirtyDays) {
  for (double ppm : {-1000.0, 1000.0}) {
    const RetraceClock c = RetraceClock::for_display(1000.0, ppm, Duration(0));
    const std::int64_t k = 30LL * 24 * 3600 * 1000;
    // Against the rounded fs period (the clock's definition), exact to 1 ns.
    const Int128 exact = static_cast<Int128>(k) * c.period_fs();
    EXPECT_EQ(to_ns(c.retrace_time(k)), static_cast<std::int64_t>(exact / kFemtosPerNano));
    // Against the ideal frequency, within the fs rounding of the period (k·0.5 fs).
    const long double ideal = static_cast<long double>(k) * 1e6L / (1.0L + ppm * 1e-6L);
    EXPECT_LE(std::fabs(static_cast<long double>(to_ns(c.retrace_time(k))) - ideal), 2000.0L);
  }
}

TEST(RetraceClockTest, FrequencyAdjustIsClampedAndReanchorsAtTheNextRetrace) {
  RetraceClock c = RetraceClock::for_display(60.0, 0.0, Duration(0), 1000.0);
  const TimePoint now = c.retrace_time(10) - microseconds(1);
  const TimePoint r10 = c.retrace_time(10);
  const TimePoint r9 = c.retrace_time(9);
  EXPECT_DOUBLE_EQ(c.set_frequency_adjust_ppm(5000.0, now), 1000.0);
  EXPECT_DOUBLE_EQ(c.frequency_adjust_ppm(), 1000.0);
  // The 1 µs left of the frame shrinks by 1/1.001 (1 ns); the past stays.
  EXPECT_EQ(c.retrace_time(10), r10 - Duration(1));
  EXPECT_EQ(c.retrace_time(9), r9);
  EXPECT_EQ(c.index_of(r9), 9);
  EXPECT_EQ(c.index_of(now), 9);
  // Faster by 0.1 %: the period shrinks by 1/1.001.
  EXPECT_EQ(c.period_fs(), std::llround(16'666'666'666'667.0L / 1.001L));
  EXPECT_DOUBLE_EQ(c.set_frequency_adjust_ppm(-1e9, now), -1000.0);
  EXPECT_DOUBLE_EQ(c.set_frequency_adjust_ppm(std::nan(""), now), 0.0);
  EXPECT_EQ(c.period_fs(), c.base_period_fs());
  EXPECT_GT(c.period_fs(), 0);
}

TEST(RetraceClockTest, FrequencyChangeScalesTheRestOfTheCurrentFrame) {
  RetraceClock c = RetraceClock::for_display(1.0, 0.0, Duration(0), 1000.0);
  // Half-way through frame 0 → 1, run 0.1 % fast: 0.5 s left becomes 0.5/1.001 s.
  c.set_frequency_adjust_ppm(1000.0, from_ns(500'000'000));
  const std::int64_t rest = std::llround(5e14L / 1.001L);  // fs
  EXPECT_EQ(to_ns(c.retrace_time(1)), (500'000'000'000'000 + rest) / kFemtosPerNano);
  EXPECT_EQ(c.retrace_time(2) - c.retrace_time(1), Duration(std::llround(1e9L / 1.001L)));
  EXPECT_EQ(c.retrace_time(0), TimePoint{});
}

TEST(RetraceClockTest, RepeatedAdjustmentsKeepRetracesMonotonic) {
  RetraceClock c = RetraceClock::for_display(1000.0, 0.0, Duration(0), 1000.0);
  TimePoint now{};
  TimePoint last = c.retrace_time(c.index_of(now));
  std::int64_t last_index = c.index_of(now);
  for (int i = 0; i < 20000; ++i) {
    now += microseconds(733);
    c.set_frequency_adjust_ppm((i % 7 - 3) * 400.0, now);
    const TimePoint next = c.next_at_or_after(now);
    EXPECT_GE(next, now);
    EXPECT_GE(next, last);
    EXPECT_EQ(c.retrace_time(c.index_at_or_after(now)), next);
    EXPECT_LE(c.retrace_time(c.index_of(now)), now);
    EXPECT_GE(c.index_of(now), last_index);  // the index "showing" never goes back
    last = c.retrace_time(c.index_of(now));
    last_index = c.index_of(now);
  }
}

TEST(RetraceClockTest, StepPhaseMovesTheNextRetraceAndAllLaterOnes) {
  RetraceClock c = RetraceClock::for_display(50.0, 0.0, Duration(0));
  const TimePoint now = from_ns(25'000'000);  // between retrace 1 and 2
  const TimePoint r2 = c.retrace_time(2);
  const TimePoint r5 = c.retrace_time(5);
  c.step_phase(milliseconds(3), now);
  EXPECT_EQ(c.retrace_time(2), r2 + milliseconds(3));
  EXPECT_EQ(c.retrace_time(5), r5 + milliseconds(3));
  c.step_phase(-milliseconds(3), now);
  EXPECT_EQ(c.retrace_time(5), r5);
}

TEST(RetraceClockTest, PeriodForRefreshIncludesDisplayDrift) {
  EXPECT_EQ(RetraceClock::period_fs_for(1.0), 1'000'000'000'000'000);
  EXPECT_EQ(RetraceClock::period_fs_for(1000.0, 1000.0), std::llround(1e12L / 1.001L));
  EXPECT_EQ(RetraceClock::for_display(240.0, 0.0, Duration(0)).period_rounded(),
            Duration(4'166'667));
}

TEST(RetraceClockDeathTest, RejectsNonPositivePeriods) {
  EXPECT_DEATH(RetraceClock(TimePoint{}, 0), "period must be positive");
  EXPECT_DEATH(RetraceClock(TimePoint{}, -5), "period must be positive");
  EXPECT_DEATH(RetraceClock::period_fs_for(0.0), "refresh_hz");
}

}  // namespace
}  // namespace wallsync::sync
