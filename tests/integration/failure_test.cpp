// Failure semantics with real processes (DESIGN.md, "Failure semantics"):
// a killed node, a stopped node, a killed master, a killed launcher, a
// master that cannot start.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "cluster_harness.h"
#include "report_reader.h"

namespace wallsync::integration {
namespace {

using namespace std::chrono_literals;

class FailureTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { install_subreaper(); }

  // Starts `wallsync launch` over `nodes` nodes and waits until frame ~100 is in frames.csv.
  void launch_and_reach_frame(int nodes, const std::string& run_length,
                              std::int64_t frame, int barrier_timeout_ms = 1000) {
    spec_.barrier_timeout_ms = barrier_timeout_ms;
    spec_.nodes = default_nodes(nodes);
    config_ = write_config(dir_, spec_);
    out_ = dir_.str("out");
    launch_ = std::make_unique<ChildProcess>(
        std::vector<std::string>{wallsync_exe(), "launch", config_, "--out", out_, "--frames",
                                 run_length},
        dir_.str("launch.log"));
    ASSERT_TRUE(wait_until([&] { return max_frame_in(out_ + "/frames.csv") >= frame; }, 30s))
        << launch_->log();
  }
  pid_t node_pid(const std::string& name) {
    const auto pid = read_pid_file(out_ + "/logs/" + name + ".pid");
    EXPECT_TRUE(pid) << name;
    return pid.value_or(-1);
  }

