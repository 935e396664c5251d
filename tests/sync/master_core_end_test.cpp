// MasterCore: how a run ends. The drain frame's Ready brings every node's
// last records, an orderly stop drains the open frame, and the end waits a
// bounded time for the last record of a node outside the wall.
#include <gtest/gtest.h>

#include "master_core_test_util.h"
#include "sim_test_util.h"

namespace wallsync::sync {
namespace {

using config::NodeId;
using sim::testing::make_config;
using namespace master_core_testing;

// Two nodes, late policy drop, 100 ms timeout, 2 frames: frame 2 is the drain.
MasterCore two_frame_pair() {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.late_policy = config::LatePolicy::kDrop;
  c.sync.barrier_timeout_ms = 100;
  MasterOptions o;
  o.frame_limit = 2;
  auto m = started_pair(c, o);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(1100));
  return m;
}

TEST(MasterCoreEndTest, OnlyTheDrainFrameStartIsMarkedDrain) {
  auto c = make_config(2, 60.0, 1.0);
  MasterOptions o;
  o.frame_limit = 2;
  auto m = started_pair(c, o);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  const auto one = sent<msg::FrameStart>(m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(1100)));
  ASSERT_EQ(one.size(), 2u);
  EXPECT_FALSE(one[0].second.drain);
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'000));
  const auto two = sent<msg::FrameStart>(m.on_message(kB, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'100)));
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two[0].second.frame, FrameNumber{2});
  EXPECT_TRUE(two[0].second.drain);
  EXPECT_TRUE(two[1].second.drain);
}

TEST(MasterCoreEndTest, StopEndsAtTheOpenFramesReadyWithTheLastPresentedFramesRecords) {
  auto m = pair_in_frame1(make_config(2, 60.0, 1.0));
  const auto asked = m.stop(at_us(5000), "master stopped by SIGINT");
  EXPECT_FALSE(asked.finished);
  const auto drains = sent<msg::FrameStart>(asked);  // both still render frame 1
  ASSERT_EQ(drains.size(), 2u);
  EXPECT_EQ(drains[0].second.frame, FrameNumber{2});
  EXPECT_TRUE(drains[0].second.drain);
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'000));
  const auto out = m.on_message(kB, msg::Ready{FrameNumber{1}, {record(0, 16'676'666)}}, at_us(18'100));
  EXPECT_TRUE(out.finished);
  EXPECT_TRUE(sent<msg::Swap>(out).empty());  // frame 1 is not presented
  const auto quits = sent<msg::Quit>(out);
  ASSERT_EQ(quits.size(), 2u);
  EXPECT_EQ(quits[0].second.reason, "master stopped by SIGINT");
  ASSERT_EQ(out.frames.size(), 1u);
  ASSERT_EQ(out.cluster.size(), 1u);  // frame 0, both records; no row for frame 1
  EXPECT_EQ(out.cluster[0].frame, FrameNumber{0});
  EXPECT_EQ(out.cluster[0].nodes_presented, 2u);
  EXPECT_NEAR(out.cluster[0].swap_skew_us, 10.0, 1e-9);
  EXPECT_EQ(m.frames_released(), 1);
}

TEST(MasterCoreEndTest, StopGivesUpOnAStalledNodeAfterTheDrainWaitWithoutInventingARow) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.late_policy = config::LatePolicy::kWait;
  c.sync.barrier_timeout_ms = 10'000;
  auto m = pair_in_frame1(c);
  const TimePoint t = at_us(5000);
  const auto asked = m.stop(t, "master stopped by SIGTERM");
  ASSERT_TRUE(asked.wake_at.has_value());
  EXPECT_LE(*asked.wake_at, t + MasterCore::kStopDrainWait);
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'000));
  EXPECT_FALSE(m.on_tick(t + MasterCore::kStopDrainWait - std::chrono::microseconds(1)).finished);
  const auto out = m.on_tick(t + MasterCore::kStopDrainWait);
  EXPECT_TRUE(out.finished);
  ASSERT_EQ(out.cluster.size(), 1u);  // frame 0 from kA's record alone
  EXPECT_EQ(out.cluster[0].nodes_presented, 1u);
}

TEST(MasterCoreEndTest, StopAgainOrBeforeTheFirstFrameEndsAtOnce) {
  auto m = pair_in_frame1(make_config(2, 60.0, 1.0));
  EXPECT_FALSE(m.stop(at_us(5000), "first").finished);
  const auto again = m.stop(at_us(5001), "second");
  EXPECT_TRUE(again.finished);
  EXPECT_TRUE(again.cluster.empty());  // frame 0's records never came: no row
  MasterCore idle(make_config(2, 60.0, 1.0), {});
  EXPECT_TRUE(idle.stop(at_us(0), "early").finished);
}

// A stop drains at once: the frame in flight is not waited for, and the
// answer brings the record of the frame presented before it.
TEST(MasterCoreEndTest, WithSwaplockOffStopDrainsEachNodeAtOnce) {
  MasterCore m = free_running_node();
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(10'000));  // FrameStart 1
  const auto stopped = m.stop(at_us(12'000), "master stopped by SIGINT");
  EXPECT_FALSE(stopped.finished);
  const auto starts = sent<msg::FrameStart>(stopped);
  ASSERT_EQ(starts.size(), 1u);
  EXPECT_EQ(starts[0].second.frame, FrameNumber{2});
  EXPECT_TRUE(starts[0].second.drain);
  const auto out = m.on_message(kA, msg::Ready{FrameNumber{2}, {record(0, 16'666'666)}}, at_us(13'000));
  EXPECT_TRUE(out.finished);
  ASSERT_EQ(out.frames.size(), 1u);
  EXPECT_EQ(out.frames[0].frame, FrameNumber{0});
  ASSERT_EQ(sent<msg::Quit>(out).size(), 1u);
  EXPECT_EQ(sent<msg::Quit>(out)[0].second.reason, "master stopped by SIGINT");
}

// The node's Ready of its frame in flight crossed the drain: it only brings
// records; the drain's answer then brings the frame's own.
TEST(MasterCoreEndTest, WithSwaplockOffAReadyThatCrossedTheStopsDrainStillCounts) {
  MasterCore m = free_running_node();
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(10'000));
  m.stop(at_us(12'000), "master stopped by SIGINT");
  const auto crossed = m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(13'000));
  EXPECT_FALSE(crossed.finished);
  EXPECT_TRUE(sent<msg::FrameStart>(crossed).empty());
  EXPECT_EQ(crossed.frames.size(), 1u);
  const auto out = m.on_message(kA, msg::Ready{FrameNumber{2}, {record(1, 33'333'333)}}, at_us(30'000));
  EXPECT_TRUE(out.finished);
  ASSERT_EQ(out.frames.size(), 1u);
  EXPECT_EQ(out.frames[0].frame, FrameNumber{1});
}

TEST(MasterCoreEndTest, ANodeWaitedForThatArrivesForTheDrainFrameIsOkAgain) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.late_policy = config::LatePolicy::kWait;
  c.sync.barrier_timeout_ms = 100;
  auto m = pair_in_frame1(c);  // frame 1 opened at 1.1 ms
  m.stop(at_us(2000), "master stopped by SIGINT");
  m.on_message(kA, msg::Ready{FrameNumber{1}, {}}, at_us(18'000));
  EXPECT_EQ(status_of(m.on_tick(at_us(101'100)), kB), "late");
  const auto out = m.on_message(kB, msg::Ready{FrameNumber{1}, {}}, at_us(200'000));
  EXPECT_TRUE(out.finished);
  EXPECT_EQ(status_of(out, kB), "ok");
}

TEST(MasterCoreEndTest, TheEndWaitsForTheLastRecordOfANodeDroppedFromTheDrain) {
  auto m = two_frame_pair();
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'000));
  m.on_message(kB, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'100));  // drain opens
  m.on_message(kA, msg::Ready{FrameNumber{2}, {record(1, 33'333'333)}}, at_us(35'000));
  const auto released = m.on_tick(at_us(118'100));  // B misses the drain: dropped, owing frame 1's record
  EXPECT_FALSE(released.finished);
  ASSERT_TRUE(released.wake_at.has_value());
  EXPECT_LE(*released.wake_at, at_us(118'100) + MasterCore::kDroppedRecordWait);
  const auto out = m.on_message(kB, msg::Ready{FrameNumber{2}, {record(1, 33'343'333)}}, at_us(150'000));
  EXPECT_TRUE(out.finished);
  ASSERT_EQ(out.frames.size(), 1u);
  EXPECT_EQ(out.frames[0].node, kB);
  EXPECT_TRUE(sent<msg::Swap>(out).empty());
  EXPECT_EQ(sent<msg::Quit>(out).size(), 2u);
  ASSERT_EQ(out.cluster.size(), 1u);  // frame 1, with both
  EXPECT_EQ(out.cluster[0].nodes_presented, 2u);
}

TEST(MasterCoreEndTest, ANodeBackFromALateSwapAtTheEndGetsTheDrainFrameForItsLastRecord) {
  auto m = two_frame_pair();
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'000));
  m.on_tick(at_us(101'100));  // B dropped from frame 1; the drain opens with A
  const auto late = m.on_message(kB, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(130'000));
  ASSERT_EQ(sent<msg::Swap>(late).size(), 1u);  // presents frame 1 late
  const auto drained = m.on_message(kA, msg::Ready{FrameNumber{2}, {record(1, 116'666'666)}}, at_us(140'000));
  EXPECT_FALSE(drained.finished);
  const auto starts = sent<msg::FrameStart>(drained);
  ASSERT_EQ(starts.size(), 1u);
  EXPECT_EQ(starts[0].first, kB);
  EXPECT_EQ(starts[0].second.frame, FrameNumber{2});
  EXPECT_TRUE(starts[0].second.drain);
  const auto out = m.on_message(kB, msg::Ready{FrameNumber{2}, {record(1, 133'333'333)}}, at_us(160'000));
  EXPECT_TRUE(out.finished);
  ASSERT_EQ(out.frames.size(), 1u);
  EXPECT_EQ(out.frames[0].frame, FrameNumber{1});
}

TEST(MasterCoreEndTest, TheEndWaitsForAHungDroppedNodeOnlyUpToTheRecordWait) {
  auto m = two_frame_pair();
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'000));
  m.on_message(kB, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'100));
  m.on_message(kA, msg::Ready{FrameNumber{2}, {record(1, 33'333'333)}}, at_us(35'000));
  const TimePoint dropped = at_us(118'100);
  EXPECT_FALSE(m.on_tick(dropped).finished);
  EXPECT_FALSE(m.on_tick(dropped + MasterCore::kDroppedRecordWait - std::chrono::microseconds(1)).finished);
  const auto out = m.on_tick(dropped + MasterCore::kDroppedRecordWait);
  EXPECT_TRUE(out.finished);
  ASSERT_EQ(out.cluster.size(), 1u);
  EXPECT_EQ(out.cluster[0].nodes_presented, 1u);
}

TEST(MasterCoreEndTest, ANodeLockingDuringTheEndWaitOpensNoFrame) {
  auto c = make_config(3, 60.0, 1.0);
  c.sync.late_policy = config::LatePolicy::kDrop;
  c.sync.barrier_timeout_ms = 100;
  MasterOptions o;
  o.frame_limit = 2;
  o.start_timeout = std::chrono::milliseconds(1);
  MasterCore m(c, o);
  m.on_joined(kA, at_us(0));
  m.on_joined(kB, at_us(0));
  m.on_message(kA, locked_report(), at_us(100));
  m.on_message(kB, locked_report(), at_us(200));
  m.on_tick(at_us(2000));  // starts without the third node
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(3000));
  m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(3100));
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'000));
  m.on_message(kB, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'100));
  m.on_message(kA, msg::Ready{FrameNumber{2}, {record(1, 33'333'333)}}, at_us(35'000));
  EXPECT_FALSE(m.on_tick(at_us(118'100)).finished);  // B dropped from the drain, owing frame 1
  const NodeId late_joiner{2};
  m.on_joined(late_joiner, at_us(120'000));
  const auto locked = m.on_message(late_joiner, locked_report(), at_us(121'000));
  EXPECT_TRUE(sent<msg::FrameStart>(locked).empty());
  EXPECT_EQ(m.node_state(late_joiner), MasterNodeState::kAdmitted);  // waits for the end
  const auto out = m.on_message(kB, msg::Ready{FrameNumber{2}, {record(1, 33'343'333)}}, at_us(150'000));
  EXPECT_TRUE(out.finished);
  EXPECT_EQ(out.frames.size(), 1u);
}

TEST(MasterCoreEndTest, AStopDuringTheEndWaitWaitsAtMostTheStopsDrainWait) {
  auto m = two_frame_pair();
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'000));
  m.on_message(kB, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'100));
  m.on_message(kA, msg::Ready{FrameNumber{2}, {record(1, 33'333'333)}}, at_us(35'000));
  ASSERT_FALSE(m.on_tick(at_us(118'100)).finished);
  const TimePoint signalled = at_us(200'000);
  const auto asked = m.stop(signalled, "master stopped by SIGINT");
  EXPECT_FALSE(asked.finished);  // B's record may still come
  ASSERT_TRUE(asked.wake_at.has_value());
  EXPECT_LE(*asked.wake_at, signalled + MasterCore::kStopDrainWait);
  const auto out = m.on_message(kB, msg::Ready{FrameNumber{2}, {record(1, 33'343'333)}}, at_us(300'000));
  EXPECT_TRUE(out.finished);
  EXPECT_EQ(out.frames.size(), 1u);
  ASSERT_FALSE(sent<msg::Quit>(out).empty());
  EXPECT_EQ(sent<msg::Quit>(out)[0].second.reason, "master stopped by SIGINT");
}

// A node back from a late Swap comes back in the next frame; when that frame
// is the drain (shown by no one) it only answers with its records: "rejoined"
// at the drain read as a node back in a wall that had ended.
TEST(MasterCoreEndTest, ANodeBackAtTheDrainHasNoRejoinedEvent) {
  for (const std::int64_t limit : {std::int64_t{2}, std::int64_t{3}}) {
    auto c = make_config(2, 60.0, 1.0);
    c.sync.barrier_timeout_ms = 100;
    MasterOptions o;
    o.frame_limit = limit;
    auto m = started_pair(c, o);  // frame 0 opened at 200 us
    m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
    m.on_tick(at_us(100'200));  // kB dropped, frame 1 opens
    m.on_message(kB, msg::Ready{FrameNumber{0}, {}},
                 at_us(110'000));  // late: Swap 0, back at frame 2
    const auto out =
        m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 116'666'666)}}, at_us(120'000));
    EXPECT_EQ(has_event(out, "rejoined", kB), limit == 3) << "frame limit " << limit;
  }
}

// Every node gone from the wall: no frame opens, and the end check ran only
// at a release, so a timed run went on for ever (reports unfinished).
TEST(MasterCoreEndTest, ATimedRunWithNoNodeLeftInTheWallEndsOnTimeAndSaysItWasIdle) {
  auto c = make_config(2, 60.0, 1.0);
  MasterOptions o;
  o.run_duration = std::chrono::milliseconds(500);
  auto m = started_pair(c, o);  // the first frame opened at 200 us
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(1100));
  m.on_disconnected(kA, at_us(50'000));
  const auto gone = m.on_disconnected(kB, at_us(60'000));
  EXPECT_TRUE(has_event(gone, "idle", std::nullopt));
  ASSERT_TRUE(gone.wake_at.has_value());
  // The run's time, a period short (as a free-running wall's), after the first frame.
  const TimePoint over = at_us(200) + std::chrono::milliseconds(500) - m.house().period();
  EXPECT_LE(*gone.wake_at, over);
  EXPECT_FALSE(m.on_tick(over - std::chrono::microseconds(1)).finished);
  const auto end = m.on_tick(over);
  EXPECT_TRUE(end.finished);
  EXPECT_FALSE(has_event(end, "idle", std::nullopt));  // said once, when the wall emptied
}

// A run of N frames with an empty wall waits for a node to come back, as a
// wall does: the idle event says why nothing happens, and a rejoin goes on.
TEST(MasterCoreEndTest, AFrameCountedRunWithNoNodeLeftWaitsForOneToJoin) {
  auto c = make_config(2, 60.0, 1.0);
  MasterOptions o;
  o.frame_limit = 100;
  auto m = started_pair(c, o);
  m.on_disconnected(kA, at_us(50'000));
  EXPECT_TRUE(has_event(m.on_disconnected(kB, at_us(60'000)), "idle", std::nullopt));
  EXPECT_FALSE(m.on_tick(at_us(60'000'000)).finished);
  m.on_joined(kA, at_us(61'000'000));
  const auto back = m.on_message(kA, locked_report(), at_us(61'000'100));
  EXPECT_EQ(sent<msg::FrameStart>(back).size(), 1u);
}

TEST(MasterCoreEndTest, WithSwaplockOffTheEndWaitsForAStoppedNodeOnlyUntilItIsSilentFor1s) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.swaplock = false;
  MasterOptions o;
  o.run_duration = std::chrono::milliseconds(100);
  auto m = started_pair(c, o);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(10'000));
  m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(10'100));  // B stops after this
  // A's Ready past the run's time gets the draining FrameStart; its next ends its part.
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(150'000));
  const auto a_done = m.on_message(kA, msg::Ready{FrameNumber{2}, {record(1, 33'333'333)}}, at_us(170'000));
  EXPECT_FALSE(a_done.finished);  // B was heard 0.16 s ago
  ASSERT_TRUE(a_done.wake_at.has_value());
  const TimePoint silent = at_us(10'100) + MasterCore::kSilentRecordWait;
  EXPECT_LE(*a_done.wake_at, silent);
  EXPECT_FALSE(m.on_tick(silent - std::chrono::microseconds(1)).finished);
  const auto out = m.on_tick(silent);
  EXPECT_TRUE(out.finished);
  EXPECT_EQ(sent<msg::Quit>(out).size(), 2u);
}

TEST(MasterCoreEndTest, WithSwaplockOffATimedRunEndsEvenWhenEveryNodeIsStopped) {
  auto c = make_config(1, 60.0, 1.0);
  c.sync.swaplock = false;
  MasterOptions o;
  o.run_duration = std::chrono::milliseconds(100);
  MasterCore m(c, o);
  m.on_joined(kA, at_us(0));
  m.on_message(kA, locked_report(), at_us(100));  // frame 0 starts; A never answers
  EXPECT_FALSE(m.on_tick(at_us(100) + MasterCore::kSilentRecordWait - std::chrono::microseconds(1)).finished);
  EXPECT_TRUE(m.on_tick(at_us(200'000) + MasterCore::kSilentRecordWait).finished);
}

// A node stuck in its frame that still talks: 1 s after its last progress
// the end drains it in that frame; its answer ends the run, or, without
// one, kStopDrainWait later the run ends anyway.
TEST(MasterCoreEndTest, WithSwaplockOffANodeStuckInItsFrameAtTheEndIsDrainedAfter1s) {
  for (const bool answers : {true, false}) {
    SCOPED_TRACE(answers);
    auto c = make_config(2, 60.0, 1.0);
    c.sync.swaplock = false;
    c.sync.barrier_timeout_ms = 100;  // shorter than 1 s: the 1 s holds
    MasterOptions o;
    o.run_duration = std::chrono::milliseconds(100);
    auto m = started_pair(c, o);
    m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(10'000));
    m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(10'100));  // B's renderer hangs in frame 1
    m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(150'000));
    EXPECT_FALSE(m.on_message(kA, msg::Ready{FrameNumber{2}, {record(1, 33'333'333)}}, at_us(170'000)).finished);
    for (std::int64_t us = 260'000; us <= 1'010'000; us += 250'000)
      EXPECT_FALSE(m.on_message(kB, msg::TimeRequest{us * 1000}, at_us(us)).finished);
    const TimePoint stalled = at_us(10'100) + MasterCore::kSilentRecordWait;
    EXPECT_TRUE(sent<msg::FrameStart>(m.on_tick(stalled - std::chrono::microseconds(1))).empty());
    const auto drained = m.on_tick(stalled);
    EXPECT_FALSE(drained.finished);
    EXPECT_TRUE(has_event(drained, "late", kB));
    for (const Event& e : drained.events) {
      if (e.kind == "late") {
        EXPECT_EQ(e.frame, FrameNumber{1});  // the frame B is stuck in
      }
    }
    EXPECT_EQ(status_of(drained, kB), "late");
    EXPECT_FALSE(has_event(drained, "late", kA));
    const auto starts = sent<msg::FrameStart>(drained);
    ASSERT_EQ(starts.size(), 1u);
    EXPECT_EQ(starts[0].first, kB);
    EXPECT_EQ(starts[0].second.frame, FrameNumber{2});  // after its frame in flight
    EXPECT_TRUE(starts[0].second.drain);
    ASSERT_TRUE(drained.wake_at.has_value());
    EXPECT_LE(*drained.wake_at, stalled + MasterCore::kStopDrainWait);
    if (answers) {
      const auto out = m.on_message(kB, msg::Ready{FrameNumber{2}, {record(0, 16'676'666)}}, stalled + std::chrono::milliseconds(1));
      EXPECT_TRUE(out.finished);
      ASSERT_EQ(out.frames.size(), 1u);  // B's frame 0, presented before it got stuck
    } else {
      EXPECT_FALSE(m.on_tick(stalled + MasterCore::kStopDrainWait - std::chrono::microseconds(1)).finished);
      EXPECT_TRUE(m.on_tick(stalled + MasterCore::kStopDrainWait).finished);
    }
  }
}

TEST(MasterCoreEndTest, WithSwaplockOffALongBarrierTimeoutIsHowLongAFrameMayTakeAtTheEnd) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.swaplock = false;
  c.sync.barrier_timeout_ms = 3000;
  MasterOptions o;
  o.run_duration = std::chrono::milliseconds(100);
  auto m = started_pair(c, o);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(10'000));
  m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(10'100));  // B's next frame takes 2.5 s
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(150'000));
  m.on_message(kA, msg::Ready{FrameNumber{2}, {record(1, 33'333'333)}}, at_us(170'000));
  for (std::int64_t us = 260'000; us <= 2'510'000; us += 250'000) m.on_message(kB, msg::TimeRequest{us * 1000}, at_us(us));
  EXPECT_FALSE(m.on_tick(at_us(2'510'000)).finished);
  const auto drain = m.on_message(kB, msg::Ready{FrameNumber{1}, {record(0, 16'676'666)}}, at_us(2'510'100));
  ASSERT_EQ(sent<msg::FrameStart>(drain).size(), 1u);
  EXPECT_TRUE(sent<msg::FrameStart>(drain)[0].second.drain);
  const auto out = m.on_message(kB, msg::Ready{FrameNumber{2}, {record(1, 2'516'666'666)}}, at_us(2'510'200));
  EXPECT_TRUE(out.finished);
  EXPECT_FALSE(has_event(out, "late", kB));
}

// A node admitted long before the others (they lock seconds later) is not
// stalled when frames begin: its Ready is due from its first FrameStart.
TEST(MasterCoreEndTest, WithSwaplockOffANodeAdmittedLongBeforeTheStartIsWaitedForItsFirstFrame) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.swaplock = false;
  MasterCore m(c, {});
  m.on_joined(kA, at_us(0));
  m.on_joined(kB, at_us(0));
  m.on_message(kA, locked_report(), at_us(100));
  for (std::int64_t us = 250'000; us < 3'000'000; us += 250'000) m.on_message(kA, msg::TimeRequest{us * 1000}, at_us(us));
  ASSERT_EQ(sent<msg::FrameStart>(m.on_message(kB, locked_report(), at_us(3'000'000))).size(), 2u);  // the start
  m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(3'005'000));
  const auto out = m.on_message(kB, msg::Ready{FrameNumber{1}, {record(0, 3'016'666'666)}}, at_us(3'020'000));
  EXPECT_TRUE(out.cluster.empty());  // frame 0's row waits for A's record
  EXPECT_TRUE(m.on_tick(at_us(3'500'000)).cluster.empty());
}

// Forced start (a node absent) of a one-frame run: the admitted nodes are
// given frame 0 and waited for, not given up on at the same tick.
TEST(MasterCoreEndTest, WithSwaplockOffAStartForcedByTheTimeoutDoesNotEndTheRunAtOnce) {
  auto c = make_config(3, 60.0, 1.0);
  c.sync.swaplock = false;
  MasterOptions o;
  o.frame_limit = 1;
  MasterCore m(c, o);
  m.on_joined(kA, at_us(0));
  m.on_joined(kB, at_us(0));
  m.on_message(kA, locked_report(), at_us(100));
  m.on_message(kB, locked_report(), at_us(100));
  for (std::int64_t us = 250'000; us < 10'000'000; us += 250'000) {  // both keep asking the time
    m.on_message(kA, msg::TimeRequest{us * 1000}, at_us(us));
    m.on_message(kB, msg::TimeRequest{us * 1000}, at_us(us));
  }
  const auto start = m.on_tick(at_us(10'000'000));
  EXPECT_EQ(sent<msg::FrameStart>(start).size(), 2u);
  EXPECT_FALSE(start.finished);
  EXPECT_FALSE(has_event(start, "late", kA));
}

// The step that brings the end (here the frame limit's last frame) drains
// a node already stuck past its deadline at once, without waiting for a tick.
TEST(MasterCoreEndTest, WithSwaplockOffTheEndDrainsANodeAlreadyStuckInTheSameStep) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.swaplock = false;
  c.sync.barrier_timeout_ms = 100;
  MasterOptions o;
  o.frame_limit = 3;
  auto m = started_pair(c, o);
  m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(10'000));  // B's renderer hangs in frame 1
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(20'000));
  for (std::int64_t us = 250'000; us <= 1'250'000; us += 250'000) m.on_message(kB, msg::TimeRequest{us * 1000}, at_us(us));
  const auto out = m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(1'300'000));
  EXPECT_TRUE(has_event(out, "late", kB));
  const auto starts = sent<msg::FrameStart>(out);
  ASSERT_EQ(starts.size(), 2u);  // A's frame 2, B's drain
  EXPECT_EQ(starts[1].first, kB);
  EXPECT_TRUE(starts[1].second.drain);
  EXPECT_FALSE(m.on_message(kB, msg::Ready{FrameNumber{2}, {record(0, 16'676'666)}}, at_us(1'301'000)).finished);
  m.on_message(kA, msg::Ready{FrameNumber{2}, {record(1, 1'316'666'666)}}, at_us(1'320'000));  // A's drain
  EXPECT_TRUE(m.on_message(kA, msg::Ready{FrameNumber{3}, {record(2, 1'333'333'333)}}, at_us(1'340'000)).finished);
}

// Both nodes' Readys of their frames in flight crossed the stop's drain, and
// both presented those frames: the rows wait for those records too.
TEST(MasterCoreEndTest, WithSwaplockOffFramesPresentedAcrossTheStopsDrainKeepTheirRows) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.swaplock = false;
  auto m = started_pair(c);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(10'000));
  m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(10'100));
  m.stop(at_us(12'000), "master stopped by SIGINT");
  std::vector<ClusterFrameRecord> rows;
  auto keep = [&](const MasterOutput& o) { rows.insert(rows.end(), o.cluster.begin(), o.cluster.end()); return o; };
  keep(m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(13'000)));
  keep(m.on_message(kB, msg::Ready{FrameNumber{1}, {record(0, 16'676'666)}}, at_us(13'100)));
  keep(m.on_message(kA, msg::Ready{FrameNumber{2}, {record(1, 33'333'333)}}, at_us(30'000)));
  const auto out = keep(m.on_message(kB, msg::Ready{FrameNumber{2}, {record(1, 33'343'333)}}, at_us(30'100)));
  EXPECT_TRUE(out.finished);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].frame, FrameNumber{1});
  EXPECT_EQ(rows[1].nodes_presented, 2u);
}

// A node that never answers the stop's drain ends late.
TEST(MasterCoreEndTest, WithSwaplockOffANodeThatDoesNotAnswerTheStopsDrainEndsLate) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.swaplock = false;
  auto m = started_pair(c);
  m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(10'000));  // B stops after this
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(20'000));
  m.stop(at_us(900'000), "master stopped by SIGINT");
  EXPECT_FALSE(m.on_message(kA, msg::Ready{FrameNumber{2}, {record(0, 16'666'666)}}, at_us(901'000)).finished);
  const auto out = m.on_tick(at_us(900'000) + MasterCore::kStopDrainWait);
  EXPECT_TRUE(out.finished);
  EXPECT_TRUE(has_event(out, "late", kB));
  EXPECT_EQ(status_of(out, kB), "late");
  EXPECT_FALSE(has_event(out, "late", kA));
}

// Swaplock on: a member still rendering the open frame at a stop is drained
// in it; its answer counts as its Ready, and brings the record of the frame
// it presented before.
TEST(MasterCoreEndTest, StopDrainsAMemberStillRenderingAndItsAnswerEndsTheRun) {
  auto m = pair_in_frame1(make_config(2, 60.0, 1.0));
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(4000));
  const auto asked = m.stop(at_us(5000), "master stopped by SIGINT");
  const auto drains = sent<msg::FrameStart>(asked);
  ASSERT_EQ(drains.size(), 1u);  // only B: A has arrived
  EXPECT_EQ(drains[0].first, kB);
  const auto out = m.on_message(kB, msg::Ready{FrameNumber{2}, {record(0, 16'676'666)}}, at_us(5100));
  EXPECT_TRUE(out.finished);
  EXPECT_TRUE(sent<msg::Swap>(out).empty());
  ASSERT_EQ(out.frames.size(), 1u);
  ASSERT_EQ(out.cluster.size(), 1u);
  EXPECT_EQ(out.cluster[0].nodes_presented, 2u);
}

// Swaplock on, drop policy: a node dropped from the open frame, still
// rendering its late one, is drained at a stop too; its answer brings the
// record it owes, and the run ends on it.
TEST(MasterCoreEndTest, StopDrainsADroppedNodeStillRenderingALateFrame) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.late_policy = config::LatePolicy::kDrop;
  c.sync.barrier_timeout_ms = 50;
  auto m = pair_in_frame1(c);  // frame 0 released to both at 1.1 ms
  m.on_message(kA, msg::Ready{FrameNumber{1}, {record(0, 16'666'666)}}, at_us(18'000));
  m.on_tick(at_us(51'100));  // B dropped from frame 1; frame 2 opens with A
  const auto asked = m.stop(at_us(60'000), "master stopped by SIGINT");
  const auto drains = sent<msg::FrameStart>(asked);
  ASSERT_EQ(drains.size(), 2u);  // A renders frame 2, B its late frame 1
  EXPECT_TRUE(drains[0].second.drain && drains[1].second.drain);
  EXPECT_FALSE(m.on_message(kA, msg::Ready{FrameNumber{3}, {record(1, 33'333'333)}}, at_us(60'100)).finished);
  const auto out = m.on_message(kB, msg::Ready{FrameNumber{3}, {record(0, 16'676'666)}}, at_us(60'200));
  EXPECT_TRUE(out.finished);
  ASSERT_EQ(out.frames.size(), 1u);
  EXPECT_EQ(out.frames[0].node, kB);
  EXPECT_TRUE(sent<msg::Swap>(out).empty());
}

}  // namespace
}  // namespace wallsync::sync
