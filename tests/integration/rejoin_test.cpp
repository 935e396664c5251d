// A node whose connection stays open but silent (its process stopped, its
// host hung) is replaced when the operator restarts it: the restart joins,
// the old connection gets a Quit naming the replacement.
#include <signal.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <thread>

#include "cluster_harness.h"
#include "report_reader.h"

namespace wallsync::integration {
namespace {

using namespace std::chrono_literals;

class RejoinTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { install_subreaper(); }

  bool log_has(const std::string& log_path, const std::string& text, std::chrono::milliseconds t) {
    return wait_until([&] { return read_file(log_path).find(text) != std::string::npos; }, t);
  }

  TempDir dir_{"wallsync-rejoin"};
};

TEST_F(RejoinTest, RestartOfAStoppedNodeReplacesItsSilentConnection) {
  ClusterSpec spec;
  spec.nodes = default_nodes(3);
  const std::string config = write_config(dir_, spec);
  const std::string out = dir_.str("out");
  ChildProcess launch({wallsync_exe(), "launch", config, "--out", out, "--frames", "900"},
                      dir_.str("launch.log"));
  ASSERT_TRUE(wait_until([&] { return max_frame_in(out + "/frames.csv") >= 100; }, 30s))
      << launch.log();
  const auto old_pid = read_pid_file(out + "/logs/n1.pid");
  ASSERT_TRUE(old_pid);
  std::vector<pid_t> others;
  for (const char* n : {"n0", "n2"}) {
    const auto pid = read_pid_file(out + "/logs/" + n + ".pid");
    ASSERT_TRUE(pid) << n;
    others.push_back(*pid);
  }

  // Stopped: its socket stays open and says nothing (the default 250 ms clock
  // sync makes 1 s of silence the limit).
  ASSERT_EQ(kill(*old_pid, SIGSTOP), 0);
  std::this_thread::sleep_for(1500ms);
  ChildProcess fresh({node_exe(), config, "--node", "n1"}, dir_.str("n1-restarted.log"));
  ASSERT_TRUE(log_has(fresh.log_path(), "presenting from frame", 15s))
      << fresh.log() << "\n--- launch\n" << launch.log();
  EXPECT_TRUE(log_has(launch.log_path(), "replaced by the connection from", 2s)) << launch.log();
  EXPECT_EQ(fresh.log().find("already connected"), std::string::npos) << fresh.log();

  // Woken, the old process reads the Quit and exits, naming why.
  ASSERT_EQ(kill(*old_pid, SIGCONT), 0);
  EXPECT_TRUE(wait_until([&] { return gone_or_reaped(*old_pid); }, 5s))
      << "the replaced node process is still running";
  EXPECT_TRUE(log_has(out + "/logs/n1.log", "replaced by a new connection from", 1s))
      << read_file(out + "/logs/n1.log");
  // Its run failed: the launcher names it with status 1 (it used to exit 0).
  EXPECT_TRUE(
      log_has(launch.log_path(), "exited with status 1: the master ended the run: replaced", 2s))
      << launch.log();

  ASSERT_TRUE(launch.wait_for(90s)) << launch.log();
  EXPECT_EQ(launch.exit_code(), 0) << launch.log();
  EXPECT_TRUE(fresh.wait_for(5s)) << "the restarted node did not quit with the run";
  for (const pid_t p : others) {
    EXPECT_TRUE(wait_until([&] { return gone_or_reaped(p); }, 2s)) << "pid " << p;
  }
  EXPECT_FALSE(process_alive(*old_pid));

  const RunReport r = read_report(out);
  EXPECT_EQ(r.missing("n0"), std::vector<std::int64_t>{});
  EXPECT_EQ(r.missing("n2"), std::vector<std::int64_t>{});
  const auto dropped = r.event_frames("dropped", "n1");
  ASSERT_FALSE(dropped.empty()) << r.summary.dump(2);
  const auto rejoined = r.event_frames("rejoined", "n1");
  ASSERT_FALSE(rejoined.empty()) << r.summary.dump(2);
  EXPECT_GT(rejoined.back(), dropped.front());
  const auto& n1 = r.presented.at("n1");
  const auto after = [&](std::int64_t f) { return f > rejoined.back(); };
  EXPECT_GT(std::count_if(n1.begin(), n1.end(), after), 30)
      << "the restarted node presents frames";
}

}  // namespace
}  // namespace wallsync::integration
