#include "sync/master_core.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "master_core_test_util.h"
#include "sim_test_util.h"

namespace wallsync::sync {
namespace {

using config::NodeId;
using sim::testing::make_config;
using namespace master_core_testing;

TEST(MasterCoreTest, CheckHelloRefusesEachWrongJoinWithItsReason) {
  const auto c = make_config(2, 60.0, 1.0);
  MasterCore m(c, {});
  msg::Hello good{kProtocolVersion, "test", "n0", {"r0c0"}};
  ASSERT_TRUE(m.check_hello(good).ok());
  EXPECT_EQ(m.check_hello(good).value(), kA);

  auto bad = good;
  bad.protocol_version = 99;
  EXPECT_NE(m.check_hello(bad).error().message.find("protocol version 99"), std::string::npos);
  bad = good;
  bad.node_name = "n7";
  EXPECT_NE(m.check_hello(bad).error().message.find("unknown node 'n7'"), std::string::npos);
  bad = good;
  bad.cluster = "other";
  EXPECT_NE(m.check_hello(bad).error().message.find("cluster 'other'"), std::string::npos);
  bad = good;
  bad.tiles = {"r0c1"};
  EXPECT_NE(m.check_hello(bad).error().message.find("must drive tiles [r0c0]"), std::string::npos);
  m.on_joined(kA, at_us(0));
  EXPECT_EQ(m.check_hello(good).error().code, ErrorCode::kRefused);
  EXPECT_NE(m.check_hello(good).error().message.find("already connected"), std::string::npos);
}

TEST(MasterCoreTest, CheckIgnoringConnectedAppliesEveryOtherRule) {
  const auto c = make_config(2, 60.0, 1.0);
  MasterCore m(c, {});
  m.on_joined(kA, at_us(0));
  msg::Hello good{kProtocolVersion, "test", "n0", {"r0c0"}};
  ASSERT_FALSE(m.check_hello(good).ok());
  // A replacement for a connected node: only "already connected" is waived.
  ASSERT_TRUE(MasterCore::check_hello_ignoring_connected(c, good).ok());
  EXPECT_EQ(MasterCore::check_hello_ignoring_connected(c, good).value(), kA);
  auto bad = good;
  bad.tiles = {"r0c1"};
  EXPECT_NE(MasterCore::check_hello_ignoring_connected(c, bad).error().message.find(
                "must drive tiles [r0c0]"),
            std::string::npos);
  bad = good;
  bad.cluster = "other";
  EXPECT_NE(
      MasterCore::check_hello_ignoring_connected(c, bad).error().message.find("cluster 'other'"),
      std::string::npos);
  bad = good;
  bad.protocol_version = 99;
  EXPECT_EQ(MasterCore::check_hello_ignoring_connected(c, bad).error().code, ErrorCode::kRefused);
  bad = good;
  bad.node_name = "n7";
  EXPECT_NE(MasterCore::check_hello_ignoring_connected(c, bad).error().message.find("unknown node"),
            std::string::npos);
}

TEST(MasterCoreTest, RefusalOfAHugeHelloStillFitsInOneMessage) {
  const auto c = make_config(2, 60.0, 1.0);
  MasterCore m(c, {});
  // The largest names a legal Hello can carry; their echo must not overflow a Refuse.
  msg::Hello huge{kProtocolVersion, std::string(30000, 'c'), std::string(30000, 'n'), {}};
  msg::Refuse refuse{m.check_hello(huge).error().message};
  EXPECT_LT(encoded_size(refuse), kMaxMessageBytes);
  huge.cluster = "test";
  refuse.reason = m.check_hello(huge).error().message;
  EXPECT_NE(refuse.reason.find("unknown node 'nnnn"), std::string::npos);
  EXPECT_LT(encoded_size(refuse), kMaxMessageBytes);
}

TEST(MasterCoreTest, WelcomeCarriesTheHouseSyncAndFramesStartWhenAllAreLocked) {
  const auto c = make_config(2, 60.0, 1.0);
  MasterCore m(c, {});
  const auto w = sent<msg::Welcome>(m.on_joined(kA, at_us(0)));
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].second.house_period_fs, 16'666'666'666'667);
  EXPECT_EQ(w[0].second.house_epoch_ns, 0);
  m.on_joined(kB, at_us(0));
  msg::GenlockReport locking = locked_report();
  locking.state = static_cast<std::uint8_t>(GenlockState::kLocking);
  EXPECT_TRUE(sent<msg::FrameStart>(m.on_message(kA, locking, at_us(10))).empty());
  EXPECT_TRUE(sent<msg::FrameStart>(m.on_message(kA, locked_report(), at_us(20))).empty());
  EXPECT_FALSE(m.started());
  const auto out = m.on_message(kB, locked_report(), at_us(30));
  const auto fs = sent<msg::FrameStart>(out);
  ASSERT_EQ(fs.size(), 2u);
  EXPECT_EQ(fs[0].second.frame, FrameNumber{0});
  EXPECT_TRUE(m.started());
  EXPECT_EQ(m.node_state(kA), MasterNodeState::kActive);
}

