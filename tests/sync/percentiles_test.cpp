#include "sync/percentiles.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace wallsync::sync {
namespace {

// The nearest-rank percentile of the sorted values, computed independently.
double exact_percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const auto n = static_cast<double>(v.size());
  auto rank = static_cast<std::size_t>(std::llround(std::ceil(p * n - 1e-9)));
  rank = std::clamp<std::size_t>(rank, 1, v.size());
  return v[rank - 1];
}

void expect_within_bound(const StreamingStats& s, const std::vector<double>& values) {
  for (double p : {0.001, 0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 0.95, 0.99, 0.999, 1.0}) {
    const double want = exact_percentile(values, p);
    const double got = s.percentile(p);
    const double tolerance = StreamingStats::kRelativeError * std::fabs(want) * (1 + 1e-9) +
                             StreamingStats::kZeroThreshold;
    EXPECT_NEAR(got, want, tolerance) << "p=" << p;
  }
}

TEST(StreamingStatsTest, EmptyStatsSummarizeToZeros) {
  StreamingStats s;
  EXPECT_EQ(s.summary(), StatsSummary{});
  EXPECT_EQ(s.percentile(0.5), 0.0);
}

TEST(StreamingStatsTest, SmallCountsAreExactNearestRank) {
  StreamingStats s;
  for (int i = 100; i >= 1; --i) s.add(i);
  ASSERT_TRUE(s.exact());
  const auto sum = s.summary();
  EXPECT_EQ(sum.p50, 50.0);
  EXPECT_EQ(sum.p95, 95.0);
  EXPECT_EQ(sum.p99, 99.0);
  EXPECT_EQ(sum.max, 100.0);
  EXPECT_EQ(sum.min, 1.0);
  EXPECT_DOUBLE_EQ(sum.mean, 50.5);
  EXPECT_EQ(sum.count, 100u);
}

TEST(StreamingStatsTest, TwoValuesGiveTheLowerAsMedian) {
  StreamingStats s;
  s.add(3.0);
  s.add(1.0);
  EXPECT_EQ(s.percentile(0.5), 1.0);
  EXPECT_EQ(s.percentile(0.51), 3.0);
}

TEST(StreamingStatsTest, UniformDataStaysWithinTheStatedRelativeError) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> dist(0.0, 50.0);
  StreamingStats s;
  std::vector<double> values;
  for (int i = 0; i < 200'000; ++i) {
    values.push_back(dist(rng));
    s.add(values.back());
  }
  EXPECT_FALSE(s.exact());
  expect_within_bound(s, values);
  EXPECT_EQ(s.summary().max, *std::max_element(values.begin(), values.end()));
}

TEST(StreamingStatsTest, HeavyTailedDataStaysWithinTheStatedRelativeError) {
  std::mt19937_64 rng(11);
  std::lognormal_distribution<double> dist(0.0, 2.5);
  StreamingStats s;
  std::vector<double> values;
  for (int i = 0; i < 100'000; ++i) {
    values.push_back(dist(rng));
    s.add(values.back());
  }
  expect_within_bound(s, values);
}

TEST(StreamingStatsTest, SignedDataWithZerosStaysWithinTheStatedRelativeError) {
  // Like a wake error or a phase error: both signs, and exact zeros.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> dist(5.0, 100.0);
  StreamingStats s;
  std::vector<double> values;
  for (int i = 0; i < 100'000; ++i) {
    values.push_back(i % 10 == 0 ? 0.0 : dist(rng));
    s.add(values.back());
  }
  expect_within_bound(s, values);
  double sum = 0;
  for (double v : values) sum += v;
  EXPECT_NEAR(s.summary().mean, sum / static_cast<double>(values.size()), 1e-9);
}

TEST(StreamingStatsTest, ExtremeMagnitudesNeitherOverflowNorLoseTheBound) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> exponent(-12.0, 300.0);
  StreamingStats s;
  std::vector<double> values;
  for (int i = 0; i < 20'000; ++i) {
    values.push_back(std::pow(10.0, exponent(rng)));
    s.add(values.back());
  }
  expect_within_bound(s, values);
  EXPECT_TRUE(std::isfinite(s.summary().mean));
}

TEST(StreamingStatsTest, MemoryStaysBoundedForLongRuns) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> dist(0.1, 100.0);
  StreamingStats s;
  for (int i = 0; i < 1'000'000; ++i) s.add(dist(rng));
  // 0.1..100 spans log(1000)/log(1.01005) ≈ 691 buckets, 3 words each.
  EXPECT_LT(s.footprint(), 2400u);
  EXPECT_EQ(s.count(), 1'000'000u);
}

