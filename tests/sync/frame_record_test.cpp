#include "sync/frame_record.h"

#include <gtest/gtest.h>

#include <limits>

namespace wallsync::sync {
namespace {

NodeFrameRecord presented(std::uint32_t node, std::int64_t retrace, std::int64_t t_true_ns,
                          std::int64_t t_swap_true_ns = 0) {
  NodeFrameRecord r;
  r.node = config::NodeId{node};
  r.frame = FrameNumber{10};
  r.retrace = retrace;
  r.t_present_true_ns = t_true_ns;
  r.t_swap_received_true_ns = t_swap_true_ns;
  return r;
}

TEST(ComputeClusterRecordTest, SkewIsTheSpreadOfTruePresentTimes) {
  const std::vector<NodeFrameRecord> records = {presented(0, 5, 1'000'250), presented(1, 5, 1'000'000),
                                                presented(2, 5, 1'003'500)};
  const auto c = compute_cluster_record(FrameNumber{10}, records, BarrierFacts{});
  EXPECT_EQ(c.frame, FrameNumber{10});
  EXPECT_DOUBLE_EQ(c.swap_skew_us, 3.5);
  EXPECT_FALSE(c.split);
  EXPECT_EQ(c.nodes_presented, 3u);
}

TEST(ComputeClusterRecordTest, DifferentRetracesMakeASplitSwap) {
  const std::vector<NodeFrameRecord> records = {presented(0, 5, 100), presented(1, 6, 16'667'000)};
  const auto c = compute_cluster_record(FrameNumber{10}, records, BarrierFacts{});
  EXPECT_TRUE(c.split);
  EXPECT_NEAR(c.swap_skew_us, 16'666.9, 1e-9);
}

TEST(ComputeClusterRecordTest, BarrierLatencyRunsFromLastReadyToLastSwapReceived) {
  const std::vector<NodeFrameRecord> records = {presented(0, 5, 0, 2'000'400), presented(1, 5, 0, 2'000'900),
                                                presented(2, 5, 0, 2'000'100)};
  BarrierFacts facts;
  facts.last_ready_true_ns = 2'000'000;
  facts.nodes_in_barrier = 3;
  const auto c = compute_cluster_record(FrameNumber{10}, records, facts);
  ASSERT_TRUE(c.barrier_latency_us.has_value());
  EXPECT_DOUBLE_EQ(*c.barrier_latency_us, 0.9);
  EXPECT_EQ(c.nodes_in_barrier, 3u);
}

TEST(ComputeClusterRecordTest, WithoutABarrierThereIsNoBarrierLatency) {
  const std::vector<NodeFrameRecord> records = {presented(0, 5, 0, 7)};
  const auto c = compute_cluster_record(FrameNumber{10}, records, BarrierFacts{});
  EXPECT_FALSE(c.barrier_latency_us.has_value());
}

TEST(ComputeClusterRecordTest, OneNodeOrNoneHasNoSkewAndNoSplit) {
  const std::vector<NodeFrameRecord> one = {presented(0, 9, 123'456)};
  const auto c1 = compute_cluster_record(FrameNumber{10}, one, BarrierFacts{});
  EXPECT_EQ(c1.swap_skew_us, 0.0);
  EXPECT_FALSE(c1.split);
  BarrierFacts facts;
  facts.last_ready_true_ns = 5;
  const auto c0 = compute_cluster_record(FrameNumber{10}, {}, facts);
  EXPECT_EQ(c0.swap_skew_us, 0.0);
  EXPECT_FALSE(c0.barrier_latency_us.has_value());
  EXPECT_EQ(c0.nodes_presented, 0u);
}

TEST(ComputeClusterRecordTest, LateNodesAreCarriedInIdOrder) {
  BarrierFacts facts;
  facts.late_nodes = {config::NodeId{4}, config::NodeId{1}};
  const auto c = compute_cluster_record(FrameNumber{10}, {}, facts);
  ASSERT_EQ(c.late_nodes.size(), 2u);
  EXPECT_EQ(c.late_nodes[0], config::NodeId{1});
  EXPECT_EQ(c.late_nodes[1], config::NodeId{4});
}

TEST(ComputeClusterRecordTest, HugeTimestampsDoNotOverflowTheSkew) {
  // 30 days of nanoseconds and more: the difference is taken in int64 first.
  const std::int64_t t = 30LL * 86'400 * 1'000'000'000;
  const std::vector<NodeFrameRecord> records = {presented(0, 1, t), presented(1, 1, t + 1)};
  EXPECT_DOUBLE_EQ(compute_cluster_record(FrameNumber{1}, records, BarrierFacts{}).swap_skew_us, 0.001);
}

TEST(ComputeClusterRecordTest, TimesAtTheEndsOfInt64DoNotOverflow) {
  // A node's records are only checked for form, so the times may be anything.
  constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
  constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
  std::vector<NodeFrameRecord> records = {presented(0, 1, kMin), presented(1, 1, kMax)};
  records[0].t_swap_received_true_ns = kMin;
  records[1].t_swap_received_true_ns = kMin;
  BarrierFacts facts;
  facts.last_ready_true_ns = kMax;
  const auto c = compute_cluster_record(FrameNumber{1}, records, facts);
  EXPECT_DOUBLE_EQ(c.swap_skew_us, 18446744073709551.615);
  ASSERT_TRUE(c.barrier_latency_us.has_value());
  EXPECT_DOUBLE_EQ(*c.barrier_latency_us, -18446744073709551.615);
}

}  // namespace
}  // namespace wallsync::sync
