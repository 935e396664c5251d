#include "sync/genlock_servo.h"

#include <gtest/gtest.h>

#include <cmath>

#include "sync/retrace_clock.h"

namespace wallsync::sync {
namespace {

using std::chrono::microseconds;
using std::chrono::milliseconds;
using std::chrono::seconds;

TimePoint at_s(double s) {
  return from_ns(static_cast<std::int64_t>(s * 1e9));
}

TEST(WrapPhaseErrorTest, WrapsIntoPlusMinusHalfAPeriod) {
  const std::int64_t p = RetraceClock::period_fs_for(60.0);  // 16.666… ms
  EXPECT_EQ(wrap_phase_error(milliseconds(1), p), milliseconds(1));
  EXPECT_EQ(wrap_phase_error(milliseconds(10), p), Duration(10'000'000 - 16'666'667));
  EXPECT_EQ(wrap_phase_error(-milliseconds(10), p), Duration(16'666'667 - 10'000'000));
  EXPECT_EQ(wrap_phase_error(milliseconds(100) + microseconds(3), p), microseconds(3));
}

TEST(GenlockServoTest, FirstSampleIsOnlyRemembered) {
  GenlockServo servo;
  const GenlockCorrection c = servo.update(milliseconds(8), at_s(0));
  EXPECT_EQ(c.state, GenlockState::kUnlocked);
  EXPECT_EQ(c.phase_step, Duration(0));
  EXPECT_EQ(c.frequency_adjust_ppm, 0.0);
}

TEST(GenlockServoTest, SecondSampleStepsThePhaseAndEstimatesTheFrequency) {
  GenlockServo servo;
  servo.update(milliseconds(1), at_s(0));
  // The error fell 100 µs in 1 s: the display runs 100 ppm fast.
  const GenlockCorrection c = servo.update(microseconds(900), at_s(1));
  EXPECT_EQ(c.state, GenlockState::kLocking);
  EXPECT_EQ(c.phase_step, -microseconds(900));
  EXPECT_NEAR(c.frequency_adjust_ppm, -100.0, 1e-9);
}

TEST(GenlockServoTest, SmallInitialErrorIsSlewedNotStepped) {
  GenlockServo servo;
  servo.update(microseconds(10), at_s(0));
  const GenlockCorrection c = servo.update(microseconds(10), at_s(1));
  EXPECT_EQ(c.phase_step, Duration(0));
  EXPECT_EQ(c.state, GenlockState::kLocking);
}

TEST(GenlockServoTest, WaitsForASpanLongEnoughToEstimateFrequency) {
  GenlockServo servo;
  servo.update(milliseconds(1), at_s(0));
  EXPECT_EQ(servo.update(milliseconds(1), at_s(0.01)).state, GenlockState::kUnlocked);
  EXPECT_EQ(servo.update(milliseconds(1), at_s(0.5)).state, GenlockState::kLocking);
}

TEST(GenlockServoTest, UnwrapsTheFrequencyEstimateAcrossHalfAPeriod) {
  GenlockServoParams p;
  p.period_fs = RetraceClock::period_fs_for(60.0);
  GenlockServo servo(p);
  // −8.33 ms then +8.33 ms − 50 µs: a 50 µs fall across the wrap, not +16 ms.
  servo.update(-Duration(8'333'300), at_s(0));
  const GenlockCorrection c = servo.update(Duration(8'333'333 - 50'000 + 33), at_s(1));
  EXPECT_NEAR(c.frequency_adjust_ppm, -50.0, 0.1);
}

TEST(GenlockServoTest, ClampsItsOutputWithoutWindingUp) {
  GenlockServoParams p;
  p.max_slew_ppm = 100.0;
  GenlockServo servo(p);
  servo.update(Duration(0), at_s(0));
  servo.update(Duration(0), at_s(1));  // frequency estimate 0
  for (int i = 2; i < 50; ++i) {
    const GenlockCorrection c = servo.update(microseconds(1500), at_s(i));
    EXPECT_DOUBLE_EQ(c.frequency_adjust_ppm, 100.0);
  }
  // Had the integrator run while clamped it would hold ~48·0.3·1500 ppb;
  // without windup a zero error brings the output straight back to 0.
  EXPECT_DOUBLE_EQ(servo.update(Duration(0), at_s(50)).frequency_adjust_ppm, 0.0);
}

TEST(GenlockServoTest, LocksWithHysteresis) {
  GenlockServo servo;
  servo.update(Duration(0), at_s(0));
  servo.update(Duration(0), at_s(1));
  EXPECT_EQ(servo.update(microseconds(50), at_s(2)).state, GenlockState::kLocking);
  EXPECT_EQ(servo.update(microseconds(50), at_s(3)).state, GenlockState::kLocked);
  // Between the lock (200 µs) and unlock (1 ms) thresholds: stays locked.
  EXPECT_EQ(servo.update(microseconds(600), at_s(4)).state, GenlockState::kLocked);
  // One sample over the unlock threshold is not enough …
  EXPECT_EQ(servo.update(microseconds(1500), at_s(5)).state, GenlockState::kLocked);
  EXPECT_EQ(servo.update(microseconds(100), at_s(6)).state, GenlockState::kLocked);
  // … two in a row are.
  servo.update(microseconds(1500), at_s(7));
  EXPECT_EQ(servo.update(-microseconds(1500), at_s(8)).state, GenlockState::kLocking);
}

TEST(GenlockServoTest, ResetsAndStepsAgainPastTheSanityLimit) {
  GenlockServo servo;
  servo.update(Duration(0), at_s(0));
  servo.update(Duration(0), at_s(1));
  const GenlockCorrection c = servo.update(milliseconds(5), at_s(2));
  EXPECT_EQ(c.state, GenlockState::kUnlocked);
  EXPECT_EQ(c.phase_step, Duration(0));
  EXPECT_EQ(servo.resets(), 1);
  const GenlockCorrection again = servo.update(milliseconds(5), at_s(3));
  EXPECT_EQ(again.phase_step, -milliseconds(5));
  EXPECT_EQ(again.state, GenlockState::kLocking);
}

TEST(GenlockServoTest, IgnoresSamplesThatDoNotAdvanceInTime) {
  GenlockServo servo;
  servo.update(milliseconds(1), at_s(1));
  const GenlockCorrection c = servo.update(milliseconds(1), at_s(1));
  EXPECT_EQ(c.state, GenlockState::kUnlocked);
  EXPECT_EQ(servo.update(milliseconds(1), at_s(2)).phase_step, -milliseconds(1));
}

// The servo on an ideal plant: e falls at the display's excess rate plus the
// adjustment, so the integral must converge to minus the drift.
TEST(GenlockServoTest, ConvergesOnAnIdealPlantWithoutOscillating) {
  for (double drift_ppm : {-900.0, -100.0, 0.0, 350.0, 900.0}) {
    GenlockServo servo;
    double e_ns = 8e6;
    double f_ppm = 0.0;
    double prev_abs = 1e30;
    int growths = 0;
    for (int i = 0; i < 60; ++i) {
      const GenlockCorrection c = servo.update(Duration(std::llround(e_ns)), at_s(i * 0.25));
      e_ns += static_cast<double>(c.phase_step.count());
      f_ppm = c.frequency_adjust_ppm;
      e_ns -= (drift_ppm + f_ppm) * 1e3 * 0.25;
      if (i > 10 && std::fabs(e_ns) > prev_abs + 1.0) ++growths;
      prev_abs = std::fabs(e_ns);
    }
    EXPECT_LT(std::fabs(e_ns), 1.0) << drift_ppm;
    EXPECT_NEAR(f_ppm, -drift_ppm, 0.01) << drift_ppm;
    EXPECT_EQ(servo.state(), GenlockState::kLocked);
    EXPECT_LE(growths, 3) << drift_ppm;  // a damped loop, not a sustained oscillation
  }
}

TEST(GenlockStateTest, SpellsTheTimingCsvNames) {
  EXPECT_EQ(to_string(GenlockState::kUnlocked), "UNLOCKED");
  EXPECT_EQ(to_string(GenlockState::kLocking), "LOCKING");
  EXPECT_EQ(to_string(GenlockState::kLocked), "LOCKED");
  EXPECT_EQ(genlock_state_from_wire(2), GenlockState::kLocked);
  EXPECT_FALSE(genlock_state_from_wire(3).has_value());
}

}  // namespace
}  // namespace wallsync::sync
