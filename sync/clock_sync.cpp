#include "sync/clock_sync.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace wallsync::sync {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::int64_t to_int_ns(long double v) {
  constexpr long double kMax =
      static_cast<long double>(std::numeric_limits<std::int64_t>::max() / 2);
  if (!(v < kMax)) return std::numeric_limits<std::int64_t>::max() / 2;
  if (!(v > -kMax)) return -std::numeric_limits<std::int64_t>::max() / 2;
  return std::llround(v);
}

}  // namespace

ClockSync::ClockSync(ClockSyncParams params) : params_(params) {
  params_.window = std::max<std::size_t>(params_.window, 2);
  params_.min_samples = std::max<std::size_t>(params_.min_samples, 1);
}

void ClockSync::reset() {
  samples_.clear();
  base_offset_ns_ = 0;
  ref_local_ = TimePoint{};
  ref_offset_ns_ = ref_bound_ns_ = rate_ = rate_uncertainty_ = 0.0;
  slope_lo_ = slope_hi_ = 0.0;
  since_full_ = 0;
  consecutive_spikes_ = 0;
}

bool ClockSync::is_spike(Duration delay) const {
  if (samples_.size() < 4) return false;
  std::vector<std::int64_t> delays;
  delays.reserve(samples_.size());
  for (const Kept& k : samples_) delays.push_back(to_ns(k.delay));
  const auto mid = delays.begin() + static_cast<std::ptrdiff_t>(delays.size() / 2);
  std::nth_element(delays.begin(), mid, delays.end());
  const double median = static_cast<double>(*mid);
  const std::int64_t minimum = *std::min_element(delays.begin(), delays.end());
  const double d = static_cast<double>(to_ns(delay));
  return d > params_.spike_factor * median && to_ns(delay) > minimum + to_ns(params_.spike_floor);
}

SampleVerdict ClockSync::add_sample(const TimeSample& s) {
  const Duration exchange = s.t4_local - s.t1_local;
  const Duration delay = s.delay();
  if (exchange < Duration(0) || s.t3_master < s.t2_master || delay < Duration(0))
    return SampleVerdict::kInvalid;
  if (is_spike(delay) && consecutive_spikes_ < params_.max_consecutive_spikes) {
    ++consecutive_spikes_;
    ++spikes_rejected_;
    return SampleVerdict::kSpike;
  }
  consecutive_spikes_ = 0;

  const std::int64_t theta = to_ns(s.offset());
  if (samples_.empty()) base_offset_ns_ = theta;
  // θ ± δ/2 holds for the offset at some instant of the exchange; the offset
  // moves by at most max_drift·exchange over it, and the integer halvings
  // lose up to a nanosecond each.
  const auto drift_allow = static_cast<std::int64_t>(
      std::ceil(params_.max_drift_ppm * 1e-6 * static_cast<double>(to_ns(exchange))));
  const std::int64_t half = (to_ns(delay) + 1) / 2 + drift_allow + 2;
  Kept k;
  k.mid_local = s.t1_local + exchange / 2;
  k.lo_ns = theta - base_offset_ns_ - half;
  k.hi_ns = theta - base_offset_ns_ + half;
  k.delay = delay;
  samples_.push_back(k);
  while (samples_.size() > params_.window) samples_.pop_front();

  // Cheap path: only the new sample's pairs. Constraints of samples that
  // left the window stay valid for linear clocks; a full pass every `window`
  // samples drops them so a slowly changing rate is followed.
  if (since_full_ + 1 < params_.window && update_rate_with_last() && estimate_offset()) {
    ++since_full_;
    return SampleVerdict::kAccepted;
  }
  if (recompute()) return SampleVerdict::kAccepted;
  ++steps_detected_;
  keep_only_last();
  recompute();
  return SampleVerdict::kStepDetected;
}

void ClockSync::keep_only_last() {
  Kept last = samples_.back();
  const std::int64_t theta = (last.lo_ns + last.hi_ns) / 2 + base_offset_ns_;
  last.lo_ns += base_offset_ns_ - theta;
  last.hi_ns += base_offset_ns_ - theta;
  base_offset_ns_ = theta;
  samples_.clear();
  samples_.push_back(last);
}

