// The node's side of joining a real master: nodes started before the master
// keep retrying with backoff and join once it is up.
#include <gtest/gtest.h>

#include <thread>

#include "cluster_harness.h"
#include "report_reader.h"

namespace wallsync::integration {
namespace {

using namespace std::chrono_literals;

TEST(NodeConnect, NodesStartedBeforeTheMasterRetryAndJoinOnceItIsUp) {
  TempDir dir("wallsync-node-connect");
  ClusterSpec spec;
  spec.nodes = default_nodes(2);
  const std::string config = write_config(dir, spec);
  const std::string out = dir.str("out");
  std::vector<std::unique_ptr<ChildProcess>> nodes;
  for (const auto& n : spec.nodes) {
    nodes.push_back(std::make_unique<ChildProcess>(
        std::vector<std::string>{node_exe(), config, "--node", n.name}, dir.str(n.name + ".log")));
  }
  // Until the master is up every attempt is refused; the nodes must still be there.
  ASSERT_TRUE(
      wait_until([&] { return nodes[0]->log().find("not up yet") != std::string::npos; }, 10s))
      << nodes[0]->log();
  std::this_thread::sleep_for(1500ms);
  for (auto& node : nodes) EXPECT_FALSE(node->wait_for(0ms)) << node->log();

  ChildProcess master(
      {wallsync_exe(), "master", config, "--out", out, "--frames", "120", "--no-progress"},
      dir.str("master.log"));
  ASSERT_TRUE(master.wait_for(60s)) << master.log();
  EXPECT_EQ(master.exit_code(), 0) << master.log();
  for (auto& node : nodes) {
    ASSERT_TRUE(node->wait_for(5s)) << node->log();
    EXPECT_EQ(node->exit_code(), 0) << node->log();
    EXPECT_NE(node->log().find("joined cluster 'itest'"), std::string::npos) << node->log();
    EXPECT_NE(node->log().find("the master ended the run"), std::string::npos) << node->log();
  }
  const RunReport r = read_report(out);
  EXPECT_EQ(r.released.size(), 120u);
  for (const auto& n : spec.nodes) {
    EXPECT_EQ(r.missing(n.name), std::vector<std::int64_t>{}) << n.name;
  }
}

TEST(NodeConnect, NodeGivesUpWithStatusOneWhenNoMasterComes) {
  TempDir dir("wallsync-node-connect");
  ClusterSpec spec;
  spec.nodes = default_nodes(1);
  const std::string config = write_config(dir, spec);
  ChildProcess node({node_exe(), config, "--node", "n0", "--connect-timeout", "0.5"},
                    dir.str("n0.log"));
  ASSERT_TRUE(node.wait_for(10s)) << node.log();
  EXPECT_EQ(node.exit_code(), 1);
  EXPECT_NE(node.log().find("master 127.0.0.1:" + std::to_string(spec.port) + " not reachable"),
            std::string::npos)
      << node.log();
}

TEST(NodeConnect, UnknownNodeNameIsBadUsageNamingTheConfig) {
  TempDir dir("wallsync-node-connect");
  ClusterSpec spec;
  spec.nodes = default_nodes(2);
  const std::string config = write_config(dir, spec);
  ChildProcess node({node_exe(), config, "--node", "n7"}, dir.str("n7.log"));
  ASSERT_TRUE(node.wait_for(10s)) << node.log();
  EXPECT_EQ(node.exit_code(), 2);
  EXPECT_NE(node.log().find(config + ": error: unknown node 'n7', expected one of 'n0', 'n1'"),
            std::string::npos)
      << node.log();
}

}  // namespace
}  // namespace wallsync::integration