TEST(MasterCoreTest, FramesStartWithoutANodeWhoseProcessExitedBeforeTheStart) {
  // They used to wait for it until the start timeout, 10 s after the first join.
  for (const bool joined_first : {false, true}) {
    const auto c = make_config(2, 60.0, 1.0);
    MasterCore m(c, {});
    m.on_joined(kA, at_us(0));
    if (joined_first) m.on_joined(kB, at_us(0));
    EXPECT_TRUE(sent<msg::FrameStart>(m.on_message(kA, locked_report(), at_us(100))).empty());
    auto out = m.on_process_gone(kB, at_us(200));
    if (joined_first) {
      // Its connection is still open: the start waits for it to close.
      EXPECT_FALSE(m.started());
      out = m.on_disconnected(kB, at_us(300));
    }
    const auto fs = sent<msg::FrameStart>(out);
    ASSERT_EQ(fs.size(), 1u) << joined_first;
    EXPECT_EQ(fs[0].first, kA);
    EXPECT_TRUE(m.started());
    EXPECT_TRUE(has_event(out, "absent", kB)) << joined_first;
  }
}

TEST(MasterCoreTest, SwapTargetsTheFirstHouseRetraceAfterLatencyAndMarginThenStartsTheNextFrame) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.swap_margin_us = 2000;
  auto m = started_pair(c);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(15'000));
  const auto out = m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(15'500));
  const auto swaps = sent<msg::Swap>(out);
  ASSERT_EQ(swaps.size(), 2u);
  // 15.5 ms + 1 ms default latency + 2 ms margin = 18.5 ms -> retrace 2 (33.33 ms).
  EXPECT_EQ(swaps[0].second.target_retrace, 2);
  EXPECT_EQ(swaps[0].second.release_ns, 15'500'000);
  // FrameStart f+1 right after Swap f.
  ASSERT_EQ(out.send.size(), 4u);
  EXPECT_TRUE(std::holds_alternative<msg::Swap>(out.send[1].message));
  EXPECT_EQ(std::get<msg::FrameStart>(out.send[2].message).frame, FrameNumber{1});
}

TEST(MasterCoreTest, LatencyEstimateComesFromTimeRequestsThroughTheNodesOffset) {
  const auto c = make_config(1, 60.0, 1.0);
  MasterCore m(c, {});
  m.on_joined(kA, at_us(0));
  EXPECT_EQ(m.latency_estimate(kA), MasterCore::kDefaultLatency);
  auto report = locked_report();
  report.clock_offset_estimate_ns = 5'000'000;  // master = local + 5 ms
  m.on_message(kA, report, at_us(10));
  const auto out = m.on_message(kA, msg::TimeRequest{1'000'000}, at_us(6'300));  // 300 us on the way
  const auto resp = sent<msg::TimeResponse>(out);
  ASSERT_EQ(resp.size(), 1u);
  EXPECT_EQ(resp[0].second.t1_ns, 1'000'000);
  EXPECT_EQ(resp[0].second.t2_ns, 6'300'000);
  EXPECT_EQ(m.latency_estimate(kA), std::chrono::microseconds(300));
}

TEST(MasterCoreTest, OneDelayedTimeRequestDoesNotRaiseTheLatencyEstimateButTwoDo) {
  const auto c = make_config(1, 60.0, 1.0);
  MasterCore m(c, {});
  m.on_joined(kA, at_us(0));
  m.on_message(kA, locked_report(), at_us(10));  // offset estimate 0
  std::int64_t t1 = 1'000'000;
  auto request = [&](std::int64_t delay_us) {
    m.on_message(kA, msg::TimeRequest{t1}, from_ns(t1 + delay_us * 1000));
    t1 += 250'000'000;
  };
  for (int i = 0; i < 5; ++i) request(300);
  EXPECT_EQ(m.latency_estimate(kA), std::chrono::microseconds(300));
  request(12'000);  // a stalled machine
  EXPECT_EQ(m.latency_estimate(kA), std::chrono::microseconds(300));
  request(400);
  EXPECT_EQ(m.latency_estimate(kA), std::chrono::microseconds(400));
  request(9'000);  // a second one within the last 8: the path itself is slow
  EXPECT_EQ(m.latency_estimate(kA), std::chrono::microseconds(9'000));
  for (int i = 0; i < 8; ++i) request(300);  // both left the window
  EXPECT_EQ(m.latency_estimate(kA), std::chrono::microseconds(300));
}

TEST(MasterCoreTest, RecordsOfAFrameArriveInTheNextReadyAndMakeItsClusterRecord) {
  const auto c = make_config(2, 60.0, 1.0);
  auto m = started_pair(c);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(1200));
  NodeFrameRecord ra;
  ra.frame = FrameNumber{0};
  ra.retrace = 1;
  ra.t_present_true_ns = 16'666'666;
  ra.t_swap_received_true_ns = 1'300'000;
  NodeFrameRecord rb = ra;
  rb.t_present_true_ns = 16'676'666;  // 10 us later
  rb.t_swap_received_true_ns = 1'350'000;
  auto out = m.on_message(kA, msg::Ready{FrameNumber{1}, {ra}}, at_us(18'000));
  EXPECT_EQ(out.frames.size(), 1u);
  EXPECT_TRUE(out.cluster.empty());  // kB's record is still on its way
  out = m.on_message(kB, msg::Ready{FrameNumber{1}, {rb}}, at_us(18'100));
  ASSERT_EQ(out.cluster.size(), 1u);
  const auto& cr = out.cluster[0];
  EXPECT_EQ(cr.frame, FrameNumber{0});
  EXPECT_NEAR(cr.swap_skew_us, 10.0, 1e-9);
  EXPECT_FALSE(cr.split);
  ASSERT_TRUE(cr.barrier_latency_us.has_value());
  EXPECT_NEAR(*cr.barrier_latency_us, 150.0, 1e-9);  // last Ready 1.2 ms -> last Swap 1.35 ms
  EXPECT_EQ(out.frames[0].node, kB);  // a node speaks only for itself
}

TEST(MasterCoreTest, BarrierTimeoutDropsTheLateNodeAndWakesAtTheDeadline) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.barrier_timeout_ms = 100;
  auto m = started_pair(c);  // frame 0 opened at 200 us
  const auto out = m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  ASSERT_TRUE(out.wake_at.has_value());
  EXPECT_EQ(*out.wake_at, at_us(100'200));
  EXPECT_TRUE(m.on_tick(at_us(100'199)).send.empty());
  const auto late = m.on_tick(at_us(100'200));
  const auto swaps = sent<msg::Swap>(late);
  ASSERT_EQ(swaps.size(), 1u);
  EXPECT_EQ(swaps[0].first, kA);
  EXPECT_EQ(m.node_state(kB), MasterNodeState::kDropped);
  EXPECT_TRUE(std::any_of(late.events.begin(), late.events.end(),
                          [](const Event& e) { return e.kind == "dropped" && e.node == kB; }));
  // Its late Ready still gets that frame's Swap, and it is back at the next boundary.
  const auto back = m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(150'000));
  ASSERT_EQ(sent<msg::Swap>(back).size(), 1u);
  EXPECT_EQ(m.node_state(kB), MasterNodeState::kAdmitted);
}

// Frame 0 released with both nodes; frame 1's barrier drops kB (timeout
// 100 ms from its opening at 1.2 ms). kA's record of frame 0 is in; kB's, which
// would ride in its Ready for frame 1, is not.
MasterCore pair_with_b_dropped(const config::Config& c, NodeFrameRecord ra) {
  auto m = started_pair(c);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(1200));
  m.on_message(kA, msg::Ready{FrameNumber{1}, {ra}}, at_us(18'000));
  const auto drop = m.on_tick(at_us(101'200));
  EXPECT_EQ(m.node_state(kB), MasterNodeState::kDropped);
  EXPECT_TRUE(drop.cluster.empty());  // frame 0 waits for kB's record
  return m;
}

NodeFrameRecord record_of_frame0(std::int64_t retrace, std::int64_t t_present_ns) {
  NodeFrameRecord r;
  r.frame = FrameNumber{0};
  r.retrace = retrace;
  r.t_present_true_ns = t_present_ns;
  r.t_swap_received_true_ns = 1'300'000;
  return r;
}

TEST(MasterCoreTest, ADroppedNodesLateRecordStillCountsInItsFramesClusterRecord) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.barrier_timeout_ms = 100;
  auto m = pair_with_b_dropped(c, record_of_frame0(1, 16'666'666));
  EXPECT_TRUE(m.on_tick(at_us(120'000)).cluster.empty());
  // The slow node presented frame 0 a retrace late: a split the row must show.
  const auto out =
      m.on_message(kB, msg::Ready{FrameNumber{1}, {record_of_frame0(2, 33'333'333)}}, at_us(150'000));
  ASSERT_EQ(out.cluster.size(), 1u);
  EXPECT_EQ(out.cluster[0].frame, FrameNumber{0});
  EXPECT_TRUE(out.cluster[0].split);
}

TEST(MasterCoreTest, AFramesClusterRecordWaitsForADroppedNodeOnlyForALimitedTime) {
  auto c = make_config(2, 60.0, 1.0);
  c.sync.barrier_timeout_ms = 100;
  auto m = pair_with_b_dropped(c, record_of_frame0(1, 16'666'666));
  const TimePoint dropped = at_us(101'200);
  const auto waiting = m.on_tick(dropped + MasterCore::kDroppedRecordWait - std::chrono::microseconds(1));
  EXPECT_TRUE(waiting.cluster.empty());
  ASSERT_TRUE(waiting.wake_at.has_value());  // asks to be woken when the wait ends
  EXPECT_LE(*waiting.wake_at, dropped + MasterCore::kDroppedRecordWait);
  const auto out = m.on_tick(dropped + MasterCore::kDroppedRecordWait);
  ASSERT_EQ(out.cluster.size(), 1u);
  EXPECT_EQ(out.cluster[0].frame, FrameNumber{0});
  EXPECT_FALSE(out.cluster[0].split);  // only kA's record
}

TEST(MasterCoreTest, DisconnectLeavesTheBarrierAtOnce) {
  const auto c = make_config(2, 60.0, 1.0);
  auto m = started_pair(c);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  const auto out = m.on_disconnected(kB, at_us(2000));
  EXPECT_EQ(sent<msg::Swap>(out).size(), 1u);
  EXPECT_EQ(m.node_state(kB), MasterNodeState::kAbsent);
  EXPECT_EQ(out.status.size(), 1u);
}

TEST(MasterCoreTest, AfterTheFrameLimitTheDrainFrameIsAnsweredWithQuit) {
  const auto c = make_config(2, 60.0, 1.0);
  MasterOptions o;
  o.frame_limit = 1;
  auto m = started_pair(c, o);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(1100));
  m.on_message(kA, msg::Ready{FrameNumber{1}, {}}, at_us(20'000));
  const auto out = m.on_message(kB, msg::Ready{FrameNumber{1}, {}}, at_us(20'100));
  EXPECT_TRUE(out.finished);
  EXPECT_TRUE(sent<msg::Swap>(out).empty());
  EXPECT_EQ(sent<msg::Quit>(out).size(), 2u);
  EXPECT_EQ(out.disconnect.size(), 2u);
  EXPECT_EQ(m.frames_released(), 1);
}

}  // namespace
}  // namespace wallsync::sync

namespace wallsync::sync {
namespace {

TEST(MasterCoreTest, StartTimeoutStartsWithTheLockedNodesAndNamesTheOthers) {
  const auto c = sim::testing::make_config(2, 60.0, 1.0);
  MasterOptions o;
  o.start_timeout = std::chrono::seconds(10);
  MasterCore m(c, o);
  m.on_joined(NodeId{0}, from_ns(0));
  m.on_joined(NodeId{1}, from_ns(0));
  msg::GenlockReport locked;
  locked.state = static_cast<std::uint8_t>(GenlockState::kLocked);
  const auto first = m.on_message(NodeId{0}, locked, from_ns(1'000'000));
  ASSERT_TRUE(first.wake_at.has_value());
  EXPECT_EQ(*first.wake_at, from_ns(10'000'000'000));
  EXPECT_FALSE(m.started());
  const auto out = m.on_tick(from_ns(10'000'000'000));
  EXPECT_TRUE(m.started());
  ASSERT_EQ(out.send.size(), 1u);
  EXPECT_EQ(out.send[0].to, NodeId{0});
  ASSERT_EQ(out.events.size(), 1u);
  EXPECT_EQ(out.events[0].kind, "not_ready");
  EXPECT_EQ(out.events[0].node, NodeId{1});
}

}  // namespace
}  // namespace wallsync::sync
