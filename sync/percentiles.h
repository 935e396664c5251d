// Streaming percentiles with bounded memory: p50/p95/p99/max/mean of a metric.
//
// Percentiles use the nearest-rank definition: the p-quantile of n values is
// the ceil(p·n)-th smallest (the smallest for p·n <= 1; p·n is taken with a
// relative tolerance of 1e-12 so that 0.95·100 is 95, not 95.000000000000014). Up to kExactCapacity
// values are kept and the answer is exact. Past that, values go into a
// log-bucketed histogram (in the manner of DDSketch): bucket i holds
// |x| in (γ^(i-1), γ^i] with γ = (1+α)/(1−α), α = kRelativeError, one set of
// buckets per sign, and |x| < kZeroThreshold counts as zero. A reported
// percentile q̂ of the exact nearest-rank value q then satisfies
// |q̂ − q| <= α·|q| (or |q| < kZeroThreshold). Each bucket also keeps the
// least and greatest |x| it holds and answers with its value clamped to them:
// q lies between those, so the bound stands, and a steady metric (a 16.667 ms
// frame interval) reads as itself, not as its bucket's centre. min, max, mean and count are
// always exact (mean up to double rounding). The bound holds up to the
// rounding of one log() at bucket edges (relative 1e-12). Memory: the exact
// buffer, then a counter and two bounds per bucket index between the smallest and the
// largest |x| seen per sign: a few hundred for metrics spanning 1e-3..1e3,
// never more than ~2·log_γ(DBL_MAX/kZeroThreshold) ≈ 150 000. Non-finite values are not counted (skipped() says how many).
// merge() is exact-equivalent: merging A and B answers within the same bound
// as one StreamingStats fed A's and B's values. Results depend only on the
// values and the order of add/merge calls: deterministic.
// Thread safety: none; one owner.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace wallsync::sync {

struct StatsSummary {
  double p50 = 0.0;
  double p95 = 0.0;
  double p99 = 0.0;
  double max = 0.0;
  double min = 0.0;
  double mean = 0.0;
  std::uint64_t count = 0;  // all zero when count == 0
  friend bool operator==(const StatsSummary&, const StatsSummary&) = default;
};

class StreamingStats {
 public:
  static constexpr std::size_t kExactCapacity = 512;
  static constexpr double kRelativeError = 0.005;
  static constexpr double kZeroThreshold = 1e-9;

  void add(double x);
  void merge(const StreamingStats& other);

  // Requires: 0 < p <= 1. Returns 0 when empty.
  double percentile(double p) const;
  StatsSummary summary() const;

  std::uint64_t count() const { return count_; }
  std::uint64_t skipped() const { return skipped_; }
  bool exact() const { return !histogram_; }
  // Values, counters and bounds held (the memory bound above, in 8-byte units).
  std::size_t footprint() const {
    return exact_.size() + 3 * (positive_.counts.size() + negative_.counts.size());
  }

 private:
  // Dense counts for bucket indices [first_, first_ + counts_.size()), and
  // the least and greatest magnitude each holds (meaningless where count is 0).
  struct Store {
    std::int32_t first = 0;
    std::vector<std::uint64_t> counts;
    std::vector<double> lo, hi;
    std::uint64_t total = 0;
    void add(std::int32_t index, std::uint64_t n, double lo_magnitude, double hi_magnitude);
    double value(std::size_t k) const;  // the bucket's answer, k from first
  };
  void to_histogram();
  void add_to_histogram(double x, std::uint64_t n);
  double histogram_value_at_rank(std::uint64_t rank) const;  // rank is 1-based

  std::vector<double> exact_;  // only while !histogram_
  bool histogram_ = false;
  Store positive_;
  Store negative_;  // indexed by |x|
  std::uint64_t zeros_ = 0;
  std::uint64_t count_ = 0;
  std::uint64_t skipped_ = 0;
  double sum_ = 0.0;
  double min_ = 0.0;
  double max_ = 0.0;
};

}  // namespace wallsync::sync