TEST(StreamingStatsTest, ASteadyMetricPastTheExactBufferReadsAsItself) {
  // A 60 Hz frame interval with a few slips either way: the bucket's centre
  // would read 16.69 ms.
  StreamingStats s;
  for (int i = 0; i < 10'000; ++i) s.add(i % 100 == 0 ? 33.3 : i % 100 == 1 ? 8.0 : i % 2 == 0 ? 16.6666 : 16.6668);
  ASSERT_FALSE(s.exact());
  for (const double p : {0.5, 0.95}) {
    EXPECT_GE(s.percentile(p), 16.6666) << p;
    EXPECT_LE(s.percentile(p), 16.6668) << p;
  }
  StreamingStats negative;
  for (int i = 0; i < 10'000; ++i) negative.add(i % 100 == 0 ? -100.0 : -3.25);
  EXPECT_EQ(negative.percentile(0.5), -3.25);
}

TEST(StreamingStatsTest, MergingPartsAnswersLikeOneStream) {
  std::mt19937_64 rng(9);
  std::gamma_distribution<double> dist(2.0, 4.0);
  StreamingStats whole, a, b, c;
  for (int i = 0; i < 30'000; ++i) {
    const double v = dist(rng);
    whole.add(v);
    (i % 3 == 0 ? a : i % 3 == 1 ? b : c).add(v);
  }
  a.merge(b);
  a.merge(c);
  const auto m = a.summary();
  const auto w = whole.summary();
  EXPECT_EQ(m.p50, w.p50);
  EXPECT_EQ(m.p95, w.p95);
  EXPECT_EQ(m.p99, w.p99);
  EXPECT_EQ(m.max, w.max);
  EXPECT_EQ(m.min, w.min);
  EXPECT_EQ(m.count, w.count);
  EXPECT_NEAR(m.mean, w.mean, 1e-9 * w.mean);
}

TEST(StreamingStatsTest, MergingSmallExactPartsStaysExact) {
  StreamingStats a, b, empty;
  for (int i = 1; i <= 10; ++i) a.add(i);
  for (int i = 11; i <= 20; ++i) b.add(i);
  a.merge(b);
  a.merge(empty);
  EXPECT_TRUE(a.exact());
  EXPECT_EQ(a.percentile(0.5), 10.0);
  EXPECT_EQ(a.summary().count, 20u);
  empty.merge(a);
  EXPECT_EQ(empty.summary(), a.summary());
}

TEST(StreamingStatsTest, MergingWithItselfDoublesEveryCount) {
  StreamingStats s;
  for (int i = 1; i <= 400; ++i) s.add(i);
  s.merge(s);
  EXPECT_EQ(s.count(), 800u);
  EXPECT_FALSE(s.exact());
  EXPECT_NEAR(s.percentile(0.5), 200.0, 200.0 * StreamingStats::kRelativeError);
  EXPECT_EQ(s.summary().max, 400.0);
}

TEST(StreamingStatsTest, MergingExactIntoHistogramKeepsTheBound) {
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> dist(1.0, 2.0);
  StreamingStats big, small;
  std::vector<double> values;
  for (int i = 0; i < 5'000; ++i) {
    values.push_back(dist(rng));
    big.add(values.back());
  }
  for (int i = 0; i < 100; ++i) {
    values.push_back(1000.0 + i);
    small.add(values.back());
  }
  big.merge(small);
  expect_within_bound(big, values);
}

TEST(StreamingStatsTest, NonFiniteValuesAreSkippedAndCounted) {
  StreamingStats s;
  s.add(1.0);
  s.add(std::numeric_limits<double>::quiet_NaN());
  s.add(std::numeric_limits<double>::infinity());
  s.add(3.0);
  EXPECT_EQ(s.count(), 2u);
  EXPECT_EQ(s.skipped(), 2u);
  EXPECT_EQ(s.summary().mean, 2.0);
}

TEST(StreamingStatsTest, SameInputGivesIdenticalSummaries) {
  auto run = [] {
    std::mt19937_64 rng(21);
    std::exponential_distribution<double> dist(0.3);
    StreamingStats s;
    for (int i = 0; i < 50'000; ++i) s.add(dist(rng));
    return s.summary();
  };
  EXPECT_EQ(run(), run());
}

TEST(StreamingStatsDeathTest, PercentileOutsideZeroToOneIsABug) {
  StreamingStats s;
  s.add(1.0);
  EXPECT_DEATH((void)s.percentile(0.0), "outside");
  EXPECT_DEATH((void)s.percentile(1.5), "outside");
}

}  // namespace
}  // namespace wallsync::sync
