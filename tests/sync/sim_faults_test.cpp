// Scripted faults in the simulator: late-node policies, crash and restart, clock steps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "sim_test_util.h"
#include "sync/sim/simulator.h"

namespace wallsync::sync::sim {
namespace {

using testing::make_config;

config::Config three_nodes(config::LatePolicy policy) {
  auto c = make_config(3, 60.0, 3.0);
  c.sync.late_policy = policy;
  c.sync.barrier_timeout_ms = 100;
  c.nodes[1].display_phase_ms = 5.0;
  c.nodes[2].clock_offset_ms = 300.0;
  c.nodes[2].clock_drift_ppm = 80.0;
  c.simulation.link_jitter_us = 30.0;
  return c;
}

config::FaultConfig fault(config::FaultKind kind, std::uint32_t node, double at_s, double duration_s,
                          double step_ms = 0.0) {
  config::FaultConfig f;
  f.kind = kind;
  f.node = config::NodeId{node};
  f.at_s = at_s;
  f.duration_s = duration_s;
  f.step_ms = step_ms;
  return f;
}

RecordCollector run(const config::Config& c, SimOptions o, SimResult* result = nullptr) {
  RecordCollector rc;
  Simulator sim(c, o);
  const SimResult r = sim.run(rc);
  if (result) *result = r;
  return rc;
}

std::set<std::int64_t> frames_of(const RecordCollector& rc, std::uint32_t node) {
  std::set<std::int64_t> out;
  for (const auto& f : rc.frames)
    if (f.node.value == node) out.insert(f.frame.value);
  return out;
}

std::vector<Event> events_of(const RecordCollector& rc, const std::string& kind) {
  std::vector<Event> out;
  for (const auto& e : rc.events)
    if (e.kind == kind) out.push_back(e);
  return out;
}

double max_gap_ms(const RecordCollector& rc, std::uint32_t node) {
  double gap = 0;
  for (const auto& f : rc.frames)
    if (f.node.value == node && !std::isnan(f.ms_between_presents)) gap = std::max(gap, f.ms_between_presents);
  return gap;
}

TEST(SimulatorFaultsTest, DropPolicyDropsANodeThatNeverAnswersAndTheOthersKeepPresenting) {
  auto c = three_nodes(config::LatePolicy::kDrop);
  c.simulation.faults = {fault(config::FaultKind::kStall, 2, 3.0, 1e6)};
  SimOptions o;
  o.frames = 600;
  SimResult r;
  const auto rc = run(c, o, &r);
  EXPECT_TRUE(r.finished);
  EXPECT_EQ(frames_of(rc, 0).size(), 600u);
  EXPECT_EQ(frames_of(rc, 1).size(), 600u);
  EXPECT_LT(frames_of(rc, 2).size(), 300u);
  const auto dropped = events_of(rc, "dropped");
  ASSERT_EQ(dropped.size(), 1u);
  EXPECT_EQ(dropped[0].node, config::NodeId{2});
  EXPECT_TRUE(std::any_of(rc.statuses.begin(), rc.statuses.end(), [](const auto& s) {
    return s.node == config::NodeId{2} && s.status == "dropped";
  }));
  // One frame waited for the timeout; none waited longer.
  EXPECT_GT(max_gap_ms(rc, 0), 90.0);
  EXPECT_LT(max_gap_ms(rc, 0), 140.0);
  const auto late_frames = std::count_if(rc.cluster.begin(), rc.cluster.end(),
                                         [](const ClusterFrameRecord& cr) { return !cr.late_nodes.empty(); });
  EXPECT_EQ(late_frames, 1);
}

TEST(SimulatorFaultsTest, WaitPolicyHoldsTheWallUntilTheStalledNodeIsBack) {
  auto c = three_nodes(config::LatePolicy::kWait);
  c.simulation.faults = {fault(config::FaultKind::kStall, 2, 3.0, 2.0)};
  SimOptions o;
  o.frames = 600;
  const auto rc = run(c, o);
  for (std::uint32_t n = 0; n < 3; ++n) EXPECT_EQ(frames_of(rc, n).size(), 600u) << n;
  EXPECT_TRUE(events_of(rc, "dropped").empty());
  EXPECT_FALSE(events_of(rc, "late").empty());
  // Everyone stood still for the stall.
  EXPECT_GT(max_gap_ms(rc, 0), 1800.0);
  EXPECT_GT(max_gap_ms(rc, 1), 1800.0);
}

TEST(SimulatorFaultsTest, StopPolicyEndsTheRunWithAClearEvent) {
  auto c = three_nodes(config::LatePolicy::kStop);
  c.simulation.faults = {fault(config::FaultKind::kStall, 1, 3.0, 1e6)};
  SimOptions o;
  o.frames = 600;
  SimResult r;
  const auto rc = run(c, o, &r);
  EXPECT_TRUE(r.finished);
  EXPECT_LT(frames_of(rc, 0).size(), 300u);
  const auto stopped = events_of(rc, "stopped");
  ASSERT_EQ(stopped.size(), 1u);
  EXPECT_NE(stopped[0].detail.find("n1"), std::string::npos) << stopped[0].detail;
  EXPECT_LT(to_ns(r.end_true), 6'000'000'000);
}

TEST(SimulatorFaultsTest, CrashedNodeThatRestartsRejoinsAndPresentsAgain) {
  auto c = three_nodes(config::LatePolicy::kDrop);
  c.simulation.faults = {fault(config::FaultKind::kRestart, 1, 3.0, 2.0)};
  SimOptions o;
  o.frames = 900;
  SimResult r;
  const auto rc = run(c, o, &r);
  EXPECT_TRUE(r.finished);
  // The others never missed a frame: a disconnect leaves the barrier at once.
  EXPECT_EQ(frames_of(rc, 0).size(), 900u);
  EXPECT_EQ(frames_of(rc, 2).size(), 900u);
  EXPECT_LT(max_gap_ms(rc, 0), 40.0);
  ASSERT_EQ(events_of(rc, "crashed").size(), 1u);
  ASSERT_EQ(events_of(rc, "restarted").size(), 1u);
  const auto rejoined = events_of(rc, "rejoined");
  ASSERT_EQ(rejoined.size(), 1u);
  EXPECT_EQ(rejoined[0].node, config::NodeId{1});
  const auto f1 = frames_of(rc, 1);
  ASSERT_FALSE(f1.empty());
  EXPECT_GE(*f1.rbegin(), 890);  // presenting again until the end
  EXPECT_GT(std::count_if(f1.begin(), f1.end(), [&](std::int64_t f) { return f >= rejoined[0].frame.value; }), 300);
  // Frames after the rejoin were presented by all three, on one retrace.
  for (const auto& cr : rc.cluster) {
    if (cr.frame.value > rejoined[0].frame.value) {
      EXPECT_EQ(cr.nodes_presented, 3u) << cr.frame.value;
      EXPECT_FALSE(cr.split) << cr.frame.value;
    }
  }
}

TEST(SimulatorFaultsTest, AClockStepOf10msIsRecoveredByClockSyncAndGenlock) {
  auto c = three_nodes(config::LatePolicy::kDrop);
  c.simulation.faults = {fault(config::FaultKind::kClockStep, 2, 5.0, 0.0, 10.0)};
  SimOptions o;
  o.seconds = 20.0;
  const auto rc = run(c, o);
  ASSERT_EQ(events_of(rc, "clock_step").size(), 1u);
  std::map<std::int64_t, std::int64_t> t_of;  // frame -> true present (node 0)
  for (const auto& f : rc.frames)
    if (f.node.value == 0) t_of[f.frame.value] = f.t_present_true_ns;
  std::size_t checked = 0;
  for (const auto& cr : rc.cluster) {
    const auto it = t_of.find(cr.frame.value);
    if (it == t_of.end() || it->second < 12'000'000'000) continue;
    ++checked;
    EXPECT_FALSE(cr.split) << cr.frame.value;
    EXPECT_LT(cr.swap_skew_us, 500.0) << cr.frame.value;
  }
  EXPECT_GT(checked, 300u);
  for (const auto& t : rc.timing) {
    if (t.node.value == 2 && t.t_s > 12.0) {
      EXPECT_LT(std::abs(t.clock_offset_error_us), 200.0) << t.t_s;
      EXPECT_LT(std::abs(t.genlock_phase_error_us), 300.0) << t.t_s;
    }
  }
}

}  // namespace
}  // namespace wallsync::sync::sim
