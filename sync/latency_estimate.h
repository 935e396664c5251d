// A node's one-way delay estimate (node → master), for MasterCore's swap
// targets: from three samples on, the second largest of the last kSamples,
// the largest before; clamped. One exchange delayed by a stalled machine
// must not push every target a retrace later until it leaves the window
// (two seconds at the default clock-sync interval).
// Thread safety: none; a plain value.
#pragma once

#include <algorithm>
#include <cstddef>
#include <deque>
#include <functional>
#include <vector>

#include "sync/time.h"

namespace wallsync::sync {

class LatencyEstimate {
 public:
  static constexpr std::size_t kSamples = 8;

  // Adds a sample; returns the estimate, within [lo, hi].
  Duration add(Duration sample, Duration lo, Duration hi) {
    samples_.push_back(sample);
    if (samples_.size() > kSamples) samples_.pop_front();
    std::vector<Duration> v(samples_.begin(), samples_.end());
    std::sort(v.begin(), v.end(), std::greater<>());
    return std::clamp(v.size() >= 3 ? v[1] : v[0], lo, hi);
  }

 private:
  std::deque<Duration> samples_;
};

}  // namespace wallsync::sync
