#include "sync/retrace_clock.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace wallsync::sync {
namespace {

void check(bool cond, const char* what) {
  if (!cond) {
    std::fprintf(stderr, "wallsync: bug: RetraceClock: %s\n", what);
    std::abort();
  }
}

Int128 floor_div(Int128 a, Int128 b) {
  Int128 q = a / b;
  if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
  return q;
}

Int128 ceil_div(Int128 a, Int128 b) {
  return -floor_div(-a, b);
}

std::int64_t narrow(Int128 v) {
  check(v <= INT64_MAX && v >= INT64_MIN, "time or index out of the int64 range");
  return static_cast<std::int64_t>(v);
}

}  // namespace

RetraceClock::RetraceClock(TimePoint epoch, std::int64_t period_fs, double max_slew_ppm)
    : base_period_fs_(period_fs),
      period_fs_(period_fs),
      max_slew_ppm_(max_slew_ppm),
      anchor_fs_(static_cast<Int128>(to_ns(epoch)) * kFemtosPerNano),
      prev_fs_(anchor_fs_),
      prev_period_fs_(period_fs) {
  check(period_fs > 0, "period must be positive");
  check(std::isfinite(max_slew_ppm) && max_slew_ppm >= 0.0 && max_slew_ppm <= 1e5,
        "max_slew_ppm must be in [0, 1e5]");
}

std::int64_t RetraceClock::period_fs_for(double refresh_hz, double drift_ppm) {
  check(std::isfinite(refresh_hz) && refresh_hz > 0.0 && refresh_hz <= 1e6,
        "refresh_hz must be in (0, 1e6]");
  check(std::isfinite(drift_ppm) && std::fabs(drift_ppm) < 1e5, "display drift out of range");
  const long double hz =
      static_cast<long double>(refresh_hz) * (1.0L + static_cast<long double>(drift_ppm) * 1e-6L);
  const long double fs = 1e15L / hz;
  check(fs < 9.2e18L, "period too long for femtoseconds in int64");
  return std::max<std::int64_t>(1, std::llround(fs));
}

RetraceClock RetraceClock::for_display(double refresh_hz, double display_drift_ppm, Duration phase,
                                       double max_slew_ppm, TimePoint t0) {
  return RetraceClock(t0 + phase, period_fs_for(refresh_hz, display_drift_ppm), max_slew_ppm);
}

Int128 RetraceClock::exact_fs(std::int64_t index) const {
  if (index >= anchor_index_)
    return anchor_fs_ + static_cast<Int128>(index - anchor_index_) * period_fs_;
  return prev_fs_ + static_cast<Int128>(index - prev_index_) * prev_period_fs_;
}

TimePoint RetraceClock::retrace_time(std::int64_t index) const {
  return from_ns(narrow(floor_div(exact_fs(index), kFemtosPerNano)));
}

std::int64_t RetraceClock::index_at_or_after(TimePoint t) const {
  // floor(T_k / 1e6) >= t  <=>  T_k >= t·1e6.
  const Int128 target = static_cast<Int128>(to_ns(t)) * kFemtosPerNano;
  if (target >= anchor_fs_)
    return narrow(anchor_index_ + ceil_div(target - anchor_fs_, period_fs_));
  const Int128 k = prev_index_ + ceil_div(target - prev_fs_, prev_period_fs_);
  return narrow(std::min<Int128>(k, anchor_index_));
}

std::int64_t RetraceClock::index_of(TimePoint t) const {
  // floor(T_k / 1e6) <= t  <=>  T_k < (t + 1)·1e6.
  const Int128 limit = (static_cast<Int128>(to_ns(t)) + 1) * kFemtosPerNano;
  if (limit > anchor_fs_)
    return narrow(anchor_index_ + ceil_div(limit - anchor_fs_, period_fs_) - 1);
  const Int128 k = prev_index_ + ceil_div(limit - prev_fs_, prev_period_fs_) - 1;
  return narrow(std::min<Int128>(k, anchor_index_ - 1));
}

std::int64_t RetraceClock::nearest_index(TimePoint t) const {
  const Int128 at = static_cast<Int128>(to_ns(t)) * kFemtosPerNano;
  const std::int64_t before = index_of(t);
  // Ties go to the later retrace.
  return (exact_fs(before + 1) - at <= at - exact_fs(before)) ? before + 1 : before;
}

Duration RetraceClock::phase_error_of(TimePoint t) const {
  const Int128 at = static_cast<Int128>(to_ns(t)) * kFemtosPerNano;
  const Int128 diff_fs = at - exact_fs(nearest_index(t));
  // Round to the nearest ns (the exact retrace is finer than a ns).
  return Duration(narrow(floor_div(2 * diff_fs + kFemtosPerNano, 2 * kFemtosPerNano)));
}

Duration RetraceClock::period_rounded() const {
  return Duration((period_fs_ + kFemtosPerNano / 2) / kFemtosPerNano);
}

void RetraceClock::reanchor(std::int64_t index) {
  // A `now` older than the anchor changes the current segment only.
  if (index <= anchor_index_) return;
  const Int128 at = exact_fs(index);
  prev_index_ = anchor_index_;
  prev_fs_ = anchor_fs_;
  prev_period_fs_ = period_fs_;
  anchor_index_ = index;
  anchor_fs_ = at;
}

double RetraceClock::set_frequency_adjust_ppm(double ppm, TimePoint now) {
  if (!std::isfinite(ppm)) ppm = 0.0;
  ppm = std::clamp(ppm, -max_slew_ppm_, max_slew_ppm_);
  const std::int64_t a = index_at_or_after(now);
  reanchor(a);
  const long double p =
      static_cast<long double>(base_period_fs_) / (1.0L + static_cast<long double>(ppm) * 1e-6L);
  const std::int64_t new_period = std::max<std::int64_t>(1, std::llround(p));
  // A pixel-clock change acts at once: the rest of the frame in progress
  // scales with the period, so the next retrace stays at or after `now`.
  const Int128 now_fs = static_cast<Int128>(to_ns(now)) * kFemtosPerNano;
  if (a == anchor_index_ && anchor_fs_ > now_fs)
    anchor_fs_ = now_fs + (anchor_fs_ - now_fs) * new_period / period_fs_;
  period_fs_ = new_period;
  adjust_ppm_ = ppm;
  return ppm;
}

void RetraceClock::step_phase(Duration d, TimePoint now) {
  reanchor(index_at_or_after(now));
  anchor_fs_ += static_cast<Int128>(to_ns(d)) * kFemtosPerNano;
}

}  // namespace wallsync::sync