bool ClockSync::pair_bounds(const Kept& a, const Kept& b, double& lo, double& hi) {
  const auto dt = static_cast<double>(to_ns(b.mid_local - a.mid_local));
  if (dt == 0.0) return !(b.lo_ns > a.hi_ns || a.lo_ns > b.hi_ns);
  if (dt < 0.0) return pair_bounds(b, a, lo, hi);
  lo = std::max(lo, static_cast<double>(b.lo_ns - a.hi_ns) / dt);
  hi = std::min(hi, static_cast<double>(b.hi_ns - a.lo_ns) / dt);
  return true;
}

bool ClockSync::recompute() {
  since_full_ = 0;
  const double max_rate = params_.max_drift_ppm * 1e-6;
  slope_lo_ = -max_rate;
  slope_hi_ = max_rate;
  const std::size_t n = samples_.size();
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      if (!pair_bounds(samples_[i], samples_[j], slope_lo_, slope_hi_)) return false;
  return slope_lo_ <= slope_hi_ && estimate_offset();
}

bool ClockSync::update_rate_with_last() {
  if (samples_.size() < 2) return false;
  double lo = slope_lo_;
  double hi = slope_hi_;
  const Kept& last = samples_.back();
  for (std::size_t i = 0; i + 1 < samples_.size(); ++i)
    if (!pair_bounds(samples_[i], last, lo, hi)) return false;
  if (lo > hi) return false;
  slope_lo_ = lo;
  slope_hi_ = hi;
  return true;
}

bool ClockSync::estimate_offset() {
  const double rate = 0.5 * (slope_lo_ + slope_hi_);
  const double uncertainty = 0.5 * (slope_hi_ - slope_lo_);
  const TimePoint ref = samples_.back().mid_local;
  double lo = -kInf;
  double hi = kInf;
  for (const Kept& k : samples_) {
    const auto d = static_cast<double>(to_ns(ref - k.mid_local));
    const double spread = uncertainty * std::fabs(d);
    lo = std::max(lo, static_cast<double>(k.lo_ns) + rate * d - spread);
    hi = std::min(hi, static_cast<double>(k.hi_ns) + rate * d + spread);
  }
  // Float rounding can leave a sliver of negative width; a real gap is a step.
  if (lo > hi + 1.0) return false;
  if (lo > hi) std::swap(lo, hi);
  rate_ = rate;
  rate_uncertainty_ = uncertainty;
  ref_local_ = ref;
  ref_offset_ns_ = 0.5 * (lo + hi);
  ref_bound_ns_ = 0.5 * (hi - lo) + 1.0;
  return true;
}

bool ClockSync::synchronized() const {
  return samples_.size() >= params_.min_samples && error_bound() <= params_.sync_threshold;
}

TimePoint ClockSync::to_master(TimePoint local) const {
  if (samples_.empty()) return local;
  const long double dt = static_cast<long double>(to_ns(local - ref_local_));
  const long double off = static_cast<long double>(base_offset_ns_) + ref_offset_ns_ +
                          static_cast<long double>(rate_) * dt;
  return local + Duration(to_int_ns(off));
}

TimePoint ClockSync::to_local(TimePoint master) const {
  if (samples_.empty()) return master;
  // m = l + θ(l) with θ linear in l: solve for l around the reference.
  const long double off_ref = static_cast<long double>(base_offset_ns_) + ref_offset_ns_;
  const long double x = static_cast<long double>(to_ns(master - ref_local_)) - off_ref;
  return ref_local_ + Duration(to_int_ns(x / (1.0L + static_cast<long double>(rate_))));
}

Duration ClockSync::error_bound() const {
  if (samples_.empty()) return Duration::max();
  return Duration(to_int_ns(std::ceil(static_cast<long double>(ref_bound_ns_))));
}

Duration ClockSync::error_bound(TimePoint local) const {
  if (samples_.empty()) return Duration::max();
  const auto d = static_cast<long double>(to_ns(local - ref_local_));
  const long double b = static_cast<long double>(ref_bound_ns_) +
                        static_cast<long double>(rate_uncertainty_) * std::fabs(d);
  return Duration(to_int_ns(std::ceil(b)));
}

Duration ClockSync::offset() const {
  if (samples_.empty()) return Duration(0);
  return Duration(base_offset_ns_ + std::llround(ref_offset_ns_));
}

double ClockSync::drift_ppm() const {
  return rate_ * 1e6;
}
double ClockSync::drift_uncertainty_ppm() const {
  return rate_uncertainty_ * 1e6;
}

}  // namespace wallsync::sync
