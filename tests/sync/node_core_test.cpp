#include "sync/node_core.h"

#include <gtest/gtest.h>

#include <cmath>
#include <optional>

#include "sim_test_util.h"
#include "sync/clock_sync.h"
#include "sync/retrace_clock.h"

namespace wallsync::sync {
namespace {

using config::NodeId;
using sim::testing::make_config;

constexpr NodeId kSelf{0};
const std::int64_t kPeriodNs = 16'666'666;

TimePoint at_us(std::int64_t us) { return from_ns(us * 1000); }

template <typename T>
std::vector<T> sent(const NodeOutput& out) {
  std::vector<T> v;
  for (const auto& m : out.send)
    if (const auto* x = std::get_if<T>(&m)) v.push_back(*x);
  return v;
}

msg::Welcome welcome() {
  msg::Welcome w;
  w.node_id = kSelf;
  w.house_epoch_ns = 0;
  w.house_period_fs = 16'666'666'666'667;
  return w;
}

// Joins and runs clock sync against a master whose clock equals the node's
// (50 us each way) until the core reports itself ready. Returns the local time.
TimePoint join(NodeCore& core, TimePoint t) {
  core.on_message(welcome(), t);
  for (int i = 0; i < 200 && core.phase() != NodePhase::kRunning; ++i) {
    t += std::chrono::milliseconds(250);
    const auto out = core.on_wake(t);
    for (const auto& req : sent<msg::TimeRequest>(out)) {
      const std::int64_t t2 = req.t1_ns + 50'000;
      core.on_message(msg::TimeResponse{req.t1_ns, t2, t2}, t + std::chrono::microseconds(100));
    }
  }
  return t + std::chrono::microseconds(100);
}

TEST(NodeCoreTest, HelloNamesTheNodeItsTilesAndTheCluster) {
  const auto c = make_config(2, 60.0, 1.0);
  NodeCore core(c, NodeId{1});
  const auto h = core.hello();
  EXPECT_EQ(h.node_name, "n1");
  EXPECT_EQ(h.cluster, "test");
  EXPECT_EQ(h.tiles, (std::vector<std::string>{"r0c1"}));
  EXPECT_EQ(h.protocol_version, kProtocolVersion);
}

TEST(NodeCoreTest, WelcomeStartsClockSyncAtTheConfiguredInterval) {
  auto c = make_config(1, 60.0, 1.0);
  c.sync.clock_sync_interval_ms = 250;
  NodeCore core(c, kSelf);
  const auto out = core.on_message(welcome(), at_us(1000));
  const auto req = sent<msg::TimeRequest>(out);
  ASSERT_EQ(req.size(), 1u);
  EXPECT_EQ(req[0].t1_ns, 1'000'000);
  ASSERT_TRUE(out.wake_at.has_value());
  EXPECT_EQ(*out.wake_at, at_us(251'000));
  EXPECT_EQ(core.phase(), NodePhase::kSyncing);
  EXPECT_TRUE(sent<msg::TimeRequest>(core.on_wake(at_us(250'999))).empty());
  EXPECT_EQ(sent<msg::TimeRequest>(core.on_wake(at_us(251'000))).size(), 1u);
}

TEST(NodeCoreTest, GenlockSteersAnOffPhaseDisplayOntoTheHouseSyncAndReportsLocked) {
  auto c = make_config(1, 60.0, 1.0);
  c.nodes[0].display_phase_ms = 7.0;  // far off the house retraces
  c.nodes[0].display_drift_ppm = 300.0;
  NodeCore core(c, kSelf);
  const TimePoint t = join(core, at_us(0));
  ASSERT_EQ(core.phase(), NodePhase::kRunning);
  EXPECT_EQ(core.genlock_state(), static_cast<std::uint8_t>(GenlockState::kLocked));
  const TimePoint r = core.nearest_retrace(t);
  const std::int64_t phase = to_ns(r) - to_ns(core.house().time_of(core.house().nearest_index(r)));
  EXPECT_LT(std::abs(phase), 200'000) << phase;  // within the lock threshold
}

// A genlocked node: its retraces are the house's (genlock off: FreeDisplay below).
struct Flow {
  config::Config config = make_config(1, 60.0, 5.0);
  Flow() { config.sync.genlock = true; }
};

TEST(NodeCoreTest, FrameFlowRendersSendsReadyAndPresentsOnTheTargetRetrace) {
  Flow f;
  NodeCore core(f.config, kSelf);
  TimePoint t = join(core, at_us(0));
  ASSERT_EQ(core.phase(), NodePhase::kRunning);
  auto out = core.on_message(msg::FrameStart{FrameNumber{0}, 0, {}}, t);
  ASSERT_TRUE(out.render.has_value());
  EXPECT_EQ(out.render->frame, FrameNumber{0});
  const TimePoint rendered = t + std::chrono::milliseconds(5);
  out = core.on_rendered(FrameNumber{0}, rendered, 2.5);
  auto ready = sent<msg::Ready>(out);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_TRUE(ready[0].records.empty());
  // Target: a house retrace comfortably ahead.
  const std::int64_t target = core.house().index_at_or_after(rendered) + 2;
  const TimePoint swap_at = rendered + std::chrono::microseconds(200);
  out = core.on_message(msg::Swap{FrameNumber{0}, target, 0}, swap_at);
  ASSERT_TRUE(out.present.has_value());
  // Genlocked: the local retrace of the target.
  const TimePoint target_local = core.clock_sync().to_local(core.house().time_of(target));
  EXPECT_GE(out.present->at_local, target_local);
  EXPECT_LT(out.present->at_local - target_local, Duration(kPeriodNs + 1));
  const TimePoint retrace = out.present->at_local;
  // The swap is handed over just after the retrace before its own.
  // (guard plus twice what a 1000 ppm slew moves the display in a period: 33 us).
  const TimePoint opens = core.display().retrace_time(out.present->local_retrace - 1);
  EXPECT_NEAR(static_cast<double>(to_ns(out.present->submit_local - opens)),
              static_cast<double>(to_ns(NodeCore::kHandOverGuard)) + 2.0 * kPeriodNs * 1e-3, 2.0);
  const TimePoint woke = out.present->submit_local + std::chrono::microseconds(30);
  core.on_presented(FrameNumber{0}, woke, retrace + std::chrono::microseconds(40));
  EXPECT_EQ(core.frames_presented(), 1);

  // The record rides in the next Ready.
  t = retrace + std::chrono::microseconds(40);
  out = core.on_message(msg::FrameStart{FrameNumber{1}, 0, {}}, t);
  ASSERT_TRUE(out.render.has_value());
  ready = sent<msg::Ready>(core.on_rendered(FrameNumber{1}, t + std::chrono::milliseconds(5), 0.0));
  ASSERT_EQ(ready.size(), 1u);
  ASSERT_EQ(ready[0].records.size(), 1u);
  const auto& r = ready[0].records[0];
  EXPECT_EQ(r.frame, FrameNumber{0});
  EXPECT_NEAR(r.ms_render, 5.0, 1e-9);
  EXPECT_NEAR(r.ms_gpu, 2.5, 1e-9);
  EXPECT_NEAR(r.ms_barrier_wait, 0.2, 1e-9);
  EXPECT_NEAR(r.ms_vsync_wait, to_ms(retrace - swap_at), 1e-9);
  EXPECT_EQ(r.t_present_ns, to_ns(retrace));
  EXPECT_NEAR(r.wake_error_us, 30.0, 1e-9);
  EXPECT_EQ(r.missed_retraces, 0);
  EXPECT_TRUE(std::isnan(r.ms_between_presents));
}

// A Swap that arrives 100 ms into the run, its target's house retrace three
// before the one it arrives in: the present, then the record's missed_retraces.
std::int64_t misses_of_a_late_swap(const config::Config& c) {
  NodeCore core(c, kSelf);
  const TimePoint t = join(core, at_us(0));
  core.on_message(msg::FrameStart{FrameNumber{0}, 0, {}}, t);
  core.on_rendered(FrameNumber{0}, t + std::chrono::milliseconds(5), 0.0);
  const TimePoint late = t + std::chrono::milliseconds(100);
  const std::int64_t target = core.house().index_at_or_after(late) - 3;
  const auto out = core.on_message(msg::Swap{FrameNumber{0}, target, 0}, late);
  EXPECT_TRUE(out.present.has_value());
  if (!out.present) return -1;
  EXPECT_GE(out.present->at_local, late);
  core.on_presented(FrameNumber{0}, out.present->submit_local, out.present->at_local);
  core.on_message(msg::FrameStart{FrameNumber{1}, 0, {}}, out.present->at_local);
  const auto ready = sent<msg::Ready>(
      core.on_rendered(FrameNumber{1}, out.present->at_local + std::chrono::milliseconds(5), 0.0));
  EXPECT_EQ(ready.at(0).records.size(), 1u);
  return ready.at(0).records.empty() ? -1 : ready[0].records[0].missed_retraces;
}

TEST(NodeCoreTest, ASwapThatArrivesAfterItsRetracePresentsOnTheNextAndCountsTheMiss) {
  EXPECT_GE(misses_of_a_late_swap(Flow().config), 3);
}

// Genlock off, the display's retraces 16 ms after the house's: just before
// the house's next one.
config::Config free_display() {
  config::Config c = make_config(1, 60.0, 5.0);
  c.sync.genlock = false;
  c.nodes[0].display_phase_ms = 16.0;
  return c;
}

// A free display's node with frame 0 rendered; swap() sends its Swap, the
// target the house retrace 2 ms on, as a master would.
struct FreeNode {
  NodeCore core{free_display(), kSelf};
  TimePoint rendered;
  std::int64_t target = 0;
  FreeNode() {
    const TimePoint t = join(core, at_us(0));
    core.on_message(msg::FrameStart{FrameNumber{0}, 0, {}}, t);
    rendered = t + std::chrono::milliseconds(1);
    core.on_rendered(FrameNumber{0}, rendered, 0.0);
  }
  std::optional<PresentRequest> swap(TimePoint at) {
    target = core.house().index_at_or_after(at + std::chrono::milliseconds(2));
    return core.on_message(msg::Swap{FrameNumber{0}, target, 0}, at).present;
  }
};

TEST(NodeCoreTest, AFreeDisplayFlipsOnItsNextRetraceAfterTheSwapNotAfterTheTarget) {
  FreeNode n;
  const TimePoint swap_at = n.rendered + std::chrono::microseconds(100);
  const auto p = n.swap(swap_at);
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->local_retrace, n.core.display().index_at_or_after(swap_at + NodeCore::kHandOverGuard));
  // The first retrace after the target would be up to a period later.
  const TimePoint target_local = n.core.clock_sync().to_local(n.core.house().time_of(n.target));
  EXPECT_LE(p->local_retrace, n.core.display().index_at_or_after(target_local));
}

TEST(NodeCoreTest, AFreeDisplayAimsPastARetraceCloserThanTheHandOverGuard) {
  // 50 us before its next retrace a hand-over cannot make it: aiming there
  // would count a miss for every Swap that lands just before a retrace.
  FreeNode n;
  const std::int64_t next = n.core.display().index_at_or_after(n.rendered + std::chrono::milliseconds(1));
  const auto p = n.swap(n.core.display().retrace_time(next) - std::chrono::microseconds(50));
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->local_retrace, next + 1);
  EXPECT_GT(p->submit_local, n.core.display().retrace_time(next));
}

TEST(NodeCoreTest, AFreeDisplayCountsTheRetracesItsLateSwapMissedAgainstTheTarget) {
  // The target's house retrace passed 2-3 of its own retraces before the Swap.
  const std::int64_t missed = misses_of_a_late_swap(free_display());
  EXPECT_GE(missed, 2);
  EXPECT_LE(missed, 3);
}

TEST(NodeCoreTest, NextFrameWaitsForTheBackBufferUntilThePresent) {
  Flow f;
  NodeCore core(f.config, kSelf);
  TimePoint t = join(core, at_us(0));
  core.on_message(msg::FrameStart{FrameNumber{0}, 0, {}}, t);
  core.on_rendered(FrameNumber{0}, t + std::chrono::milliseconds(5), 0.0);
  const std::int64_t target = core.house().index_at_or_after(t) + 3;
  const auto swap = core.on_message(msg::Swap{FrameNumber{0}, target, 0}, t + std::chrono::milliseconds(6));
  // FrameStart 1 comes right after Swap 0: it must not render yet.
  const auto queued = core.on_message(msg::FrameStart{FrameNumber{1}, 0, {}}, t + std::chrono::milliseconds(6));
  EXPECT_FALSE(queued.render.has_value());
  const auto after = core.on_presented(FrameNumber{0}, swap.present->at_local);
  ASSERT_TRUE(after.render.has_value());
  EXPECT_EQ(after.render->frame, FrameNumber{1});
}

// Runs frame 0 to its Swap (target two house retraces ahead) and returns the request.
PresentRequest swap_frame_zero(NodeCore& core, TimePoint t, std::optional<double> ms_render = {}) {
  core.on_message(msg::FrameStart{FrameNumber{0}, 0, {}}, t);
  core.on_rendered(FrameNumber{0}, t + std::chrono::milliseconds(5), 0.0, ms_render);
  const std::int64_t target = core.house().index_at_or_after(t) + 3;
  return *core.on_message(msg::Swap{FrameNumber{0}, target, 0}, t + std::chrono::milliseconds(6))
              .present;
}

NodeFrameRecord record_of_frame_zero(NodeCore& core, TimePoint t) {
  core.on_message(msg::FrameStart{FrameNumber{1}, 0, {}}, t);
  const auto ready = sent<msg::Ready>(core.on_rendered(FrameNumber{1}, t + std::chrono::milliseconds(1), 0.0));
  return ready.at(0).records.at(0);
}

TEST(NodeCoreTest, ADisplayMovedLaterUnderTheSwapHoldsTheNextRenderUntilTheFlip) {
  const auto c = make_config(1, 60.0, 1.0);  // genlock on
  NodeCore core(c, kSelf);
  const TimePoint t = join(core, at_us(0));
  const PresentRequest p = swap_frame_zero(core, t);
  // Before the flip the master's clock seems to fall back 100 us, and the
  // servo moves the display's phase later: by less than the hand-over guard,
  // so the swap still flips on its retrace, only later.
  TimePoint now = t + std::chrono::milliseconds(7);
  for (int i = 0; i < 4 && core.display().retrace_time(p.local_retrace) == p.at_local; ++i) {
    now += std::chrono::milliseconds(2);
    const std::int64_t t1 = to_ns(now) - 100'000;
    const std::int64_t t2 = t1 + 50'000 - 100'000;
    core.on_message(msg::TimeResponse{t1, t2, t2}, now);
  }
  const TimePoint flip = core.display().retrace_time(p.local_retrace);
  ASSERT_GT(flip, p.at_local);
  ASSERT_LT(flip - p.at_local, NodeCore::kHandOverGuard);
  // FrameStart 1 is queued; the caller's flip wait ended at the old retrace.
  core.on_message(msg::FrameStart{FrameNumber{1}, 0, {}}, now);
  auto out = core.on_presented(FrameNumber{0}, p.submit_local, p.at_local);
  EXPECT_FALSE(out.render.has_value());
  ASSERT_TRUE(out.wake_at.has_value());
  EXPECT_EQ(*out.wake_at, flip);
  out = core.on_wake(flip);
  ASSERT_TRUE(out.render.has_value());
  EXPECT_EQ(out.render->frame, FrameNumber{1});
}

TEST(NodeCoreTest, AHandOverLateButBeforeTheRetraceStillFlipsOnTheTarget) {
  Flow f;
  NodeCore core(f.config, kSelf);
  const PresentRequest p = swap_frame_zero(core, join(core, at_us(0)));
  const TimePoint late = p.submit_local + std::chrono::milliseconds(16);  // the window is 16.47 ms
  ASSERT_LT(late, p.at_local);
  core.on_presented(FrameNumber{0}, late, p.at_local);
  const NodeFrameRecord r = record_of_frame_zero(core, p.at_local);
  EXPECT_EQ(r.t_present_ns, to_ns(p.at_local));
  EXPECT_EQ(r.missed_retraces, 0);
  EXPECT_NEAR(r.wake_error_us, 16000.0, 1e-6);
}

TEST(NodeCoreTest, AHandOverAfterTheRetraceSlipsToTheNextOneAndCountsIt) {
  // A free display too: it aims at its next retrace, well before the
  // target's, and a slip from it is a miss (it used to count none).
  for (const config::Config& c : {Flow().config, free_display()}) {
    SCOPED_TRACE(c.sync.genlock ? "genlock" : "free");
    NodeCore core(c, kSelf);
    const PresentRequest p = swap_frame_zero(core, join(core, at_us(0)));
    const TimePoint late = p.at_local + std::chrono::microseconds(1);
    const TimePoint after_flip = p.at_local + p.period + std::chrono::microseconds(1);
    core.on_presented(FrameNumber{0}, late, after_flip);
    const NodeFrameRecord r = record_of_frame_zero(core, after_flip);
    EXPECT_EQ(r.missed_retraces, 1);
    EXPECT_NEAR(static_cast<double>(r.t_present_ns - to_ns(p.at_local)), kPeriodNs, 1000.0);
  }
}

TEST(NodeCoreTest, AFrameAfterASlipStartsAtTheFlipAndNeverTargetsItsRetrace) {
  Flow f;
  NodeCore core(f.config, kSelf);
  const PresentRequest p = swap_frame_zero(core, join(core, at_us(0)));
  // Handed over just late: frame 0 flips one retrace after its target. A
  // caller that reports at once (before that flip) gets frame 1 at the flip.
  const TimePoint late = p.at_local + std::chrono::microseconds(1);
  core.on_presented(FrameNumber{0}, late, late);
  auto out = core.on_message(msg::FrameStart{FrameNumber{1}, 0, {}}, late);
  EXPECT_FALSE(out.render.has_value());
  const TimePoint flip = core.display().retrace_time(p.local_retrace + 1);
  ASSERT_TRUE(out.wake_at.has_value());
  EXPECT_EQ(*out.wake_at, flip);
  ASSERT_TRUE(core.on_wake(flip).render.has_value());
  core.on_rendered(FrameNumber{1}, flip + std::chrono::microseconds(10), 0.0);
  // A Swap naming the retrace frame 0 slipped onto: frame 1 must go later.
  const std::int64_t slipped_onto = core.house().nearest_index(core.clock_sync().to_master(flip));
  out = core.on_message(msg::Swap{FrameNumber{1}, slipped_onto, 0},
                        flip + std::chrono::microseconds(20));
  ASSERT_TRUE(out.present.has_value());
  EXPECT_EQ(out.present->local_retrace, p.local_retrace + 2);
}

TEST(NodeCoreTest, TheHandOverComesAfterTheRetraceBeforeTheTarget) {
  Flow f;
  NodeCore core(f.config, kSelf);
  const PresentRequest p = swap_frame_zero(core, join(core, at_us(0)));
  // Handing over before retrace target-1 would flip one retrace early.
  EXPECT_GT(p.submit_local, core.display().retrace_time(p.local_retrace - 1));
  EXPECT_LT(p.submit_local, p.at_local);
}

TEST(NodeCoreTest, TheRenderersOwnRenderTimeIsRecordedWhenGiven) {
  Flow f;
  NodeCore core(f.config, kSelf);
  const PresentRequest p = swap_frame_zero(core, join(core, at_us(0)), 3.25);
  core.on_presented(FrameNumber{0}, p.submit_local, p.at_local);
  EXPECT_NEAR(record_of_frame_zero(core, p.at_local).ms_render, 3.25, 1e-12);
}

TEST(NodeCoreTest, ALongClockSyncIntervalStillAsksTheMasterEvery250Ms) {
  auto c = make_config(1, 60.0, 1.0);
  c.sync.clock_sync_interval_ms = 5000;
  NodeCore core(c, kSelf);
  const auto out = core.on_message(welcome(), at_us(0));
  ASSERT_TRUE(out.wake_at.has_value());
  EXPECT_EQ(*out.wake_at, at_us(250'000));
  EXPECT_EQ(sent<msg::TimeRequest>(core.on_wake(at_us(250'000))).size(), 1u);
}

msg::FrameStart drain_start(std::int64_t frame) {
  msg::FrameStart fs{FrameNumber{frame}, 0, {}};
  fs.drain = true;
  return fs;
}

// `out` holds one Ready, the answer to drain `frame`, carrying the record of `last` alone.
void expect_drain_answer(const NodeOutput& out, std::int64_t frame, std::int64_t last) {
  const auto ready = sent<msg::Ready>(out);
  ASSERT_EQ(ready.size(), 1u);
  EXPECT_EQ(ready[0].frame, FrameNumber{frame});
  ASSERT_EQ(ready[0].records.size(), 1u);
  EXPECT_EQ(ready[0].records[0].frame, FrameNumber{last});
}

TEST(NodeCoreTest, ADrainFrameStartIsAnsweredAtOnceWithTheLastRecordAndNothingIsShown) {
  Flow f;
  NodeCore core(f.config, kSelf);
  const TimePoint t = join(core, at_us(0));
  const PresentRequest p = swap_frame_zero(core, t);
  core.on_presented(FrameNumber{0}, p.submit_local, p.at_local);
  const auto out = core.on_message(drain_start(1), p.at_local + std::chrono::microseconds(10));
  EXPECT_FALSE(out.render.has_value());
  EXPECT_FALSE(out.present.has_value());
  expect_drain_answer(out, 1, 0);
  EXPECT_EQ(core.frames_presented(), 1);
}

TEST(NodeCoreTest, ADrainThatComesBeforeThePresentWaitsForItsRecord) {
  Flow f;
  NodeCore core(f.config, kSelf);
  const TimePoint t = join(core, at_us(0));
  const PresentRequest p = swap_frame_zero(core, t);
  const auto early = core.on_message(drain_start(1), t + std::chrono::milliseconds(6));
  EXPECT_TRUE(sent<msg::Ready>(early).empty());
  EXPECT_FALSE(early.render.has_value());
  const auto after = core.on_presented(FrameNumber{0}, p.submit_local, p.at_local);
  EXPECT_FALSE(after.render.has_value());
  expect_drain_answer(after, 1, 0);
}

TEST(NodeCoreTest, WithSwaplockOffADrainIsNotPresentedSoEveryPresentHasARecord) {
  Flow f;
  f.config.sync.swaplock = false;
  NodeCore core(f.config, kSelf);
  TimePoint t = join(core, at_us(0));
  core.on_message(msg::FrameStart{FrameNumber{0}, 0, {}}, t);
  const auto out = core.on_rendered(FrameNumber{0}, t + std::chrono::milliseconds(5), 0.0);
  ASSERT_TRUE(out.present.has_value());
  core.on_presented(FrameNumber{0}, out.present->submit_local, out.present->at_local);
  const auto drained = core.on_message(drain_start(1), out.present->at_local);
  EXPECT_FALSE(drained.render.has_value());
  EXPECT_FALSE(drained.present.has_value());
  expect_drain_answer(drained, 1, 0);
  EXPECT_EQ(core.frames_presented(), 1);
}

TEST(NodeCoreTest, WithSwaplockOffADrainWhileRenderingIsAnsweredAtOnceAndThatFrameIsNeverShown) {
  Flow f;
  f.config.sync.swaplock = false;
  NodeCore core(f.config, kSelf);
  TimePoint t = join(core, at_us(0));
  core.on_message(msg::FrameStart{FrameNumber{0}, 0, {}}, t);
  auto out = core.on_rendered(FrameNumber{0}, t + std::chrono::milliseconds(5), 0.0);
  core.on_presented(FrameNumber{0}, out.present->submit_local, out.present->at_local);
  t = out.present->at_local;
  ASSERT_TRUE(core.on_message(msg::FrameStart{FrameNumber{1}, 0, {}}, t).render.has_value());
  const auto drained = core.on_message(drain_start(2), t + std::chrono::milliseconds(1));  // frame 1 still renders
  expect_drain_answer(drained, 2, 0);
  const auto rendered = core.on_rendered(FrameNumber{1}, t + std::chrono::milliseconds(500), 0.0);
  EXPECT_FALSE(rendered.present.has_value());
  EXPECT_TRUE(sent<msg::Ready>(rendered).empty());
  EXPECT_EQ(core.frames_presented(), 1);
}

TEST(NodeCoreTest, WithSwaplockOffADrainDuringAPresentDropsTheFrameQueuedBehindIt) {
  Flow f;
  f.config.sync.swaplock = false;
  NodeCore core(f.config, kSelf);
  const TimePoint t = join(core, at_us(0));
  core.on_message(msg::FrameStart{FrameNumber{0}, 0, {}}, t);
  const auto out = core.on_rendered(FrameNumber{0}, t + std::chrono::milliseconds(5), 0.0);
  ASSERT_TRUE(out.present.has_value());
  core.on_message(msg::FrameStart{FrameNumber{1}, 0, {}}, t + std::chrono::milliseconds(6));  // queued
  EXPECT_TRUE(sent<msg::Ready>(core.on_message(drain_start(2), t + std::chrono::milliseconds(7))).empty());
  const auto after = core.on_presented(FrameNumber{0}, out.present->submit_local, out.present->at_local);
  EXPECT_FALSE(after.render.has_value());  // frame 1 is not rendered
  expect_drain_answer(after, 2, 0);
}

TEST(NodeCoreTest, WithSwaplockOnADrainWhileRenderingIsAnsweredAtOnceAndThatFrameIsNeverShown) {
  Flow f;
  NodeCore core(f.config, kSelf);
  const TimePoint t = join(core, at_us(0));
  const PresentRequest p = swap_frame_zero(core, t);
  core.on_presented(FrameNumber{0}, p.submit_local, p.at_local);
  ASSERT_TRUE(core.on_message(msg::FrameStart{FrameNumber{1}, 0, {}}, p.at_local).render.has_value());
  expect_drain_answer(core.on_message(drain_start(2), p.at_local + std::chrono::milliseconds(1)), 2, 0);
  const auto rendered = core.on_rendered(FrameNumber{1}, p.at_local + std::chrono::milliseconds(900), 0.0);
  EXPECT_TRUE(sent<msg::Ready>(rendered).empty());
  EXPECT_EQ(core.frames_presented(), 1);
}

TEST(NodeCoreTest, WithSwaplockOnADrainBehindAQueuedFrameStartDropsIt) {
  Flow f;
  NodeCore core(f.config, kSelf);
  const TimePoint t = join(core, at_us(0));
  const PresentRequest p = swap_frame_zero(core, t);
  core.on_message(msg::FrameStart{FrameNumber{1}, 0, {}}, t + std::chrono::milliseconds(6));  // behind the present
  core.on_message(drain_start(2), t + std::chrono::milliseconds(7));                         // a stop
  const auto after = core.on_presented(FrameNumber{0}, p.submit_local, p.at_local);
  EXPECT_FALSE(after.render.has_value());
  expect_drain_answer(after, 2, 0);
}

TEST(NodeCoreTest, WithSwaplockOnADrainThatOvertakesTheSwapWaitsForThePresent) {
  Flow f;
  NodeCore core(f.config, kSelf);
  const TimePoint t = join(core, at_us(0));
  core.on_message(msg::FrameStart{FrameNumber{0}, 0, {}}, t);
  core.on_rendered(FrameNumber{0}, t + std::chrono::milliseconds(5), 0.0);
  // A relay delivered the drain before frame 0's Swap: frame 0 is still shown.
  EXPECT_TRUE(sent<msg::Ready>(core.on_message(drain_start(1), t + std::chrono::milliseconds(6))).empty());
  const std::int64_t target = core.house().index_at_or_after(t) + 3;
  const auto swap = core.on_message(msg::Swap{FrameNumber{0}, target, 0}, t + std::chrono::milliseconds(7));
  ASSERT_TRUE(swap.present.has_value());
  const auto after = core.on_presented(FrameNumber{0}, swap.present->submit_local, swap.present->at_local);
  expect_drain_answer(after, 1, 0);
}

TEST(NodeCoreTest, QuitAndRefuseEndTheNodeWithTheReason) {
  const auto c = make_config(1, 60.0, 1.0);
  NodeCore a(c, kSelf);
  const auto out = a.on_message(msg::Refuse{"unknown node 'x'"}, at_us(0));
  ASSERT_TRUE(out.quit.has_value());
  EXPECT_NE(out.quit->find("unknown node 'x'"), std::string::npos);
  EXPECT_EQ(a.phase(), NodePhase::kQuit);
  NodeCore b(c, kSelf);
  b.on_message(welcome(), at_us(0));
  const auto done = b.on_message(msg::Quit{"run complete"}, at_us(5));
  EXPECT_NE(done.quit->find("run complete"), std::string::npos);
  EXPECT_FALSE(done.quit_failed);
  // A node whose connection the master replaced did not end well.
  NodeCore d(c, kSelf);
  d.on_message(welcome(), at_us(0));
  EXPECT_TRUE(d.on_message(msg::Quit{"replaced by a new connection", true}, at_us(5)).quit_failed);
}

}  // namespace
}  // namespace wallsync::sync
