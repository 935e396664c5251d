#include "sync/percentiles.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace wallsync::sync {
namespace {

const double kGamma = (1.0 + StreamingStats::kRelativeError) / (1.0 - StreamingStats::kRelativeError);
const double kLogGamma = std::log(kGamma);

std::int32_t bucket_index(double magnitude) {
  return static_cast<std::int32_t>(std::ceil(std::log(magnitude) / kLogGamma));
}

// The value with the least worst-case relative error over (γ^(i-1), γ^i].
double bucket_value(std::int32_t index) {
  return 2.0 * std::exp(static_cast<double>(index) * kLogGamma) / (kGamma + 1.0);
}

// 1-based nearest rank of the p-quantile among n values.
std::uint64_t nearest_rank(double p, std::uint64_t n) {
  const double pn = p * static_cast<double>(n);
  const double r = std::ceil(pn - pn * 1e-12);
  if (r < 1.0) return 1;
  return std::min<std::uint64_t>(static_cast<std::uint64_t>(r), n);
}

}  // namespace

void StreamingStats::Store::add(std::int32_t index, std::uint64_t n, double lo_magnitude,
                                double hi_magnitude) {
  if (counts.empty()) {
    first = index;
    counts.assign(1, 0);
    lo.assign(1, 0.0);
    hi.assign(1, 0.0);
  } else if (index < first) {
    const auto grow = static_cast<std::size_t>(first - index);
    counts.insert(counts.begin(), grow, 0);
    lo.insert(lo.begin(), grow, 0.0);
    hi.insert(hi.begin(), grow, 0.0);
    first = index;
  } else if (static_cast<std::size_t>(index - first) >= counts.size()) {
    const auto size = static_cast<std::size_t>(index - first) + 1;
    counts.resize(size, 0);
    lo.resize(size, 0.0);
    hi.resize(size, 0.0);
  }
  const auto k = static_cast<std::size_t>(index - first);
  if (counts[k] == 0) {
    lo[k] = lo_magnitude;
    hi[k] = hi_magnitude;
  } else {
    lo[k] = std::min(lo[k], lo_magnitude);
    hi[k] = std::max(hi[k], hi_magnitude);
  }
  counts[k] += n;
  total += n;
}

double StreamingStats::Store::value(std::size_t k) const {
  // The value at any rank in the bucket lies in [lo, hi]: clamping keeps the bound.
  return std::clamp(bucket_value(first + static_cast<std::int32_t>(k)), lo[k], hi[k]);
}

void StreamingStats::add(double x) {
  if (!std::isfinite(x)) {
    ++skipped_;
    return;
  }
  if (count_ == 0) {
    min_ = max_ = x;
  } else {
    min_ = std::min(min_, x);
    max_ = std::max(max_, x);
  }
  ++count_;
  sum_ += x;
  if (histogram_) {
    add_to_histogram(x, 1);
    return;
  }
  exact_.push_back(x);
  if (exact_.size() > kExactCapacity) to_histogram();
}

void StreamingStats::add_to_histogram(double x, std::uint64_t n) {
  const double magnitude = std::fabs(x);
  if (magnitude < kZeroThreshold) {
    zeros_ += n;
  } else if (x > 0) {
    positive_.add(bucket_index(magnitude), n, magnitude, magnitude);
  } else {
    negative_.add(bucket_index(magnitude), n, magnitude, magnitude);
  }
}

void StreamingStats::to_histogram() {
  histogram_ = true;
  for (double x : exact_) add_to_histogram(x, 1);
  exact_.clear();
  exact_.shrink_to_fit();
}

void StreamingStats::merge(const StreamingStats& other) {
  if (&other == this) {  // the code below reads `other` while growing `this`
    const StreamingStats copy = other;
    merge(copy);
    return;
  }
  if (other.count_ == 0) {
    skipped_ += other.skipped_;
    return;
  }
  if (count_ == 0) {
    min_ = other.min_;
    max_ = other.max_;
  } else {
    min_ = std::min(min_, other.min_);
    max_ = std::max(max_, other.max_);
  }
  count_ += other.count_;
  skipped_ += other.skipped_;
  sum_ += other.sum_;
  if (!histogram_ && !other.histogram_ && exact_.size() + other.exact_.size() <= kExactCapacity) {
    exact_.insert(exact_.end(), other.exact_.begin(), other.exact_.end());
    return;
  }
  if (!histogram_) to_histogram();
  if (!other.histogram_) {
    for (double x : other.exact_) add_to_histogram(x, 1);
    return;
  }
  zeros_ += other.zeros_;
  for (const Store* from : {&other.positive_, &other.negative_}) {
    Store& to = from == &other.positive_ ? positive_ : negative_;
    for (std::size_t i = 0; i < from->counts.size(); ++i)
      if (from->counts[i] != 0)
        to.add(from->first + static_cast<std::int32_t>(i), from->counts[i], from->lo[i], from->hi[i]);
  }
}

double StreamingStats::histogram_value_at_rank(std::uint64_t rank) const {
  // Ascending order: negatives from the largest magnitude down, zeros, positives up.
  std::uint64_t seen = 0;
  for (std::size_t k = negative_.counts.size(); k-- > 0;) {
    seen += negative_.counts[k];
    if (seen >= rank) return -negative_.value(k);
  }
  seen += zeros_;
  if (seen >= rank) return 0.0;
  for (std::size_t k = 0; k < positive_.counts.size(); ++k) {
    seen += positive_.counts[k];
    if (seen >= rank) return positive_.value(k);
  }
  return max_;  // unreachable while the counts add up to count_
}

double StreamingStats::percentile(double p) const {
  if (!(p > 0.0 && p <= 1.0)) {
    std::fprintf(stderr, "wallsync: bug: StreamingStats::percentile(%g) outside (0, 1]\n", p);
    std::abort();
  }
  if (count_ == 0) return 0.0;
  const std::uint64_t rank = nearest_rank(p, count_);
  if (rank == count_) return max_;
  if (rank == 1) return min_;
  if (!histogram_) {
    std::vector<double> sorted = exact_;
    auto nth = sorted.begin() + static_cast<std::ptrdiff_t>(rank - 1);
    std::nth_element(sorted.begin(), nth, sorted.end());
    return *nth;
  }
  // The true value lies in [min, max]; clamping can only bring the estimate closer.
  return std::clamp(histogram_value_at_rank(rank), min_, max_);
}

StatsSummary StreamingStats::summary() const {
  StatsSummary s;
  if (count_ == 0) return s;
  s.p50 = percentile(0.50);
  s.p95 = percentile(0.95);
  s.p99 = percentile(0.99);
  s.max = max_;
  s.min = min_;
  s.mean = sum_ / static_cast<double>(count_);
  s.count = count_;
  return s;
}

}  // namespace wallsync::sync
