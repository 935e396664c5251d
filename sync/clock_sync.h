// Node-side estimate of master time from NTP four-timestamp exchanges.
//
// A sample is t1 (local send of TimeRequest), t2 (master receive), t3 (master
// send of TimeResponse), t4 (local receive). Offset θ = ((t2−t1)+(t3−t4))/2
// (master − local) and delay δ = (t4−t1)−(t3−t2). Whatever the asymmetry of
// the path, the true offset during the exchange lies in θ ± δ/2; that is the
// basis of the error bound.
//
// Estimator, over a window of recent accepted samples:
//  - popcorn-spike rejection: a sample whose delay exceeds spike_factor × the
//    window's median delay (and spike_floor above the minimum) is dropped,
//    unless max_consecutive_spikes have been dropped in a row (the path
//    itself changed);
//  - drift: the interval of relative rates consistent with every pair of
//    samples' offset intervals (exact for linear clocks); its midpoint is the
//    drift estimate, its half-width the rate uncertainty. Each new sample
//    narrows it with its own pairs (O(window)); a full pass over all pairs
//    every `window` samples forgets samples that left the window;
//  - offset: the intersection of all samples' intervals carried to the latest
//    sample with that rate (a min-delay filter that also uses the others);
//    its midpoint is the estimate and its half-width the error bound at the
//    reference time; the bound grows with the rate uncertainty away from it;
//  - a sample inconsistent with the window (no common rate or offset: a clock
//    step or a changed rate) resets the window to that sample (kStepDetected).
// Thread safety: none; one owner. Before the first sample to_master/to_local
// are the identity and error_bound() is Duration::max().
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>

#include "sync/time.h"

namespace wallsync::sync {

struct TimeSample {
  TimePoint t1_local;
  TimePoint t2_master;
  TimePoint t3_master;
  TimePoint t4_local;

  Duration offset() const { return ((t2_master - t1_local) + (t3_master - t4_local)) / 2; }
  Duration delay() const { return (t4_local - t1_local) - (t3_master - t2_master); }
};

struct ClockSyncParams {
  std::size_t window = 64;                                // samples kept (64 × 250 ms = 16 s)
  double spike_factor = 3.0;                              // × median delay
  Duration spike_floor = std::chrono::microseconds(200);  // never a spike below min + this
  int max_consecutive_spikes = 4;
  double max_drift_ppm = 2000.0;                           // prior bound on |relative rate|
  std::size_t min_samples = 4;                             // before synchronized()
  Duration sync_threshold = std::chrono::milliseconds(5);  // bound needed for synchronized()
};

enum class SampleVerdict { kAccepted, kSpike, kInvalid, kStepDetected };

class ClockSync {
 public:
  explicit ClockSync(ClockSyncParams params = {});

  // kInvalid: t4 < t1, t3 < t2 or negative delay (sample ignored).
  SampleVerdict add_sample(const TimeSample& s);
  void reset();

  // At least min_samples since the last reset and error_bound() <= threshold.
  bool synchronized() const;
  TimePoint to_master(TimePoint local) const;
  TimePoint to_local(TimePoint master) const;  // inverse of to_master
  // Bound on |to_master(local) − true master time| at the latest sample, and
  // at a given local time (grows with the rate uncertainty).
  Duration error_bound() const;
  Duration error_bound(TimePoint local) const;

  Duration offset() const;   // estimate of master − local at the reference time
  double drift_ppm() const;  // estimated rate of master relative to local, ppm
  double drift_uncertainty_ppm() const;
  TimePoint reference_local() const { return ref_local_; }
  std::size_t sample_count() const { return samples_.size(); }
  std::int64_t spikes_rejected() const { return spikes_rejected_; }
  std::int64_t steps_detected() const { return steps_detected_; }

 private:
  struct Kept {
    TimePoint mid_local;  // (t1 + t4) / 2
    std::int64_t lo_ns;   // offset interval relative to base_offset_ns_
    std::int64_t hi_ns;
    Duration delay;
  };
  bool is_spike(Duration delay) const;
  // Each returns false when the samples are inconsistent (a step).
  static bool pair_bounds(const Kept& a, const Kept& b, double& lo, double& hi);
  bool recompute();              // rate from every pair, then the offset
  bool update_rate_with_last();  // rate narrowed by the newest sample's pairs
  bool estimate_offset();        // offset interval at the newest sample
  void keep_only_last();

  ClockSyncParams params_;
  std::deque<Kept> samples_;
  std::int64_t base_offset_ns_ = 0;  // keeps the doubles below small
  TimePoint ref_local_{};
  double ref_offset_ns_ = 0.0;  // relative to base_offset_ns_
  double ref_bound_ns_ = 0.0;
  double rate_ = 0.0;  // d(offset)/d(local), dimensionless
  double rate_uncertainty_ = 0.0;
  double slope_lo_ = 0.0;  // rate interval consistent with the samples
  double slope_hi_ = 0.0;
  std::size_t since_full_ = 0;  // samples added since the last full pass
  int consecutive_spikes_ = 0;
  std::int64_t spikes_rejected_ = 0;
  std::int64_t steps_detected_ = 0;
};

}  // namespace wallsync::sync
