#include "sync/genlock_servo.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "sync/retrace_clock.h"

namespace wallsync::sync {
namespace {

// pi.c waits this long between the first two samples before trusting a
// frequency estimate from them.
constexpr Duration kMinEstimateInterval = std::chrono::milliseconds(100);

double seconds(Duration d) {
  return static_cast<double>(d.count()) * 1e-9;
}

}  // namespace

Duration wrap_phase_error(Duration raw, std::int64_t period_fs) {
  if (period_fs <= 0) {
    std::fprintf(stderr, "wallsync: bug: wrap_phase_error with period_fs %lld\n",
                 static_cast<long long>(period_fs));
    std::abort();
  }
  const Int128 p = period_fs;
  const Int128 x = static_cast<Int128>(raw.count()) * kFemtosPerNano;
  Int128 r = (x + p / 2) % p;  // into [-p/2, p/2) after the shift below
  if (r < 0) r += p;
  r -= p / 2;
  // Back to ns, rounded to nearest.
  const Int128 ns = (r >= 0 ? r + kFemtosPerNano / 2 : r - kFemtosPerNano / 2) / kFemtosPerNano;
  return Duration(static_cast<std::int64_t>(ns));
}

GenlockServo::GenlockServo(GenlockServoParams params) : params_(params) {
  if (!std::isfinite(params_.max_slew_ppm) || params_.max_slew_ppm < 0.0)
    params_.max_slew_ppm = 0.0;
}

void GenlockServo::reset() {
  count_ = 0;
  state_ = GenlockState::kUnlocked;
  good_ = bad_ = 0;
}

GenlockCorrection GenlockServo::output(Duration step) const {
  return GenlockCorrection{step, freq_ppm_, state_};
}

void GenlockServo::track_lock(Duration abs_error) {
  if (state_ == GenlockState::kLocked) {
    bad_ = abs_error > params_.unlock_threshold ? bad_ + 1 : 0;
    if (bad_ >= params_.unlock_samples) {
      state_ = GenlockState::kLocking;
      bad_ = good_ = 0;
    }
    return;
  }
  good_ = abs_error <= params_.lock_threshold ? good_ + 1 : 0;
  if (good_ >= params_.lock_samples) {
    state_ = GenlockState::kLocked;
    good_ = bad_ = 0;
  }
}

GenlockCorrection GenlockServo::update(Duration phase_error, TimePoint t_local) {
  if (count_ > 0 && t_local <= last_time_) return output(Duration(0));
  const double max_ppb = params_.max_slew_ppm * 1e3;
  const Duration abs_error = phase_error < Duration(0) ? -phase_error : phase_error;

  if (count_ >= 2 && abs_error > params_.step_threshold) {
    // Sanity limit: start over from this sample, keeping the frequency.
    ++resets_;
    reset();
  }
  if (count_ == 0) {
    first_error_ = phase_error;
    first_time_ = last_time_ = t_local;
    count_ = 1;
    state_ = GenlockState::kUnlocked;
    return output(Duration(0));
  }
  if (count_ == 1) {
    const Duration span = t_local - first_time_;
    if (span < kMinEstimateInterval) return output(Duration(0));
    Duration diff = phase_error - first_error_;
    if (params_.period_fs > 0) diff = wrap_phase_error(diff, params_.period_fs);
    // e falls at the display's excess rate plus the adjustment in force:
    // the adjustment that holds e still is the current one plus de/dt.
    const double estimate = freq_ppm_ * 1e3 + static_cast<double>(diff.count()) / seconds(span);
    integral_ppb_ = std::clamp(estimate, -max_ppb, max_ppb);
    freq_ppm_ = integral_ppb_ * 1e-3;
    last_time_ = t_local;
    count_ = 2;
    state_ = GenlockState::kLocking;
    good_ = bad_ = 0;
    if (abs_error > params_.first_step_threshold) return output(-phase_error);
    track_lock(abs_error);
    return output(Duration(0));
  }

  const double dt = seconds(t_local - last_time_);
  last_time_ = t_local;
  const double e_rate = static_cast<double>(phase_error.count()) / dt;  // ns/s = ppb
  const double ki_term = params_.ki * e_rate;
  double ppb = params_.kp * e_rate + integral_ppb_ + ki_term;
  if (ppb > max_ppb) {
    ppb = max_ppb;
  } else if (ppb < -max_ppb) {
    ppb = -max_ppb;
  } else {
    integral_ppb_ += ki_term;  // integrate only while unclamped (anti-windup)
  }
  freq_ppm_ = ppb * 1e-3;
  track_lock(abs_error);
  return output(Duration(0));
}

}  // namespace wallsync::sync
