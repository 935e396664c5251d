// MasterCore: which records count, when cluster rows come out,
// and what the statuses and cluster rows say about nodes that were not there.
#include <gtest/gtest.h>

#include <algorithm>

#include "master_core_test_util.h"
#include "sync/frame_rows.h"
#include "sim_test_util.h"

namespace wallsync::sync {
namespace {

using config::NodeId;
using sim::testing::make_config;
using namespace master_core_testing;

TEST(MasterCoreRecordsTest, OnlyARecordOfAFrameReleasedToTheNodeCountsAndOnlyOnce) {
  auto m = pair_in_frame1(make_config(2, 60.0, 1.0));
  const NodeFrameRecord mine = record(0, 16'666'666);
  const auto out = m.on_message(
      kA, msg::Ready{FrameNumber{1}, {mine, mine, record(1'000'000'000'000'000, 1), record(-3, 1)}},
      at_us(18'000));
  ASSERT_EQ(out.frames.size(), 1u);
  EXPECT_EQ(out.frames[0].frame, FrameNumber{0});
  EXPECT_EQ(std::count_if(out.events.begin(), out.events.end(),
                          [](const Event& e) { return e.kind == "bad_record"; }),
            1);  // said once, not once per record
  EXPECT_TRUE(has_event(out, "bad_record", kA));
  // Each FrameStart gets one Ready: a second one for frame 1 is malformed.
  const auto later = m.on_message(kA, msg::Ready{FrameNumber{1}, {mine}}, at_us(18'100));
  EXPECT_TRUE(later.frames.empty());
  EXPECT_EQ(later.disconnect, std::vector<NodeId>{kA});
}

// A Ready for a frame the node was not given, or again for one it answered,
// left the node waiting for a Swap that never came (and the wall, under
// late_policy wait): the connection closes instead, and the node may rejoin.
TEST(MasterCoreRecordsTest, AReadyOutOfOrderClosesTheConnectionNamingTheFrames) {
  for (const std::int64_t bad : {std::int64_t{6}, std::int64_t{0}, kMaxWireValue}) {
    auto c = make_config(2, 60.0, 1.0);
    c.sync.late_policy = config::LatePolicy::kWait;
    auto m = pair_in_frame1(c);  // Ready 0 from both; frame 1 is open
    const auto out = m.on_message(kB, msg::Ready{FrameNumber{bad}, {}}, at_us(18'000));
    EXPECT_EQ(out.disconnect, std::vector<NodeId>{kB}) << bad;
    const auto quits = sent<msg::Quit>(out);  // told why, not "master gone"
    ASSERT_EQ(quits.size(), 1u) << bad;
    EXPECT_TRUE(quits[0].second.failed);
    EXPECT_EQ(quits[0].second.reason.rfind("malformed input: Ready for frame ", 0), 0u);
    ASSERT_TRUE(has_event(out, "dropped", kB)) << bad;
    for (const Event& e : out.events) {
      if (e.kind != "dropped") continue;
      EXPECT_EQ(e.detail, bad == 0
                              ? "malformed input: Ready for frame 0 after its Ready for frame 0"
                              : "malformed input: Ready for frame " + std::to_string(bad) +
                                    ", which it was not given (latest FrameStart 1)");
    }
    // The wall goes on without it: A's Ready releases frame 1.
    EXPECT_EQ(
        sent<msg::Swap>(m.on_message(kA, msg::Ready{FrameNumber{1}, {}}, at_us(18'500))).size(),
        1u);
  }
}

// A node names the house retrace nearest its present time; a record whose
// retrace is another (2^62 once) made a split swap of a frame that had none.
TEST(MasterCoreRecordsTest, ARecordWhoseRetraceIsNotItsPresentTimesClosesTheConnection) {
  auto m = pair_in_frame1(make_config(2, 60.0, 1.0));
  NodeFrameRecord wild = record(0, 16'666'666);
  wild.retrace = kMaxWireValue;
  const auto out = m.on_message(kA, msg::Ready{FrameNumber{1}, {wild}}, at_us(18'000));
  EXPECT_EQ(out.disconnect, std::vector<NodeId>{kA});
  EXPECT_TRUE(out.frames.empty());
  ASSERT_TRUE(has_event(out, "dropped", kA));
  for (const Event& e : out.events) {
    if (e.kind != "dropped") continue;
    EXPECT_EQ(e.detail, "malformed input: record of frame 0 names retrace " +
                            std::to_string(kMaxWireValue) +
                            ", but its present time is at house retrace 1");
  }
}

TEST(MasterCoreRecordsTest, ANodeThatNeverConnectedIsAbsentAndOneNeverInTheWallIsJoining) {
  auto c = make_config(3, 60.0, 1.0);
  MasterOptions o;
  o.start_timeout = std::chrono::seconds(10);
  MasterCore m(c, o);
  m.on_joined(NodeId{0}, at_us(0));
  m.on_joined(NodeId{1}, at_us(0));  // connected, never locks
  const auto locked = m.on_message(NodeId{0}, locked_report(), at_us(100));
  EXPECT_EQ(status_of(locked, NodeId{0}), std::nullopt);  // not in the wall before the start
  const auto start = m.on_tick(at_us(10'000'000));
  ASSERT_TRUE(m.started());
  EXPECT_EQ(status_of(start, NodeId{0}), "ok");
  EXPECT_TRUE(has_event(start, "not_ready", NodeId{1}));
  EXPECT_TRUE(has_event(start, "absent", NodeId{2}));
  const auto end = m.finish(at_us(10'100'000), "done");
  EXPECT_EQ(status_of(end, NodeId{0}), std::nullopt);  // stays "ok"
  EXPECT_EQ(status_of(end, NodeId{1}), "joining");
  EXPECT_EQ(status_of(end, NodeId{2}), "absent");
}

TEST(MasterCoreRecordsTest, ANodeDroppedFromAFrameThatPresentsItLateShowsInItsRowAsASplit) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.barrier_timeout_ms = 100;
  auto m = started_pair(c);  // frame 0 opened at 200 us
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  ASSERT_EQ(sent<msg::Swap>(m.on_tick(at_us(100'200))).size(), 1u);  // kB dropped, kA swaps
  const auto a = m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 116'666'666)}}, at_us(118'000));
  EXPECT_TRUE(a.cluster.empty());  // frame 0's row waits for the dropped node
  // kB wakes: its late Ready gets frame 0's Swap, and it is back at frame 2.
  ASSERT_EQ(sent<msg::Swap>(m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(150'000))).size(), 1u);
  m.on_message(kA, msg::Ready{FrameNumber{1}, {}}, at_us(151'000));
  const NodeFrameRecord late = record(0, 133'333'333);  // one retrace after kA's
  const auto b = m.on_message(kB, msg::Ready{FrameNumber{2}, {late}}, at_us(168'000));
  ASSERT_EQ(b.frames.size(), 1u);  // owed: its late Swap released frame 0 to it
  EXPECT_FALSE(has_event(b, "bad_record", kB));
  ASSERT_FALSE(b.cluster.empty());
  EXPECT_EQ(b.cluster[0].frame, FrameNumber{0});
  EXPECT_EQ(b.cluster[0].nodes_presented, 2u);
  EXPECT_TRUE(b.cluster[0].split);
  EXPECT_EQ(b.cluster[0].late_nodes, std::vector<NodeId>{kB});
  // Released at the timeout: no barrier latency (it read the 150 ms kB's late Swap took).
  EXPECT_FALSE(b.cluster[0].barrier_latency_us.has_value());
}

TEST(MasterCoreRecordsTest, AHungDroppedNodeHoldsItsFramesRowOnlyForTheDroppedRecordWait) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.barrier_timeout_ms = 100;
  auto m = started_pair(c);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  const TimePoint dropped = at_us(100'200);
  m.on_tick(dropped);  // kB dropped from frame 0 and never heard from again
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 116'666'666)}}, at_us(118'000));
  EXPECT_TRUE(m.on_tick(dropped + MasterCore::kDroppedRecordWait - std::chrono::microseconds(1)).cluster.empty());
  const auto out = m.on_tick(dropped + MasterCore::kDroppedRecordWait);
  ASSERT_EQ(out.cluster.size(), 1u);  // not held until the run ends
  EXPECT_EQ(out.cluster[0].frame, FrameNumber{0});
}

TEST(MasterCoreRecordsTest, ANodeThatReconnectedOwesNothingFromItsOldConnection) {
  auto m = pair_in_frame1(make_config(2, 60.0, 1.0));  // frame 0 released to both
  m.on_disconnected(kB, at_us(2000));
  m.on_joined(kB, at_us(3000));
  m.on_message(kB, locked_report(), at_us(4000));  // admitted: back at the next boundary
  ASSERT_EQ(m.node_state(kB), MasterNodeState::kAdmitted);
  const auto out = m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'000));
  ASSERT_EQ(out.cluster.size(), 1u);  // the new process will not send the old one's record
  EXPECT_EQ(out.cluster[0].nodes_presented, 1u);
}

TEST(MasterCoreRecordsTest, WithSwaplockOffARepeatedReadyStartsNoFrameTwice) {
  MasterCore m = free_running_node();
  EXPECT_EQ(sent<msg::FrameStart>(m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(10'000))).size(), 1u);
  const auto again = m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(10'100));
  EXPECT_TRUE(sent<msg::FrameStart>(again).empty());
  EXPECT_EQ(again.disconnect, std::vector<NodeId>{kA});  // malformed: once per FrameStart
}

TEST(MasterCoreRecordsTest, WithSwaplockOffRowsWaitForASlowNodeButNotForASilentOne) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.swaplock = false;
  c.sync.barrier_timeout_ms = 2000;  // a frame may take 2 s before B counts as stalled
  auto m = started_pair(c);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(10'000));
  // Both started on frame 0 (B used to be given frame 1, after A's start).
  const auto b1 = sent<msg::FrameStart>(m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(10'100)));
  ASSERT_EQ(b1.size(), 1u);  // B renders frame 1 from here
  EXPECT_EQ(b1[0].second.frame, FrameNumber{1});
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(27'000));
  m.on_message(kA, msg::Ready{FrameNumber{2}, {record(1, 33'333'333)}}, at_us(44'000));
  msg::TimeRequest alive;
  alive.t1_ns = 500'000'000;
  m.on_message(kB, alive, at_us(500'000));  // slow, not hung: its rows wait
  const TimePoint gives_up = at_us(500'000) + MasterCore::kSilentRecordWait;
  const auto waiting = m.on_tick(gives_up - std::chrono::microseconds(1));
  EXPECT_TRUE(waiting.cluster.empty());
  ASSERT_TRUE(waiting.wake_at.has_value());
  EXPECT_LE(*waiting.wake_at, gives_up);
  const auto out = m.on_tick(gives_up);
  ASSERT_EQ(out.cluster.size(), 2u);  // frames 0 and 1 from A alone; A's frame 2 record is still to come
  EXPECT_EQ(out.cluster[0].nodes_presented, 1u);
  const auto late = m.on_message(kB, msg::Ready{FrameNumber{1}, {record(0, 16'676'666)}}, gives_up + std::chrono::seconds(1));
  ASSERT_EQ(late.frames.size(), 1u);  // still in frames.csv
  EXPECT_TRUE(late.cluster.empty());
}

TEST(MasterCoreRecordsTest, WithSwaplockOffAtMostTheRowCapWaitsForANodeFallingBehind) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.swaplock = false;
  auto m = started_pair(c);
  std::vector<ClusterFrameRecord> rows;
  const auto frames = static_cast<std::int64_t>(FrameRows::kMaxPendingRows) + 100;
  for (std::int64_t f = 0; f <= frames; ++f) {
    std::vector<NodeFrameRecord> last;
    if (f > 0) last.push_back(record(f - 1, (f - 1) * 16'666'667));
    const auto out = m.on_message(kA, msg::Ready{FrameNumber{f}, last}, at_us(10'000 * (f + 1)));
    rows.insert(rows.end(), out.cluster.begin(), out.cluster.end());
    msg::TimeRequest alive;  // B talks, but never finishes frame 0
    m.on_message(kB, alive, at_us(10'000 * (f + 1) + 1));
  }
  ASSERT_GE(rows.size(), 100u);
  EXPECT_EQ(rows[0].frame, FrameNumber{0});
  EXPECT_EQ(rows[0].nodes_presented, 1u);
  for (std::size_t i = 1; i < rows.size(); ++i) EXPECT_EQ(rows[i].frame.value, rows[i - 1].frame.value + 1);
}

TEST(MasterCoreRecordsTest, ANodeWaitedForUnderTheWaitPolicyIsInItsFramesLateNodes) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.late_policy = config::LatePolicy::kWait;
  c.sync.barrier_timeout_ms = 100;
  auto m = started_pair(c);  // frame 0 opened at 200 us
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  const auto late = m.on_tick(at_us(100'200));
  EXPECT_TRUE(has_event(late, "late", kB));
  EXPECT_EQ(status_of(late, kB), "late");  // its latest word while the wall waits
  const auto arrived = m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(300'000));
  ASSERT_EQ(sent<msg::Swap>(arrived).size(), 2u);
  EXPECT_EQ(status_of(arrived, kB), "ok");
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 316'666'666)}}, at_us(310'000));
  const auto out = m.on_message(kB, msg::Ready{FrameNumber{1}, {record(0, 316'666'666)}}, at_us(310'100));
  ASSERT_EQ(out.cluster.size(), 1u);
  EXPECT_EQ(out.cluster[0].late_nodes, std::vector<NodeId>{kB});
}

TEST(MasterCoreRecordsTest, ANodeThatGoesFromTheWallIsDroppedAndOneThatGoesWhileJoiningLeft) {
  auto m = started_pair(make_config(2, 60.0, 1.0));
  const auto gone = m.on_disconnected(kB, at_us(1000));
  EXPECT_TRUE(has_event(gone, "dropped", kB));
  m.on_joined(kB, at_us(2000));  // the restarted process, not yet locked
  const auto again = m.on_disconnected(kB, at_us(3000));
  EXPECT_TRUE(has_event(again, "left", kB));
  EXPECT_FALSE(has_event(again, "dropped", kB));
  EXPECT_EQ(status_of(again, kB), "disconnected");
}

TEST(MasterCoreRecordsTest, ANodeDroppedByTheLatePolicyThatThenGoesLeft) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.late_policy = config::LatePolicy::kDrop;
  c.sync.barrier_timeout_ms = 100;
  auto m = started_pair(c);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  EXPECT_TRUE(has_event(m.on_tick(at_us(100'200)), "dropped", kB));
  const auto gone = m.on_disconnected(kB, at_us(200'000));
  EXPECT_TRUE(has_event(gone, "left", kB));
  EXPECT_FALSE(has_event(gone, "dropped", kB));
}

TEST(MasterCoreRecordsTest, WithSwaplockOffRowsOfANodeAtHalfSpeedComeOnceAndInOrder) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.swaplock = false;
  auto m = started_pair(c);
  std::vector<ClusterFrameRecord> rows;
  std::int64_t b_frame = 0;
  const auto steps = 2 * static_cast<std::int64_t>(FrameRows::kMaxPendingRows) + 600;
  for (std::int64_t f = 0; f <= steps; ++f) {
    const TimePoint t = at_us(10'000 * (f + 1));
    std::vector<NodeFrameRecord> last;
    if (f > 0) last.push_back(record(f - 1, (f - 1) * 16'666'667));
    auto out = m.on_message(kA, msg::Ready{FrameNumber{f}, last}, t);
    rows.insert(rows.end(), out.cluster.begin(), out.cluster.end());
    if (f % 2 == 1) {  // B finishes a frame every second step
      std::vector<NodeFrameRecord> b_last;
      if (b_frame > 0) b_last.push_back(record(b_frame - 1, (b_frame - 1) * 33'333'333));
      out = m.on_message(kB, msg::Ready{FrameNumber{b_frame}, b_last}, t + std::chrono::microseconds(1));
      rows.insert(rows.end(), out.cluster.begin(), out.cluster.end());
      ++b_frame;
    }
  }
  ASSERT_GT(rows.size(), 1000u);
  for (std::size_t i = 1; i < rows.size(); ++i)
    ASSERT_EQ(rows[i].frame.value, rows[i - 1].frame.value + 1) << "row " << i;
  EXPECT_EQ(rows[10].nodes_presented, 2u);  // while B is within the cap its rows wait for it
}

TEST(MasterCoreRecordsTest, AFrameEveryNodeWasLateForHasARowOnceTheyPresentItLate) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.late_policy = config::LatePolicy::kDrop;
  c.sync.barrier_timeout_ms = 100;
  auto m = started_pair(c);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(1100));  // frame 1 opens
  const auto timed_out = m.on_tick(at_us(101'100));  // both late: dropped, no Swap
  EXPECT_TRUE(sent<msg::Swap>(timed_out).empty());
  EXPECT_EQ(m.frames_released(), 1);
  EXPECT_EQ(sent<msg::Swap>(m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(120'000))).size(), 1u);
  EXPECT_EQ(m.frames_released(), 2);  // frame 1 counts once, at its first late Swap
  EXPECT_EQ(sent<msg::Swap>(m.on_message(kB, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(125'000))).size(), 1u);
  EXPECT_EQ(m.frames_released(), 2);
  m.on_message(kA, msg::Ready{FrameNumber{2}, {record(1, 133'333'333)}}, at_us(140'000));  // frame 2: A alone
  const auto out = m.on_message(kB, msg::Ready{FrameNumber{3}, {record(1, 133'333'333)}}, at_us(160'000));
  ASSERT_FALSE(out.cluster.empty());
  EXPECT_EQ(out.cluster[0].frame, FrameNumber{1});
  EXPECT_EQ(out.cluster[0].nodes_presented, 2u);
  EXPECT_EQ(out.cluster[0].late_nodes, (std::vector<NodeId>{kA, kB}));
}

TEST(MasterCoreRecordsTest, WelcomeNamesTheEarliestFrameTheNodeCanBeIn) {
  MasterCore m(make_config(2, 60.0, 1.0), {});
  const auto first = sent<msg::Welcome>(m.on_joined(kA, at_us(0)));
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0].second.join_frame, FrameNumber{0});  // before the start: frame 0
  auto started = started_pair(make_config(2, 60.0, 1.0));
  started.on_disconnected(kB, at_us(1000));
  const auto again = sent<msg::Welcome>(started.on_joined(kB, at_us(2000)));
  ASSERT_EQ(again.size(), 1u);
  EXPECT_EQ(again[0].second.join_frame, FrameNumber{1});  // frame 0 is open: the next boundary
}

TEST(MasterCoreRecordsTest, TheStopPolicysStoppedEventNamesTheOneLateNode) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.late_policy = config::LatePolicy::kStop;
  c.sync.barrier_timeout_ms = 100;
  auto m = started_pair(c);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  const auto out = m.on_tick(at_us(100'200));
  EXPECT_TRUE(out.finished);
  EXPECT_TRUE(has_event(out, "stopped", kB));
}

}  // namespace
}  // namespace wallsync::sync
