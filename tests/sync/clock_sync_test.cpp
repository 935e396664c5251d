#include "sync/clock_sync.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "sync/sim_clock.h"

namespace wallsync::sync {
namespace {

using std::chrono::microseconds;
using std::chrono::milliseconds;
using std::chrono::seconds;

Duration abs(Duration d) {
  return d < Duration(0) ? -d : d;
}

// A node PC clock over true time (= master time) and a link whose one-way
// delays the test chooses.
struct Link {
  FakeClock truth;
  SimulatedPcClock pc;
  Link(Duration offset, double drift_ppm) : pc(truth, offset, drift_ppm) {}

  TimeSample exchange(TimePoint t, Duration out, Duration back) {
    TimeSample s;
    s.t1_local = pc.to_local(t);
    s.t2_master = t + out;
    s.t3_master = s.t2_master + microseconds(10);
    s.t4_local = pc.to_local(s.t3_master + back);
    return s;
  }
  // Error of the estimate of master time at true time t.
  Duration error_at(const ClockSync& cs, TimePoint t) const {
    return cs.to_master(pc.to_local(t)) - t;
  }
};

TEST(ClockSyncTest, SampleOffsetAndDelayFollowTheNtpFormulas) {
  TimeSample s{from_ns(100), from_ns(1150), from_ns(1160), from_ns(230)};
  EXPECT_EQ(s.offset(), Duration(((1150 - 100) + (1160 - 230)) / 2));
  EXPECT_EQ(s.delay(), Duration((230 - 100) - (1160 - 1150)));
}

TEST(ClockSyncTest, IsIdentityWithUnboundedErrorBeforeAnySample) {
  ClockSync cs;
  EXPECT_EQ(cs.to_master(from_ns(42)), from_ns(42));
  EXPECT_EQ(cs.to_local(from_ns(42)), from_ns(42));
  EXPECT_EQ(cs.error_bound(), Duration::max());
  EXPECT_FALSE(cs.synchronized());
}

TEST(ClockSyncTest, SymmetricPathGivesTheOffsetWithinHalfTheDelay) {
  Link link(milliseconds(37), 0.0);
  ClockSync cs;
  for (int i = 0; i < 8; ++i)
    EXPECT_EQ(cs.add_sample(
                  link.exchange(from_ns(i * 250'000'000LL), microseconds(50), microseconds(50))),
              SampleVerdict::kAccepted);
  EXPECT_TRUE(cs.synchronized());
  EXPECT_LE(abs(link.error_at(cs, from_ns(2'000'000'000))), microseconds(1));
  EXPECT_LE(cs.error_bound(), microseconds(60));
  EXPECT_LE(abs(cs.offset() + milliseconds(37)), microseconds(1));
}

TEST(ClockSyncTest, EstimatesTheRelativeDrift) {
  Link link(Duration(0), 200.0);
  ClockSync cs;
  for (int i = 0; i < 32; ++i)
    cs.add_sample(link.exchange(from_ns(i * 250'000'000LL), microseconds(40), microseconds(60)));
  // offset = master − local = −d/(1+d) per unit of local time.
  const double expected = -200.0 / (1.0 + 200e-6);
  EXPECT_NEAR(cs.drift_ppm(), expected, cs.drift_uncertainty_ppm() + 1e-9);
  EXPECT_LT(cs.drift_uncertainty_ppm(), 20.0);
}

TEST(ClockSyncTest, ToLocalInvertsToMaster) {
  Link link(-seconds(3), -150.0);
  ClockSync cs;
  for (int i = 0; i < 10; ++i)
    cs.add_sample(link.exchange(from_ns(i * 250'000'000LL), microseconds(70), microseconds(30)));
  for (std::int64_t l :
       {std::int64_t{-3'000'000'000}, std::int64_t{0}, std::int64_t{86'400'000'000'000}}) {
    const TimePoint local = from_ns(l);
    EXPECT_LE(abs(cs.to_local(cs.to_master(local)) - local), Duration(1)) << l;
  }
}

// The bound is the contract: for asymmetric jitter up to 1 ms, 200 ppm drift
// and rare spikes, the true error never exceeds the reported bound, at the
// sample and between samples.
TEST(ClockSyncTest, TrueErrorStaysWithinTheReportedBoundUnderJitterAndSpikes) {
  for (double drift : {-200.0, 0.0, 200.0}) {
    Link link(milliseconds(12), drift);
    ClockSync cs;
    std::mt19937_64 rng(7);
    auto delay = [&]() {
      Duration d = microseconds(50) + Duration(static_cast<std::int64_t>(rng() % 1'000'000));
      if (rng() % 50 == 0) d += milliseconds(20);
      return d;
    };
    std::int64_t checked = 0;
    for (int i = 0; i < 2000; ++i) {
      const TimePoint t = from_ns(i * 250'000'000LL);
      cs.add_sample(link.exchange(t, delay(), delay()));
      for (Duration later : {milliseconds(1), milliseconds(125), milliseconds(249)}) {
        const TimePoint q = t + later;
        const TimePoint local = link.pc.to_local(q);
        ASSERT_LE(abs(link.error_at(cs, q)), cs.error_bound(local)) << drift << " at sample " << i;
        ++checked;
      }
    }
    EXPECT_EQ(checked, 6000);
    EXPECT_TRUE(cs.synchronized());
    // Min-delay filtering over the window keeps the estimate far better than the jitter.
    EXPECT_LT(cs.error_bound(), microseconds(300)) << drift;
    EXPECT_GT(cs.spikes_rejected(), 0);
  }
}

TEST(ClockSyncTest, RejectsPopcornSpikesButFollowsAPersistentChange) {
  Link link(Duration(0), 0.0);
  ClockSync cs;
  for (int i = 0; i < 10; ++i)
    cs.add_sample(link.exchange(from_ns(i * 250'000'000LL), microseconds(50), microseconds(50)));
  const std::int64_t base = 10 * 250'000'000LL;
  EXPECT_EQ(cs.add_sample(link.exchange(from_ns(base), milliseconds(30), microseconds(50))),
            SampleVerdict::kSpike);
  EXPECT_EQ(cs.spikes_rejected(), 1);
  EXPECT_EQ(cs.sample_count(), 10u);
  // A path that stays slow is accepted after max_consecutive_spikes (4).
  SampleVerdict v = SampleVerdict::kSpike;
  int n = 1;
  while (v == SampleVerdict::kSpike && n < 10) {
    v = cs.add_sample(
        link.exchange(from_ns(base + n * 250'000'000LL), milliseconds(30), microseconds(50)));
    ++n;
  }
  EXPECT_EQ(v, SampleVerdict::kAccepted);
  EXPECT_EQ(n, 5);
}

TEST(ClockSyncTest, DetectsAClockStepAndResynchronizes) {
  Link link(Duration(0), 100.0);
  ClockSync cs;
  int i = 0;
  for (; i < 20; ++i)
    cs.add_sample(link.exchange(from_ns(i * 250'000'000LL), microseconds(50), microseconds(50)));
  link.pc.step(milliseconds(10));
  EXPECT_EQ(
      cs.add_sample(link.exchange(from_ns(i * 250'000'000LL), microseconds(50), microseconds(50))),
      SampleVerdict::kStepDetected);
  EXPECT_EQ(cs.steps_detected(), 1);
  EXPECT_FALSE(cs.synchronized());  // fewer than min_samples since the step
  for (++i; i < 26; ++i)
    cs.add_sample(link.exchange(from_ns(i * 250'000'000LL), microseconds(50), microseconds(50)));
  EXPECT_TRUE(cs.synchronized());
  const TimePoint q = from_ns(i * 250'000'000LL);
  EXPECT_LE(abs(link.error_at(cs, q)), cs.error_bound(link.pc.to_local(q)));
  EXPECT_LT(abs(link.error_at(cs, q)), microseconds(100));
}

TEST(ClockSyncTest, IgnoresImpossibleSamples) {
  ClockSync cs;
  EXPECT_EQ(cs.add_sample({from_ns(100), from_ns(50), from_ns(60), from_ns(90)}),
            SampleVerdict::kInvalid);  // t4 < t1
  EXPECT_EQ(cs.add_sample({from_ns(100), from_ns(60), from_ns(50), from_ns(190)}),
            SampleVerdict::kInvalid);  // t3 < t2
  EXPECT_EQ(cs.add_sample({from_ns(100), from_ns(60), from_ns(200), from_ns(150)}),
            SampleVerdict::kInvalid);  // master held it longer than the round trip
  EXPECT_EQ(cs.sample_count(), 0u);
}

TEST(ClockSyncTest, HugeJitterStaysFiniteAndBounded) {
  Link link(seconds(100), -1000.0);
  ClockSync cs;
  std::mt19937_64 rng(3);
  for (int i = 0; i < 400; ++i) {
    const TimePoint t = from_ns(i * 250'000'000LL);
    const Duration out = Duration(static_cast<std::int64_t>(rng() % 2'000'000'000));
    const Duration back = Duration(static_cast<std::int64_t>(rng() % 2'000'000'000));
    cs.add_sample(link.exchange(t, out, back));
    EXPECT_TRUE(std::isfinite(cs.drift_ppm()));
    EXPECT_LE(abs(link.error_at(cs, t)), cs.error_bound(link.pc.to_local(t))) << i;
  }
}

}  // namespace
}  // namespace wallsync::sync
