#include "sync/sim/simulator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "sim_test_util.h"

namespace wallsync::sync::sim {
namespace {

using testing::make_config;

RecordCollector run(const config::Config& c, SimOptions o, SimResult* result = nullptr) {
  RecordCollector rc;
  Simulator sim(c, o);
  const SimResult r = sim.run(rc);
  if (result) *result = r;
  return rc;
}

double mean_of(const std::vector<NodeFrameRecord>& rs, double NodeFrameRecord::*field, std::size_t skip) {
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = skip; i < rs.size(); ++i) {
    sum += rs[i].*field;
    ++n;
  }
  return n ? sum / static_cast<double>(n) : 0.0;
}

// S seconds at R Hz are S·R frames (they were S·R + 1: frame S·R opens a
// little before S), and S·R/2 on a wall that a slow node holds to half rate.
TEST(SimulatorTest, ARunOfSSecondsShowsTheFramesOfSSeconds) {
  for (const bool swaplock : {true, false}) {
    for (const auto& [render_ms, per_second] : {std::pair{2.0, 60u}, std::pair{22.0, 30u}}) {
      for (const double seconds : {0.5, 1.0, 3.0}) {
        SimOptions o;
        o.seconds = seconds;
        auto c = make_config(2, 60.0, render_ms);
        c.sync.swaplock = swaplock;
        const auto rc = run(c, o);
        EXPECT_EQ(rc.cluster.size(), static_cast<std::size_t>(seconds * per_second))
            << "swaplock " << swaplock << ", " << render_ms << " ms render, " << seconds << " s";
      }
    }
  }
}

TEST(SimulatorTest, VsyncQuantizationPresentsEveryOtherRefreshAt60HzWith22msRender) {
  auto c = make_config(1, 60.0, 22.0);
  SimOptions o;
  o.frames = 120;
  SimResult r;
  const auto rc = run(c, o, &r);
  EXPECT_TRUE(r.finished);
  ASSERT_EQ(rc.frames.size(), 120u);
  const double period_ms = 1000.0 / 60.0;
  for (std::size_t i = 1; i < rc.frames.size(); ++i) {
    const auto& f = rc.frames[i];
    EXPECT_NEAR(f.ms_between_presents, 2.0 * period_ms, 0.05) << "frame " << i;
    EXPECT_EQ(f.retrace - rc.frames[i - 1].retrace, 2) << "frame " << i;
    EXPECT_EQ(f.missed_retraces, 0);
  }
  // 2·16.667 − 22 = 11.33 ms from render end to the retrace, less the barrier round trip.
  const double vsync = mean_of(rc.frames, &NodeFrameRecord::ms_vsync_wait, 1);
  EXPECT_NEAR(vsync, 2.0 * period_ms - 22.0, 0.3);
  EXPECT_NEAR(mean_of(rc.frames, &NodeFrameRecord::ms_render, 0), 22.0, 1e-6);
  EXPECT_LT(mean_of(rc.frames, &NodeFrameRecord::ms_barrier_wait, 0), 0.3);
}

}  // namespace
}  // namespace wallsync::sync::sim