  TempDir dir_{"wallsync-failure"};
  ClusterSpec spec_;
  std::string config_, out_;
  std::unique_ptr<ChildProcess> launch_;
};

TEST_F(FailureTest, KilledNodeIsDroppedOthersPresentEveryFrameAndARestartRejoins) {
  launch_and_reach_frame(3, "480", 100);
  const std::int64_t at_kill = max_frame_in(out_ + "/frames.csv");
  kill(node_pid("n1"), SIGKILL);
  std::this_thread::sleep_for(1s);
  ChildProcess restarted({node_exe(), config_, "--node", "n1"}, dir_.str("n1-restarted.log"));
  ASSERT_TRUE(launch_->wait_for(90s)) << launch_->log();
  ASSERT_EQ(launch_->exit_code(), 0) << launch_->log();
  EXPECT_TRUE(restarted.wait_for(5s)) << "the restarted node did not quit with the run";

  const RunReport r = read_report(out_);
  EXPECT_EQ(r.released.size(), 480u);
  EXPECT_EQ(r.missing("n0"), std::vector<std::int64_t>{});
  EXPECT_EQ(r.missing("n2"), std::vector<std::int64_t>{});
  const auto dropped = r.event_frames("dropped", "n1");
  ASSERT_FALSE(dropped.empty()) << r.summary.dump(2);
  // Dropped at the frame it died in: after what was flushed before the kill,
  // within the second of frames that may have been in flight.
  EXPECT_GE(dropped.front(), at_kill);
  EXPECT_LE(dropped.front(), at_kill + 90);
  const auto rejoined = r.event_frames("rejoined", "n1");
  ASSERT_FALSE(rejoined.empty()) << r.summary.dump(2);
  EXPECT_GT(rejoined.front(), dropped.front());
  const auto& n1 = r.presented.at("n1");
  EXPECT_GT(std::count_if(n1.begin(), n1.end(), [&](std::int64_t f) { return f > rejoined.front(); }), 30)
      << "the restarted node presents again";
  EXPECT_NE(launch_->log().find("killed by signal 9"), std::string::npos) << launch_->log();
}

TEST_F(FailureTest, StoppedNodeIsDroppedAfterTheBarrierTimeoutAndRejoinsAfterSigcont) {
  launch_and_reach_frame(3, "480", 100, /*barrier_timeout_ms=*/300);
  const pid_t victim = node_pid("n1");
  const std::int64_t at_stop = max_frame_in(out_ + "/frames.csv");
  kill(victim, SIGSTOP);
  std::this_thread::sleep_for(1500ms);  // five barrier timeouts
  kill(victim, SIGCONT);
  ASSERT_TRUE(launch_->wait_for(90s)) << launch_->log();
  ASSERT_EQ(launch_->exit_code(), 0) << launch_->log();

  const RunReport r = read_report(out_);
  EXPECT_EQ(r.missing("n0"), std::vector<std::int64_t>{});
  EXPECT_EQ(r.missing("n2"), std::vector<std::int64_t>{});
  const auto dropped = r.event_frames("dropped", "n1");
  ASSERT_FALSE(dropped.empty()) << r.summary.dump(2);
  EXPECT_GE(dropped.front(), at_stop);
  const auto rejoined = r.event_frames("rejoined", "n1");
  ASSERT_FALSE(rejoined.empty()) << r.summary.dump(2);
  EXPECT_GT(rejoined.front(), dropped.front());
  const auto& n1 = r.presented.at("n1");
  EXPECT_GT(std::count_if(n1.begin(), n1.end(), [&](std::int64_t f) { return f > rejoined.front(); }), 30);
  // The wall waited one barrier timeout for it, not the whole second it was stopped.
  EXPECT_TRUE(r.event_frames("dropped", "n0").empty());
  EXPECT_TRUE(r.event_frames("dropped", "n2").empty());
}

// The behaviour contract is "every node exits within 1 s". A killed master's
// sockets are closed by the kernel at once, so the nodes see EOF immediately;
// the extra 0.5 s is scheduling slack on a loaded 2-core machine, not part of
// the contract.
constexpr auto kNodeExitBound = 1500ms;

TEST_F(FailureTest, EveryNodeExitsWithinOneSecondWhenTheMasterIsKilled) {
  spec_.nodes = default_nodes(3);
  config_ = write_config(dir_, spec_);
  out_ = dir_.str("out");
  ChildProcess master({wallsync_exe(), "master", config_, "--out", out_, "--seconds", "60"},
                      dir_.str("master.log"));
  std::vector<std::unique_ptr<ChildProcess>> nodes;
  for (const auto& n : spec_.nodes) {
    nodes.push_back(std::make_unique<ChildProcess>(
        std::vector<std::string>{node_exe(), config_, "--node", n.name}, dir_.str(n.name + ".log")));
  }
  ASSERT_TRUE(wait_until([&] { return max_frame_in(out_ + "/frames.csv") >= 30; }, 30s))
      << master.log();
  // The summary so far is written once a second.
  ASSERT_TRUE(wait_until([&] { return std::filesystem::exists(out_ + "/summary.json"); }, 10s))
      << master.log();
  master.signal(SIGKILL);
  const auto killed_at = std::chrono::steady_clock::now();
  for (auto& node : nodes) {
    const auto left = kNodeExitBound - (std::chrono::steady_clock::now() - killed_at);
    EXPECT_TRUE(node->wait_for(std::chrono::duration_cast<std::chrono::milliseconds>(
        std::max<std::chrono::steady_clock::duration>(left, 0ms))))
        << "node still running " << kNodeExitBound.count() << " ms after the master died";
  }
  for (auto& node : nodes) {
    ASSERT_TRUE(node->wait_for(5s));
    EXPECT_NE(node->log().find("master"), std::string::npos) << node->log();
  }
  // What the dead master flushed (at least once a second) is whole rows.
  const std::string text = read_file(out_ + "/frames.csv");
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');
  const RunReport r = read_report(out_);
  EXPECT_GE(r.frames.rows.size(), 30u * spec_.nodes.size() - 3);
  // The dead master's summary says so, and `wallsync report` reads the folder.
  ASSERT_TRUE(r.summary.is_object());
  EXPECT_EQ(r.summary.value("complete", true), false);
  EXPECT_GT(r.summary["nodes"]["n0"]["frames_presented"].get<std::int64_t>(), 0);
  ChildProcess report({wallsync_exe(), "report", out_}, dir_.str("report.log"));
  ASSERT_TRUE(report.wait_for(60s));
  EXPECT_EQ(report.exit_code(), 0) << report.log();
  EXPECT_NE(read_file(out_ + "/report.html").find("This run did not finish"), std::string::npos);
}

// A one-node wall whose output folder holds an earlier run's files, each
// reading "earlier run".
struct EarlierRun {
  TempDir dir{"wallsync-start"};
  ClusterSpec spec;
  std::string config, out;
  EarlierRun() {
    spec.nodes = default_nodes(1);
    config = write_config(dir, spec);
    out = dir.str("out");
    std::filesystem::create_directories(out);
    for (const char* f : kFiles) std::ofstream(out + "/" + f) << "earlier run\n";
  }
  static constexpr const char* kFiles[] = {"frames.csv", "cluster.csv", "timing.csv",
                                           "summary.json", "report.html"};
};

TEST(MasterStartTest, AMasterThatCannotListenLeavesTheFoldersEarlierRunAsItWas) {
  // It used to cut the CSVs to their headers and keep the old summary.json,
  // which `wallsync report` then read as one run.
  EarlierRun e;
  const ClusterSpec& spec = e.spec;
  const std::string& config = e.config;
  const std::string& out = e.out;
  TempDir& dir = e.dir;
  const int taken = socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(taken, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(spec.port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(bind(taken, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(listen(taken, 1), 0);
  ChildProcess master({wallsync_exe(), "master", config, "--out", out, "--frames", "10"},
                      dir.str("master.log"));
  ASSERT_TRUE(master.wait_for(20s));
  close(taken);
  EXPECT_EQ(master.exit_code(), 1) << master.log();
  EXPECT_NE(master.log().find("Address already in use"), std::string::npos) << master.log();
  for (const char* f : EarlierRun::kFiles) EXPECT_EQ(read_file(out + "/" + f), "earlier run\n") << f;
}

// A report file or a node's log that cannot be opened stops the start before
// the folder is touched: it used to cut the CSVs and remove summary.json first.
TEST(MasterStartTest, ARunThatCannotOpenItsFilesLeavesTheFoldersEarlierRunAsItWas) {
  for (const std::string blocked : {"events.csv", "logs/n0.log"}) {
    EarlierRun e;
    std::filesystem::create_directories(e.out + "/" + blocked);  // a folder where the file goes
    ChildProcess launch({wallsync_exe(), "launch", e.config, "--out", e.out, "--frames", "10"},
                        e.dir.str("launch.log"));
    ASSERT_TRUE(launch.wait_for(20s)) << blocked;
    EXPECT_EQ(launch.exit_code(), 1) << launch.log();
    EXPECT_NE(launch.log().find("cannot open " + e.out + "/" + blocked), std::string::npos)
        << launch.log();
    for (const char* f : EarlierRun::kFiles)
      EXPECT_EQ(read_file(e.out + "/" + f), "earlier run\n") << blocked << ": " << f;
  }
}

TEST(MasterStartTest, ARunLeavesNoSummaryOrReportOfAnEarlierRunInItsFolder) {
  EarlierRun e;
  const std::string& config = e.config;
  const std::string& out = e.out;
  TempDir& dir = e.dir;
  // No node joins: the master stops at its SIGINT, with the folder just started.
  ChildProcess master({wallsync_exe(), "master", config, "--out", out, "--frames", "10"},
                      dir.str("master.log"));
  ASSERT_TRUE(
      wait_until([&] { return read_file(out + "/frames.csv").rfind("node,", 0) == 0; }, 20s))
      << master.log();
  EXPECT_FALSE(std::filesystem::exists(out + "/report.html"));
  EXPECT_EQ(read_file(out + "/summary.json").find("earlier"), std::string::npos);
  master.signal(SIGINT);
  ASSERT_TRUE(master.wait_for(20s));
}

TEST_F(FailureTest, KillingTheLauncherLeavesNoProcessOfTheRun) {
  launch_and_reach_frame(3, "100000", 30);
  std::vector<pid_t> pids;
  for (const auto& n : spec_.nodes) pids.push_back(node_pid(n.name));
  const pid_t group = getpgid(pids[0]);
  ASSERT_GT(group, 0);
  launch_->signal(SIGKILL);
  ASSERT_TRUE(launch_->wait_for(2s));
  // PR_SET_PDEATHSIG kills every child with the launcher; as the subreaper
  // this test inherits and reaps them.
  EXPECT_TRUE(wait_until([&] {
    bool all = true;
    for (const pid_t p : pids) all = gone_or_reaped(p) && all;
    reap_group(group);  // the launcher's group anchor, also orphaned to us
    return all && !group_alive(group);
  }, kNodeExitBound));
  for (const pid_t p : pids) EXPECT_FALSE(process_alive(p)) << "pid " << p;
  EXPECT_FALSE(group_alive(group));
}

// `wallsync launch … 2>&1 | head -1`: the pipe closes at once, and the run
// goes on to its end and its reports (SIGPIPE killed it with status 141).
TEST(OutputPipeTest, ALaunchWhoseOutputPipeClosesStillRunsToItsEndAndWritesItsReports) {
  TempDir dir("wallsync-pipe");
  ClusterSpec spec;
  spec.nodes = default_nodes(2);
  const std::string config = write_config(dir, spec);
  const std::string out = dir.str("out");
  const std::string status_file = dir.str("status");
  ChildProcess shell(
      {"/bin/bash", "-c",
       R"("$0" launch "$1" --out "$2" --frames 120 2>&1 | true; echo "${PIPESTATUS[0]}" > "$3")",
       wallsync_exe(), config, out, status_file},
      dir.str("shell.log"));
  ASSERT_TRUE(shell.wait_for(60s)) << shell.log();
  EXPECT_EQ(read_file(status_file), "0\n");
  const RunReport r = read_report(out);
  EXPECT_EQ(r.summary["complete"], true) << r.summary.dump(2);
  for (const auto& n : spec.nodes) {
    EXPECT_EQ(r.summary["nodes"][n.name]["frames_presented"], 120) << n.name;
    EXPECT_EQ(r.missing(n.name), std::vector<std::int64_t>{}) << n.name;
  }
}

// Two nodes, n1 with a fixed render cost; the rest as the harness has it.
ClusterSpec slow_pair(double render_ms, bool swaplock = true) {
  ClusterSpec spec;
  spec.swaplock = swaplock;
  spec.nodes = default_nodes(2);
  spec.nodes[1].render_ms = render_ms;
  spec.nodes[1].render_jitter_ms = 0.0;
  return spec;
}

// Runs `wallsync launch` to its end (run_length: "--frames", "40" or so) and reads its reports.
RunReport launch_to_end(const TempDir& dir, const ClusterSpec& spec, const std::string& out,
                        const std::vector<std::string>& run_length) {
  std::vector<std::string> argv = {wallsync_exe(), "launch", write_config(dir, spec), "--out", out};
  argv.insert(argv.end(), run_length.begin(), run_length.end());
  ChildProcess launch(argv, dir.str("launch.log"));
  EXPECT_TRUE(launch.wait_for(60s)) << launch.log();
  EXPECT_EQ(launch.exit_code(), 0) << launch.log();
  return read_report(out);
}

// Each node's own count of presented frames is its frames.csv rows and its summary.json count.
void expect_every_present_recorded(const ClusterSpec& spec, const std::string& out, const RunReport& r) {
  for (const auto& n : spec.nodes) {
    EXPECT_EQ(frames_presented_in_log(out, n.name), r.presented.at(n.name).size())
        << n.name << ": " << read_file(out + "/logs/" + n.name + ".log");
    EXPECT_EQ(r.summary["nodes"][n.name]["frames_presented"], r.presented.at(n.name).size()) << n.name;
  }
}

// A node stopped by SIGTERM leaves with the record of its last present in its
// Quit: its log said one frame more than frames.csv in 6 of 9 runs. That
// record waits for the next Ready, sent once the next frame is rendered: a
// 14 ms render at 60 Hz holds it most of each frame, and two nodes are stopped.
TEST_F(FailureTest, NodesStoppedBySigtermLeaveWithTheRecordOfEveryFrameTheyPresented) {
  spec_.nodes = default_nodes(3);
  for (int i : {1, 2}) {
    spec_.nodes[i].render_ms = 14.0;
    spec_.nodes[i].render_jitter_ms = 0.0;
  }
  config_ = write_config(dir_, spec_);
  out_ = dir_.str("out");
  launch_ =
      std::make_unique<ChildProcess>(std::vector<std::string>{wallsync_exe(), "launch", config_,
                                                              "--out", out_, "--frames", "100000"},
                                     dir_.str("launch.log"));
  for (const char* name : {"n1", "n2"}) {
    const std::int64_t at = max_frame_in(out_ + "/frames.csv") + 40;
    ASSERT_TRUE(wait_until([&] { return max_frame_in(out_ + "/frames.csv") >= at; }, 30s))
        << launch_->log();
    const pid_t pid = node_pid(name);
    kill(pid, SIGTERM);
    ASSERT_TRUE(wait_until([&] { return gone_or_reaped(pid); }, 5s)) << name;
  }
  launch_->signal(SIGINT);
  ASSERT_TRUE(launch_->wait_for(20s)) << launch_->log();
  const RunReport r = read_report(out_);
  for (const char* name : {"n1", "n2"}) {
    EXPECT_EQ(frames_presented_in_log(out_, name), r.presented.at(name).size())
        << read_file(out_ + "/logs/" + name + ".log");
    EXPECT_FALSE(r.event_frames("dropped", name).empty()) << r.summary.dump(2);
  }
}

// A node slower than the barrier timeout is dropped and presents late, over
// and over, up to the end: each frame it presented still has its record.
TEST(SlowNodeTest, ANodeDroppedEveryFrameHasARecordOfEveryFrameItPresented) {
  TempDir dir("wallsync-slow-node");
  ClusterSpec spec = slow_pair(120.0);
  spec.barrier_timeout_ms = 30;
  const std::string out = dir.str("out");
  const RunReport r = launch_to_end(dir, spec, out, {"--frames", "40"});
  ASSERT_FALSE(r.event_frames("dropped", "n1").empty()) << r.summary.dump(2);
  expect_every_present_recorded(spec, out, r);
}

// Swaplock off: each node runs at its own pace to the end; the drain
// FrameStart is answered with the last records and never presented, so the
// node's own count, frames.csv and summary.json agree for a fast and a slow node.
TEST(SlowNodeTest, WithSwaplockOffEveryFrameANodePresentedHasARecord) {
  TempDir dir("wallsync-free-run");
  const ClusterSpec spec = slow_pair(25.0, false);  // 30 Hz beside a 60 Hz node
  const std::string out = dir.str("out");
  const RunReport r = launch_to_end(dir, spec, out, {"--frames", "60"});
  for (const auto& n : spec.nodes) EXPECT_GT(r.presented.at(n.name).size(), 0u) << n.name;
  expect_every_present_recorded(spec, out, r);
}

// Swaplock off: a node whose frame never ends (its network thread still
// talks) does not hold the end of the run; the end names it late.
TEST(SlowNodeTest, WithSwaplockOffANodeStuckInItsFrameDoesNotHoldTheEnd) {
  TempDir dir("wallsync-stuck-node");
  const RunReport r = launch_to_end(dir, slow_pair(10000.0, false), dir.str("out"), {"--seconds", "1"});
  EXPECT_FALSE(r.event_frames("late", "n1").empty()) << r.summary.dump(2);
  EXPECT_EQ(r.summary["nodes"]["n1"]["frames_presented"], 0) << r.summary.dump(2);
  EXPECT_EQ(r.summary["nodes"]["n1"]["status"], "late");
  EXPECT_GT(r.summary["nodes"]["n0"]["frames_presented"].get<int>(), 0);
}

// Swaplock off: a node whose frames take 1.5 s (over the 1 s it may take at
// the end) is drained in its frame: the record of the frame it presented
// before still arrives, so its own count and the reports agree.
TEST(SlowNodeTest, WithSwaplockOffANodeDrainedInItsFrameKeepsTheRecordOfItsLastPresent) {
  TempDir dir("wallsync-drained-node");
  const ClusterSpec spec = slow_pair(1500.0, false);
  const std::string out = dir.str("out");
  const RunReport r = launch_to_end(dir, spec, out, {"--seconds", "2"});
  EXPECT_FALSE(r.event_frames("late", "n1").empty()) << r.summary.dump(2);
  EXPECT_GE(r.presented.at("n1").size(), 1u);
  expect_every_present_recorded(spec, out, r);
}

// SIGINT while a node with 1.5 s frames renders (swaplock on, the node in
// the wall or dropped by the late policy; swaplock off): the stop drains it
// in its frame, so the record of the frame it presented before still
// arrives and its own count and the reports agree.
TEST(SlowNodeTest, SigintWhileANodeRendersALongFrameKeepsTheRecordOfItsLastPresent) {
  for (const auto& [swaplock, timeout_ms] : {std::pair{true, 5000}, std::pair{true, 100}, std::pair{false, 5000}}) {
    SCOPED_TRACE(std::to_string(swaplock) + " " + std::to_string(timeout_ms));
    TempDir dir("wallsync-sigint-slow");
    ClusterSpec spec = slow_pair(1500.0, swaplock);
    spec.barrier_timeout_ms = timeout_ms;  // 5 s: the slow node stays in the wall; 100 ms: dropped
    const std::string out = dir.str("out");
    ChildProcess launch({wallsync_exe(), "launch", write_config(dir, spec), "--out", out, "--seconds", "60"},
                        dir.str("launch.log"));
    // Its first frame presented (its record still in flight), its second rendering.
    ASSERT_TRUE(wait_until([&] { return read_file(out + "/logs/n1.log").find("presenting from frame") !=
                                        std::string::npos; }, 30s))
        << launch.log();
    std::this_thread::sleep_for(500ms);
    launch.signal(SIGINT);
    ASSERT_TRUE(launch.wait_for(20s)) << launch.log();
    ASSERT_EQ(launch.exit_code(), 0) << launch.log();
    const RunReport r = read_report(out);
    EXPECT_GE(r.presented.at("n1").size(), 1u);
    expect_every_present_recorded(spec, out, r);
  }
}

}  // namespace
}  // namespace wallsync::integration
