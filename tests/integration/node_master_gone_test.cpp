// A node whose master goes away exits by itself, promptly, saying why
// (DESIGN.md, "Failure semantics"): EOF when the master dies, silence when it
// hangs.
#include <signal.h>

#include <gtest/gtest.h>

#include <map>
#include <regex>

#include "cluster_harness.h"

namespace wallsync::integration {
namespace {

using namespace std::chrono_literals;

class NodeMasterGone : public ::testing::Test {
 protected:
  void start(bool keep_cpus_awake = false) {
    spec_.nodes = default_nodes(2);
    spec_.keep_cpus_awake = keep_cpus_awake;
    config_ = write_config(dir_, spec_);
    out_ = dir_.str("out");
    master_ = std::make_unique<ChildProcess>(
        std::vector<std::string>{wallsync_exe(), "master", config_, "--out", out_, "--seconds",
                                 "60", "--no-progress"},
        dir_.str("master.log"));
    for (const auto& n : spec_.nodes) {
      nodes_.push_back(std::make_unique<ChildProcess>(
          std::vector<std::string>{node_exe(), config_, "--node", n.name},
          dir_.str(n.name + ".log")));
    }
    ASSERT_TRUE(wait_until([&] { return max_frame_in(out_ + "/frames.csv") >= 30; }, 30s))
        << master_->log();
  }

  TempDir dir_{"wallsync-node-gone"};
  ClusterSpec spec_;
  std::string config_, out_;
  std::unique_ptr<ChildProcess> master_;
  std::vector<std::unique_ptr<ChildProcess>> nodes_;
};

TEST_F(NodeMasterGone, KilledMasterEndsEveryNodeWithStatusOneAndTheReason) {
  start();
  master_->signal(SIGKILL);
  // The kernel closes a killed master's sockets, so the nodes see EOF at once
  // (the 1 s contract); the bound here only catches a hang, the reason below
  // shows it was the EOF path and not the slower silence timeout.
  for (auto& node : nodes_) {
    ASSERT_TRUE(node->wait_for(3s)) << node->log();
    EXPECT_EQ(node->exit_code(), 1) << node->log();
    // The reason is the log's last line, after the run's statistics: the
    // line `launch` shows for a node that exits with an error.
    std::string log = node->log();
    while (!log.empty() && log.back() == '\n') log.pop_back();
    const std::string last = log.substr(log.rfind('\n') + 1);
    EXPECT_NE(
        last.find("master 127.0.0.1:" + std::to_string(spec_.port) + " gone (connection closed)"),
        std::string::npos)
        << node->log();
    EXPECT_NE(log.find(" frames presented; wake-up error mean"), std::string::npos) << log;
  }
}

// The idle-class spinners of sync.keep_cpus_awake must not hold a node
// whose master is gone, nor keep it from presenting while the master lives.
TEST_F(NodeMasterGone, NodesKeepingTheCpusAwakePresentAndStillExitWithinOneSecond) {
  start(/*keep_cpus_awake=*/true);
  const CsvTable frames = read_csv(out_ + "/frames.csv");
  std::map<std::string, int> presented;
  for (const auto& row : frames.rows) {
    if (std::stoll(row.at("frame")) <= 20) ++presented[row.at("node")];
  }
  const auto killed = std::chrono::steady_clock::now();
  master_->signal(SIGKILL);
  // 1 s is the contract; as for a stopped master, the slack covers a loaded
  // machine's process exit.
  const std::regex all_spin(R"(keeping ([1-9][0-9]*) of \1 CPUs out of idle)");
  for (auto& node : nodes_) {
    ASSERT_TRUE(node->wait_for(3s)) << node->log();
    EXPECT_LT(std::chrono::steady_clock::now() - killed, 1500ms) << node->log();
    EXPECT_EQ(node->exit_code(), 1) << node->log();
    const std::string log = node->log();
    // Under a CPU quota none start, and the log says why.
    EXPECT_TRUE(std::regex_search(log, all_spin) ||
                log.find("CPUs out of idle (sync.keep_cpus_awake): a CPU quota below") !=
                    std::string::npos)
        << log;
  }
  for (const auto& n : spec_.nodes) EXPECT_EQ(presented[n.name], 21) << n.name;  // frames 0..20
}

TEST_F(NodeMasterGone, StoppedMasterCountsAsGoneWithinOneSecond) {
  start();
  master_->signal(SIGSTOP);
  // A hung master keeps its sockets open: only its silence tells. The nodes
  // give up after 800 ms without a message; 1 s is the contract, the slack
  // covers a loaded machine's process exit.
  const auto stopped = std::chrono::steady_clock::now();
  for (auto& node : nodes_) {
    ASSERT_TRUE(node->wait_for(10s)) << node->log();
    EXPECT_LT(std::chrono::steady_clock::now() - stopped, 1500ms) << node->log();
    EXPECT_EQ(node->exit_code(), 1) << node->log();
    EXPECT_NE(node->log().find("master 127.0.0.1:" + std::to_string(spec_.port) +
                               " gone (no message for"),
              std::string::npos)
        << node->log();
  }
  master_->signal(SIGKILL);
  master_->signal(SIGCONT);
}

}  // namespace
}  // namespace wallsync::integration