namespace wallsync::sync::sim {
namespace {

using testing::make_config;

// Two nodes whose displays drift apart by 200 ppm, starting in phase.
config::Config drifting_pair(bool genlock) {
  auto c = make_config(2, 60.0, 4.0);
  // Both start 8 ms after the house retrace, well clear of its boundary.
  c.nodes[0].display_phase_ms = 8.0;
  c.nodes[1].display_phase_ms = 8.0;
  c.nodes[0].display_drift_ppm = -100.0;
  c.nodes[1].display_drift_ppm = 100.0;
  c.nodes[0].clock_drift_ppm = 20.0;
  c.nodes[1].clock_drift_ppm = 20.0;
  c.nodes[1].clock_offset_ms = 1000.0;  // 60 periods: same phase
  c.sync.genlock = genlock;
  c.simulation.link_jitter_us = 20.0;
  return c;
}

// Mean swap skew of the cluster records presented in [from_s, to_s) of run time.
double mean_skew_us(const RecordCollector& rc, double from_s, double to_s) {
  std::map<std::int64_t, std::int64_t> present_ns;  // frame -> true present of node 0
  for (const auto& f : rc.frames)
    if (f.node.value == 0) present_ns[f.frame.value] = f.t_present_true_ns;
  double sum = 0;
  int n = 0;
  for (const auto& c : rc.cluster) {
    const auto it = present_ns.find(c.frame.value);
    if (it == present_ns.end()) continue;
    const double t = static_cast<double>(it->second) * 1e-9;
    if (t >= from_s && t < to_s) {
      sum += c.swap_skew_us;
      ++n;
    }
  }
  return n ? sum / n : -1.0;
}

TEST(SimulatorTest, WithoutGenlockSwapSkewGrowsWithDisplayDrift) {
  SimOptions o;
  o.seconds = 30.0;
  const auto off = run(drifting_pair(false), o);
  // 200 ppm of relative drift opens the phase gap by 0.2 ms per second.
  const double early = mean_skew_us(off, 0.0, 5.0);
  const double late = mean_skew_us(off, 25.0, 30.0);
  ASSERT_GE(early, 0.0);
  EXPECT_GT(late, early + 3000.0);
  EXPECT_GT(late, 4000.0);
  std::size_t splits = 0;
  for (const auto& c : off.cluster) splits += c.split ? 1 : 0;
  EXPECT_GT(splits, 0u);

  // The same wall with genlock holds the skew to clock-sync noise.
  const auto on = run(drifting_pair(true), o);
  EXPECT_LT(mean_skew_us(on, 25.0, 30.0), 100.0);
  for (const auto& c : on.cluster) EXPECT_FALSE(c.split) << "frame " << c.frame.value;
}

TEST(SimulatorTest, WithoutGenlockEveryNodeStillPresentsOnEveryRetrace) {
  // Free displays flip on their next retrace after the Swap. They used to wait
  // for the first one after the house's target: up to a period more, which
  // made the next Ready miss its target, so the wall showed every other retrace.
  for (const double phase_ms : {0.0, 8.0, 16.0}) {
    auto c = make_config(2, 60.0, 1.0);
    c.sync.genlock = false;
    c.nodes[0].display_phase_ms = 0.0;
    c.nodes[1].display_phase_ms = phase_ms;
    SimOptions o;
    o.frames = 120;
    const auto rc = run(c, o);
    ASSERT_EQ(rc.frames.size(), 240u) << "phase " << phase_ms;
    for (const auto& f : rc.frames) {
      if (f.frame.value == 0) continue;
      EXPECT_NEAR(f.ms_between_presents, 1000.0 / 60.0, 0.05)
          << "phase " << phase_ms << " node " << f.node.value << " frame " << f.frame.value;
      EXPECT_EQ(f.missed_retraces, 0);
    }
  }
}

TEST(SimulatorTest, WithoutSwaplockNodesPresentDifferentFramesAndTheReportSaysSo) {
  auto c = make_config(2, 60.0, 5.0);
  c.nodes[1].render_ms = 20.0;  // this one manages only every other retrace
  c.sync.swaplock = false;
  SimOptions o;
  o.seconds = 5.0;
  const auto rc = run(c, o);
  // The fast node gets further: at the end the two show different frames.
  std::int64_t last[2] = {-1, -1};
  for (const auto& f : rc.frames) last[f.node.value] = std::max(last[f.node.value], f.frame.value);
  EXPECT_GT(last[0], last[1] + 100);
  // On one retrace the nodes showed different frames.
  std::map<std::int64_t, std::int64_t> frame_on_retrace;  // node 0: retrace -> frame
  for (const auto& f : rc.frames)
    if (f.node.value == 0) frame_on_retrace[f.retrace] = f.frame.value;
  std::size_t different = 0;
  for (const auto& f : rc.frames) {
    if (f.node.value != 1) continue;
    const auto it = frame_on_retrace.find(f.retrace);
    if (it != frame_on_retrace.end() && it->second != f.frame.value) ++different;
  }
  EXPECT_GT(different, 100u);
  const auto has = [&](const std::string& kind) {
    return std::any_of(rc.events.begin(), rc.events.end(), [&](const Event& e) { return e.kind == kind; });
  };
  EXPECT_TRUE(has("swaplock_off"));
  EXPECT_TRUE(has("frames_diverged"));
  for (const auto& cr : rc.cluster) EXPECT_FALSE(cr.barrier_latency_us.has_value());
}

config::Config noisy_wall(std::size_t nodes) {
  auto c = make_config(2, 60.0, 4.0);
  c.nodes[0].clock_offset_ms = -800.0;
  c.nodes[1].clock_offset_ms = 900.0;
  c.nodes[0].clock_drift_ppm = -150.0;
  c.nodes[1].clock_drift_ppm = 150.0;
  c.nodes[0].display_drift_ppm = -400.0;
  c.nodes[1].display_drift_ppm = 400.0;
  c.nodes[0].display_phase_ms = 0.0;
  c.nodes[1].display_phase_ms = 16.0;
  c.nodes[1].render_ms = 9.0;
  c.nodes[0].render_jitter_ms = 0.5;
  c.nodes[1].render_jitter_ms = 2.0;
  c.simulation.link_jitter_us = 200.0;
  c.simulation.spike_probability = 0.001;
  c.simulation.spike_ms = 3.0;
  return scale_config(c, nodes, 11);
}

// NaN ("does not apply") never equals itself; compare it as a value here.
std::vector<NodeFrameRecord> comparable(std::vector<NodeFrameRecord> rs) {
  for (auto& r : rs)
    if (std::isnan(r.ms_between_presents)) r.ms_between_presents = -1.0;
  return rs;
}

TEST(SimulatorTest, SameSeedGivesIdenticalRecordsAndAnotherSeedDoesNot) {
  SimOptions o;
  o.seconds = 4.0;
  o.seed = 5;
  const auto a = run(noisy_wall(4), o);
  const auto b = run(noisy_wall(4), o);
  ASSERT_FALSE(a.frames.empty());
  EXPECT_TRUE(comparable(a.frames) == comparable(b.frames));
  EXPECT_TRUE(a.cluster == b.cluster);
  EXPECT_TRUE(a.timing == b.timing);
  EXPECT_TRUE(a.events == b.events);
  o.seed = 6;
  const auto c = run(noisy_wall(4), o);
  EXPECT_FALSE(comparable(a.frames) == comparable(c.frames));
}

TEST(SimulatorTest, ScaledWallHasGeneratedNodesWithDrawnParametersInTheConfigRanges) {
  const auto c = noisy_wall(32);
  ASSERT_EQ(c.nodes.size(), 32u);
  ASSERT_EQ(c.wall.tiles.size(), 32u);
  EXPECT_EQ(c.nodes[7].name, "node007");
  EXPECT_EQ(c.tile(c.nodes[7].tiles.at(0)).name, "r0c7");
  bool differ = false;
  for (const auto& n : c.nodes) {
    EXPECT_GE(n.display_drift_ppm, -400.0);
    EXPECT_LE(n.display_drift_ppm, 400.0);
    EXPECT_GE(n.render_ms, 4.0);
    EXPECT_LE(n.render_ms, 9.0);
    differ = differ || n.clock_drift_ppm != c.nodes[0].clock_drift_ppm;
  }
  EXPECT_TRUE(differ);
}

TEST(SimulatorTest, TreeTopologyPresentsEveryFrameOnOneRetraceWithLowerLatencyAtScale) {
  SimOptions o;
  o.frames = 120;
  o.nodes = 256;
  // A quiet LAN: 10 us of jitter, no spikes, so hop count and serialisation dominate.
  auto quiet = noisy_wall(2);
  quiet.simulation.link_jitter_us = 10.0;
  quiet.simulation.spike_probability = 0.0;
  const auto central = run(quiet, o);
  o.topology = Topology::kTree;
  o.tree_fanout = 8;
  const auto tree = run(quiet, o);
  ASSERT_EQ(tree.cluster.size(), 120u);
  std::vector<double> central_us, tree_us;
  for (const auto& c : tree.cluster) {
    EXPECT_EQ(c.nodes_presented, 256u);
    EXPECT_FALSE(c.split) << c.frame.value;
    ASSERT_TRUE(c.barrier_latency_us.has_value());
    tree_us.push_back(*c.barrier_latency_us);
  }
  for (const auto& c : central.cluster) central_us.push_back(c.barrier_latency_us.value_or(0.0));
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  };
  // 256 serialised Swaps at the master versus 8 per tree vertex (medians: spikes aside).
  EXPECT_LT(median(tree_us), median(central_us));
}

// Issue 3: swaplock + genlock, 16 nodes, 10 simulated minutes: no split swap
// once genlock has locked (the master admits nodes only when locked).
TEST(SimulatorTest, SixteenNodesTenMinutesGenlockedHaveNoSplitSwaps) {
  SimOptions o;
  o.seconds = 600.0;
  SimResult r;
  const auto rc = run(noisy_wall(16), o, &r);
  EXPECT_TRUE(r.finished);
  ASSERT_GT(rc.cluster.size(), 30000u);  // 60 Hz minus spikes' occasional missed retrace
  std::size_t splits = 0;
  double max_skew = 0;
  for (const auto& c : rc.cluster) {
    splits += c.split ? 1 : 0;
    max_skew = std::max(max_skew, c.swap_skew_us);
    EXPECT_EQ(c.nodes_presented, 16u);
  }
  EXPECT_EQ(splits, 0u);
  EXPECT_LT(max_skew, 1000.0);
  for (const auto& t : rc.timing) {
    if (t.t_s > 30.0) {
      EXPECT_EQ(t.genlock_state, GenlockState::kLocked) << t.t_s;
    }
  }
}

}  // namespace
}  // namespace wallsync::sync::sim
