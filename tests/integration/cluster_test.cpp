// Whole clusters under `wallsync launch`: every frame presented, every node
// of a frame on one retrace, the vsync quantization of a slow node, a SIGINT-interrupted run's
// reports, garbage on the master port while the wall runs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <map>
#include <memory>
#include <set>

#include "cluster_harness.h"
#include "raw_client.h"
#include "report_reader.h"
#include "stall_probe.h"

namespace wallsync::integration {
namespace {

using namespace std::chrono_literals;

std::vector<std::string> launch_args(const std::string& config, const std::string& out,
                                     const std::vector<std::string>& extra) {
  std::vector<std::string> a = {wallsync_exe(), "launch", config, "--out", out};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

TEST(ClusterTest, FourNodesPresentEverySixtyHertzFrameOnOneScheduledRetrace) {
  TempDir dir("wallsync-four");
  ClusterSpec spec;
  spec.nodes = default_nodes(4);
  const std::string out = dir.str("out");
  StallProbe probe;
  ChildProcess launch(launch_args(write_config(dir, spec), out, {"--frames", "600"}),
                      dir.str("launch.log"));
  ASSERT_TRUE(launch.wait_for(90s)) << launch.log();
  ASSERT_EQ(launch.exit_code(), 0) << launch.log();
  probe.stop();

  const RunReport r = read_report(out);
  EXPECT_EQ(r.released.size(), 600u);
  for (const auto& n : spec.nodes) {
    EXPECT_EQ(r.missing(n.name), std::vector<std::int64_t>{}) << n.name;
    EXPECT_EQ(r.presented.at(n.name).size(), 600u) << n.name;
  }
  // The wall starts only once every node's genlock is LOCKED, so every frame
  // is "after lock": every node of every frame presents on one house retrace.
  // A node hands its swap over as soon as the retrace before the target has
  // passed, so a late wake-up alone does not slip it. What can still slip
  // one is the whole machine not running for milliseconds (a virtual CPU
  // descheduled by its host, a long non-preemptible kernel path): a frame
  // may split only where the stall probe, above every wallsync thread, saw a
  // stall of 1.5 ms or more between the frame's Swap (at most 18.7 ms before
  // its retrace) and the retrace. A Swap reaches the nodes at least the 2 ms
  // swap margin before its retrace, so shorter stalls cannot slip one. On a
  // machine that does not stall that means zero.
  std::map<std::string, const NodeSpec*> specs;
  for (const auto& n : spec.nodes) specs[n.name] = &n;
  auto mono_ns = [&](const std::map<std::string, std::string>& row) {
    const NodeSpec& n = *specs.at(row.at("node"));
    const double local = std::stod(row.at("t_present_ns"));
    return static_cast<std::int64_t>((local - n.clock_offset_ms * 1e6) /
                                     (1.0 + n.clock_drift_ppm * 1e-6));
  };
  std::map<std::int64_t, std::set<std::int64_t>> retraces;
  std::map<std::int64_t, std::int64_t> first_present;
  for (const auto& row : r.frames.rows) {
    const std::int64_t f = std::stoll(row.at("frame"));
    retraces[f].insert(std::stoll(row.at("retrace")));
    const std::int64_t t = mono_ns(row);
    auto [it, fresh] = first_present.emplace(f, t);
    if (!fresh) it->second = std::min(it->second, t);
  }
  std::vector<std::int64_t> split_frames;
  for (const auto& row : r.cluster.rows) {
    if (row.at("split") != "0") split_frames.push_back(std::stoll(row.at("frame")));
  }
  std::size_t splits_seen = 0;
  for (const auto& [f, t] : retraces) splits_seen += t.size() > 1 ? 1 : 0;
  EXPECT_EQ(splits_seen, split_frames.size());
  for (const std::int64_t f : split_frames) {
    const std::int64_t t = first_present.at(f);
    EXPECT_TRUE(probe.realtime() && probe.stalled_within(t - 20'000'000, t + 1'000'000, 1'500'000))
        << "frame " << f << " split while the machine ran without a stall"
        << (probe.realtime() ? "" : " (no real-time stall probe: no split is excused)");
  }
  EXPECT_EQ(r.summary["cluster"]["split_swaps"], split_frames.size());
  std::printf(
      "note: %zu split swaps; the stall probe (real-time: %s) saw %zu machine stalls over 1 ms\n",
      split_frames.size(), probe.realtime() ? "yes" : "no", probe.stalls().size());
  ASSERT_TRUE(r.summary.is_object());
  EXPECT_EQ(r.summary["schema"], "wallsync.summary/1");
  for (const char* metric : {"swap_skew_us", "barrier_latency_us"}) {
    const auto& m = r.summary["cluster"][metric];
    ASSERT_TRUE(m.is_object()) << metric;
    for (const char* q : {"p50", "p95", "p99", "max", "mean"}) {
      ASSERT_TRUE(m[q].is_number()) << metric << "." << q;
      EXPECT_GE(m[q].get<double>(), 0.0) << metric << "." << q;
    }
    EXPECT_GT(m["max"].get<double>(), 0.0) << metric;
  }
  for (const auto& n : spec.nodes) {
    EXPECT_EQ(r.summary["nodes"][n.name]["frames_presented"], 600) << n.name;
  }
  // The end-of-run table and the progress lines went to the terminal (log).
  const std::string log = launch.log();
  EXPECT_NE(log.find("frame "), std::string::npos);
  EXPECT_NE(log.find("nodes 4/4 up"), std::string::npos) << log;
  for (const auto& n : spec.nodes) EXPECT_NE(log.find(n.name), std::string::npos);
}

// The seed's vsync quantization case, for real: a node that needs 22 ms per
// frame at 60 Hz misses every other retrace, so it presents every 2 refreshes
// (33.3 ms, 30 Hz) and waits 2 x 16.67 - 22 = 11.3 ms for vsync each frame.
// Tolerance: the simulated render cost is a sleep, and a sleep on this loaded
// 2-core machine overruns by ~0.1 ms typically and by milliseconds rarely; the
// vsync wait absorbs the overrun one for one. Medians ignore the rare ones;
// +-1.5 ms is under a tenth of a refresh, while a wrong quantization (1 or 3
// refreshes) would move the interval by 16.7 ms and the wait by as much.
TEST(ClusterTest, NodeWith22MsRenderAt60HzPresentsAt30HzWaiting11MsForVsync) {
  TempDir dir("wallsync-30hz");
  ClusterSpec spec;
  spec.nodes = default_nodes(1);
  spec.nodes[0].render_ms = 22.0;
  spec.nodes[0].render_jitter_ms = 0.0;
  const std::string out = dir.str("out");
  // The stall probe witnesses machine stalls; its 1 kHz wake-ups also keep
  // the CPUs from idling, which on a virtual machine spares most multi-ms
  // delays in waking an idle virtual CPU.
  StallProbe probe;
  ChildProcess launch(launch_args(write_config(dir, spec), out, {"--frames", "150"}),
                      dir.str("launch.log"));
  ASSERT_TRUE(launch.wait_for(60s)) << launch.log();
  ASSERT_EQ(launch.exit_code(), 0) << launch.log();
  probe.stop();

  const RunReport r = read_report(out);
  const double period_ms = 1000.0 / 60.0;
  const auto between = r.column("n0", "ms_between_presents");
  const auto vsync = r.column("n0", "ms_vsync_wait");
  ASSERT_GE(between.size(), 140u);
  // Medians: a noisy machine moves single frames, not the typical one. The
  // 1 ms tolerance is a few times the wake-up error of a node woken at
  // real-time priority here (tens to hundreds of µs). The vsync wait (Swap
  // received → present) also absorbs the normal-priority steps of the cycle
  // (after a render, before its Ready), which a heavily loaded 2-CPU machine
  // (load 9) stretched by up to 2.7 ms; 4 ms still tells 11.3 ms from any
  // other quantisation, which moves it by a whole 16.7 ms refresh.
  EXPECT_NEAR(median(between), 2 * period_ms, 1.0);
  EXPECT_NEAR(median(vsync), 2 * period_ms - 22.0, 4.0);
  // At least 90 % of the intervals are two refreshes, not counting one the
  // probe saw the machine stall 1.5 ms or more in (and none when it cannot
  // run real-time).
  const NodeSpec& n0 = spec.nodes[0];
  std::size_t intervals = 0, two_refreshes = 0;
  for (const auto& row : r.frames.rows) {
    if (row.at("node") != "n0" || row.at("ms_between_presents").empty()) continue;
    const double ms = std::stod(row.at("ms_between_presents"));
    const auto t =
        static_cast<std::int64_t>((std::stod(row.at("t_present_ns")) - n0.clock_offset_ms * 1e6) /
                                  (1.0 + n0.clock_drift_ppm * 1e-6));
    const bool paced = std::abs(ms - 2 * period_ms) < 2.0;
    if (!paced && probe.realtime() &&
        probe.stalled_within(t - static_cast<std::int64_t>(ms * 1e6), t, 1'500'000))
      continue;
    ++intervals;
    two_refreshes += paced ? 1 : 0;
  }
  EXPECT_GE(static_cast<double>(two_refreshes), 0.9 * static_cast<double>(intervals));
  EXPECT_GE(intervals, 100u);  // excusing is for single frames, not for the run
}

// `wallsync launch` of `spec` for 60 s into `out`, once frame `frame` is in
// frames.csv; empty (the test failed) when it is not within 30 s.
std::unique_ptr<ChildProcess> launch_until_frame(const TempDir& dir, const ClusterSpec& spec,
                                                 const std::string& out, std::int64_t frame) {
  auto launch = std::make_unique<ChildProcess>(
      launch_args(write_config(dir, spec), out, {"--seconds", "60"}), dir.str("launch.log"));
  if (wait_until([&] { return max_frame_in(out + "/frames.csv") >= frame; }, 30s)) return launch;
  ADD_FAILURE() << "frame " << frame << " not reached:\n" << launch->log();
  return nullptr;
}

// Closing the launcher's terminal sends SIGHUP: it ended the run as a crash
// (status 129, nodes not told, summary unfinished).
TEST(ClusterTest, SighupStopsTheRunInOrderAsSigtermDoes) {
  TempDir dir("wallsync-sighup");
  ClusterSpec spec;
  spec.nodes = default_nodes(2);
  const std::string out = dir.str("out");
  const auto running = launch_until_frame(dir, spec, out, 30);
  ASSERT_TRUE(running);
  ChildProcess& launch = *running;
  launch.signal(SIGHUP);
  ASSERT_TRUE(launch.wait_for(10s)) << launch.log();
  EXPECT_EQ(launch.exit_code(), 0) << launch.log();
  EXPECT_NE(launch.log().find("master: SIGHUP: stopping the run"), std::string::npos)
      << launch.log();
  const RunReport r = read_report(out);
  EXPECT_EQ(r.summary["complete"], true);
  for (const auto& n : spec.nodes)
    EXPECT_NE(read_file(out + "/logs/" + n.name + ".log").find("master stopped by SIGHUP"),
              std::string::npos)
        << n.name;
}

TEST(ClusterTest, SigintStopsTheRunInOrderWithCompleteParsableFramesCsv) {
  TempDir dir("wallsync-sigint");
  ClusterSpec spec;
  spec.nodes = default_nodes(3);
  const std::string out = dir.str("out");
  // frames.csv grows once a second (the flush); wait for two seconds' worth.
  const auto running = launch_until_frame(dir, spec, out, 120);
  ASSERT_TRUE(running);
  ChildProcess& launch = *running;
  const std::int64_t flushed_before = max_frame_in(out + "/frames.csv");
  launch.signal(SIGINT);
  ASSERT_TRUE(launch.wait_for(10s)) << launch.log();
  EXPECT_EQ(launch.exit_code(), 0) << launch.log();
  EXPECT_NE(launch.log().find("SIGINT"), std::string::npos);

  const std::string text = read_file(out + "/frames.csv");
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');          // no torn last row
  const RunReport r = read_report(out);  // read_csv fails the test on a malformed row
  ASSERT_EQ(r.frames.header.size(), 12u);
  for (const auto& row : r.frames.rows) {
    for (const char* col : {"frame", "retrace", "t_present_ns", "ms_render", "ms_vsync_wait"}) {
      char* end = nullptr;
      std::strtod(row.at(col).c_str(), &end);
      EXPECT_TRUE(end && *end == '\0' && !row.at(col).empty()) << col << "=" << row.at(col);
    }
  }
  // Complete: every node has every frame up to what was already flushed
  // before the signal, and the stop lost at most the frames in flight.
  const std::int64_t last = max_frame_in(out + "/frames.csv");
  EXPECT_GE(last, flushed_before);
  const std::int64_t first = *r.released.begin();
  for (const auto& n : spec.nodes) {
    const auto& got = r.presented.at(n.name);
    for (std::int64_t f = first; f <= last - 2; ++f) {
      ASSERT_TRUE(got.count(f)) << n.name << " lacks frame " << f << " (last " << last << ")";
    }
  }
  // The stop drains the open frame: every presented frame has its record,
  // and cluster.csv has no row for a frame no node presented.
  for (const auto& n : spec.nodes) {
    EXPECT_EQ(r.missing(n.name), std::vector<std::int64_t>{}) << n.name;
    EXPECT_EQ(frames_presented_in_log(out, n.name), r.presented.at(n.name).size())
        << n.name << ": " << read_file(out + "/logs/" + n.name + ".log");
  }
  ASSERT_TRUE(r.summary.is_object());
  EXPECT_EQ(r.summary["schema"], "wallsync.summary/1");
  EXPECT_EQ(r.summary["cluster"]["frames"], r.released.size());
}

TEST(ClusterTest, GarbageAndOversizedLengthOnTheMasterPortLeaveTheWallRunning) {
  TempDir dir("wallsync-garbage");
  ClusterSpec spec;
  spec.nodes = default_nodes(2);
  const std::string out = dir.str("out");
  ChildProcess launch(launch_args(write_config(dir, spec), out, {"--frames", "360"}),
                      dir.str("launch.log"));
  ASSERT_TRUE(wait_until([&] { return max_frame_in(out + "/frames.csv") >= 30; }, 30s))
      << launch.log();
  {
    RawClient junk(spec.port, 2s);
    ASSERT_TRUE(junk.connected());
    const std::string bytes(300, '\x7f');
    junk.send_bytes(std::span(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()));
    EXPECT_TRUE(junk.wait_closed(3s));
  }
  {
    RawClient huge(spec.port, 2s);
    ASSERT_TRUE(huge.connected());
    auto header = sync::encode(sync::msg::Hello{});
    header.resize(sync::kHeaderBytes);
    header[8] = header[9] = header[10] = header[11] = 0xFF;  // a 4 GiB body
    huge.send_bytes(header);
    EXPECT_TRUE(huge.wait_closed(3s));
  }
  ASSERT_TRUE(launch.wait_for(60s)) << launch.log();
  ASSERT_EQ(launch.exit_code(), 0) << launch.log();
  const RunReport r = read_report(out);
  EXPECT_EQ(r.released.size(), 360u);
  for (const auto& n : spec.nodes) {
    EXPECT_EQ(r.missing(n.name), std::vector<std::int64_t>{}) << n.name;
    EXPECT_TRUE(r.event_frames("dropped", n.name).empty()) << n.name;
  }
  const std::string log = launch.log();
  std::size_t closed = 0;
  for (auto p = log.find("malformed input"); p != std::string::npos;
       p = log.find("malformed input", p + 1))
    ++closed;
  EXPECT_EQ(closed, 2u) << log;
}

}  // namespace
}  // namespace wallsync::integration
