#include "sync/swap_barrier.h"

#include <gtest/gtest.h>

namespace wallsync::sync {
namespace {

using config::LatePolicy;
using config::NodeId;
using std::chrono::milliseconds;

constexpr NodeId kA{0}, kB{1}, kC{2};

TimePoint at_ms(std::int64_t ms) { return from_ns(ms * 1'000'000); }

SwapBarrier three(LatePolicy policy) {
  SwapBarrier b(policy, milliseconds(100));
  b.admit(kA);
  b.admit(kB);
  b.admit(kC);
  return b;
}

TEST(SwapBarrierTest, ReleasesOnlyWhenEveryNodeIsReady) {
  auto b = three(LatePolicy::kDrop);
  b.open(FrameNumber{7}, at_ms(0));
  EXPECT_EQ(b.arrive(kA, FrameNumber{7}, at_ms(1)).kind, BarrierStep::Kind::kPending);
  EXPECT_EQ(b.arrive(kC, FrameNumber{7}, at_ms(2)).kind, BarrierStep::Kind::kPending);
  const auto step = b.arrive(kB, FrameNumber{7}, at_ms(3));
  ASSERT_EQ(step.kind, BarrierStep::Kind::kReleased);
  EXPECT_EQ(step.frame, FrameNumber{7});
  EXPECT_EQ(step.arrived, (std::vector<NodeId>{kA, kB, kC}));
  EXPECT_TRUE(step.late.empty());
  EXPECT_EQ(step.last_arrival, at_ms(3));
  EXPECT_TRUE(step.by_ready);
  EXPECT_EQ(step.nodes_in_barrier, 3u);
  EXPECT_FALSE(b.is_open());
}

TEST(SwapBarrierTest, IgnoresDuplicateStaleAndForeignReadies) {
  auto b = three(LatePolicy::kDrop);
  b.open(FrameNumber{2}, at_ms(0));
  b.arrive(kA, FrameNumber{2}, at_ms(1));
  EXPECT_EQ(b.arrive(kA, FrameNumber{2}, at_ms(2)).kind, BarrierStep::Kind::kPending);
  EXPECT_EQ(b.arrive(kB, FrameNumber{1}, at_ms(2)).kind, BarrierStep::Kind::kPending);
  EXPECT_EQ(b.arrive(NodeId{9}, FrameNumber{2}, at_ms(2)).kind, BarrierStep::Kind::kPending);
  EXPECT_EQ(b.arrived_count(), 1u);
}

TEST(SwapBarrierTest, DropPolicyReleasesWithoutTheLateNodeAndRemovesIt) {
  auto b = three(LatePolicy::kDrop);
  b.open(FrameNumber{0}, at_ms(0));
  b.arrive(kA, FrameNumber{0}, at_ms(5));
  b.arrive(kB, FrameNumber{0}, at_ms(6));
  EXPECT_EQ(b.poll(at_ms(99)).kind, BarrierStep::Kind::kPending);
  ASSERT_EQ(b.deadline(), at_ms(100));
  const auto step = b.poll(at_ms(100));
  ASSERT_EQ(step.kind, BarrierStep::Kind::kReleased);
  EXPECT_TRUE(step.timed_out);
  EXPECT_FALSE(step.by_ready);  // the timeout released it: no barrier latency
  EXPECT_EQ(step.arrived, (std::vector<NodeId>{kA, kB}));
  EXPECT_EQ(step.late, (std::vector<NodeId>{kC}));
  EXPECT_FALSE(b.is_member(kC));
  EXPECT_EQ(b.member_count(), 2u);
  // The next frame releases with the two that remain.
  b.open(FrameNumber{1}, at_ms(101));
  b.arrive(kA, FrameNumber{1}, at_ms(102));
  EXPECT_EQ(b.arrive(kB, FrameNumber{1}, at_ms(103)).kind, BarrierStep::Kind::kReleased);
}

TEST(SwapBarrierTest, WaitPolicyReportsLateOnceAndKeepsWaiting) {
  auto b = three(LatePolicy::kWait);
  b.open(FrameNumber{0}, at_ms(0));
  b.arrive(kA, FrameNumber{0}, at_ms(1));
  const auto late = b.poll(at_ms(150));
  ASSERT_EQ(late.kind, BarrierStep::Kind::kLate);
  EXPECT_EQ(late.late, (std::vector<NodeId>{kB, kC}));
  EXPECT_FALSE(b.deadline().has_value());
  EXPECT_EQ(b.poll(at_ms(500)).kind, BarrierStep::Kind::kPending);
  EXPECT_TRUE(b.is_open());
  b.arrive(kB, FrameNumber{0}, at_ms(900));
  const auto step = b.arrive(kC, FrameNumber{0}, at_ms(1000));
  ASSERT_EQ(step.kind, BarrierStep::Kind::kReleased);
  EXPECT_EQ(step.arrived.size(), 3u);
  EXPECT_EQ(step.last_arrival, at_ms(1000));
  EXPECT_TRUE(step.by_ready);  // late, but its Ready released the frame
}

TEST(SwapBarrierTest, StopPolicyEndsWithTheLateNodesNamed) {
  auto b = three(LatePolicy::kStop);
  b.open(FrameNumber{4}, at_ms(0));
  b.arrive(kB, FrameNumber{4}, at_ms(1));
  const auto step = b.poll(at_ms(100));
  ASSERT_EQ(step.kind, BarrierStep::Kind::kStopped);
  EXPECT_EQ(step.frame, FrameNumber{4});
  EXPECT_EQ(step.late, (std::vector<NodeId>{kA, kC}));
  EXPECT_FALSE(b.is_open());
}

TEST(SwapBarrierTest, DisconnectOfTheLastMissingNodeReleasesAtOnce) {
  auto b = three(LatePolicy::kWait);
  b.open(FrameNumber{0}, at_ms(0));
  b.arrive(kA, FrameNumber{0}, at_ms(1));
  b.arrive(kB, FrameNumber{0}, at_ms(2));
  const auto step = b.remove(kC, at_ms(3));
  ASSERT_EQ(step.kind, BarrierStep::Kind::kReleased);
  EXPECT_EQ(step.arrived, (std::vector<NodeId>{kA, kB}));
  EXPECT_FALSE(step.timed_out);
  EXPECT_FALSE(step.by_ready);
}

TEST(SwapBarrierTest, AdmissionTakesEffectAtTheNextFrameBoundary) {
  SwapBarrier b(LatePolicy::kDrop, milliseconds(100));
  b.admit(kA);
  b.open(FrameNumber{0}, at_ms(0));
  b.admit(kB);
  EXPECT_FALSE(b.is_member(kB));
  // kB's Ready is not counted in a frame it did not start in.
  EXPECT_EQ(b.arrive(kB, FrameNumber{0}, at_ms(1)).kind, BarrierStep::Kind::kPending);
  const auto step = b.arrive(kA, FrameNumber{0}, at_ms(2));
  ASSERT_EQ(step.kind, BarrierStep::Kind::kReleased);
  EXPECT_EQ(step.arrived, (std::vector<NodeId>{kA}));
  b.open(FrameNumber{1}, at_ms(3));
  EXPECT_TRUE(b.is_member(kB));
  EXPECT_EQ(b.member_count(), 2u);
}

TEST(BarrierTreeTest, ShapeOfAFanoutFourTree) {
  BarrierTree t(21, 4);  // 1 + 4 + 16
  EXPECT_FALSE(t.parent(0).has_value());
  EXPECT_EQ(t.parent(1), 0u);
  EXPECT_EQ(t.parent(4), 0u);
  EXPECT_EQ(t.parent(5), 1u);
  EXPECT_EQ(t.parent(20), 4u);
  EXPECT_EQ(t.children(0), (std::vector<std::size_t>{1, 2, 3, 4}));
  EXPECT_EQ(t.children(4), (std::vector<std::size_t>{17, 18, 19, 20}));
  EXPECT_TRUE(t.children(5).empty());
  EXPECT_EQ(t.subtree_size(0), 21u);
  EXPECT_EQ(t.subtree_size(1), 5u);
  EXPECT_EQ(t.subtree_size(20), 1u);
  EXPECT_EQ(t.depth(0), 1u);
  EXPECT_EQ(t.depth(20), 3u);
  EXPECT_EQ(t.height(), 3u);
}

TEST(BarrierTreeTest, HeightGrowsLogarithmically) {
  EXPECT_EQ(BarrierTree(4096, 8).height(), 5u);  // 1+8+64+512+4096 > 4096 >= 1+8+64+512
  EXPECT_EQ(BarrierTree(1, 8).height(), 1u);
  EXPECT_EQ(BarrierTree(0, 8).height(), 0u);
}

}  // namespace
}  // namespace wallsync::sync
