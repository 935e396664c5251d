// `wallsync-node CONFIG --node NAME` run as a user (or the launcher) runs it,
// against a scripted master on a real TCP port.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>
#include <thread>

#include <gtest/gtest.h>

#include "scripted_master.h"
#include "tests/node/temp_dir.h"

namespace wallsync::node {
namespace {

const std::string kToken = "fedcba9876543210fedcba9876543210";

std::string temp_dir() { return testing::temp_dir("wallsync-run"); }

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A one-node config in `dir`; the master port comes from the command line.
std::string write_config(const std::string& dir, const std::string& backend) {
  const std::string path = dir + "/cluster.toml";
  std::ofstream(path) << "[cluster]\nname = \"runcmd\"\ntoken = \"" << kToken
                      << "\"\n[display]\nrefresh_hz = 60.0\nresolution = [64, 36]\n"
                         "[wall]\nrows = 1\ncolumns = 1\n"
                         "[sync]\ngenlock = false\nclock_sync_interval_ms = 20\n"
                         "[render]\nbackend = \""
                      << backend
                      << "\"\nsave_every_frames = 1\n"
                         "[[node]]\nname = \"solo\"\ntiles = [\"r0c0\"]\nrender_ms = 1.0\n";
  return path;
}

struct NodeRun {
  int status = -1;
  std::string err;
};

NodeRun run_node(const std::string& args, const std::string& dir) {
  const std::string err_path = dir + "/node.log";
  const std::string cmd = std::string(WALLSYNC_NODE_EXE) + " " + args + " >/dev/null 2>" + err_path;
  const int rc = std::system(cmd.c_str());
  return NodeRun{WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, read_text(err_path)};
}

TEST(NodeRunCommand, WithoutNodeNameIsBadUsage) {
  const std::string dir = temp_dir();
  const NodeRun r = run_node(write_config(dir, "null"), dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("CONFIG and --node NAME are required"), std::string::npos) << r.err;
}

TEST(NodeRunCommand, BadOptionValuesAreOneLineAndStatusTwo) {
  const std::string dir = temp_dir();
  const std::string config = write_config(dir, "null");
  for (const std::string& opts : std::vector<std::string>{"--node solo --port 0", "--node solo --connect-timeout nan",
                                 "--node solo --bogus", "--node"}) {
    const NodeRun r = run_node(config + " " + opts, dir);
    EXPECT_EQ(r.status, 2) << opts;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << opts << ": " << r.err;
    EXPECT_EQ(r.err.rfind("wallsync-node: error: ", 0), 0u) << opts << ": " << r.err;
  }
}

TEST(NodeRunCommand, InvalidConfigIsOneLocatedLineAndStatusTwo) {
  const std::string dir = temp_dir();
  std::ofstream(dir + "/bad.toml") << "[cluster]\nnmae = \"x\"\n";
  const NodeRun r = run_node(dir + "/bad.toml --node solo", dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find(dir + "/bad.toml:2:"), std::string::npos) << r.err;
}

TEST(NodeRunCommand, NullBackendRunsTheFramesAndEndsWithTheMastersQuit) {
  const std::string dir = temp_dir();
  const std::string config = write_config(dir, "null");
  testing::ScriptedMaster master;
  testing::FrameScript script;
  NodeRun r;
  std::thread node(
      [&] { r = run_node(config + " --node solo --port " + std::to_string(master.port()), dir); });
  script.run(master, kToken, 3);
  node.join();
  ASSERT_TRUE(script.failure.empty()) << script.failure << "\n" << r.err;
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(script.records.size(), 3u);
  EXPECT_NE(r.err.find("3 frames presented"), std::string::npos) << r.err;
}

TEST(GlNodeRunCommand, GlBackendRendersTheFramesAndSavesTheTileIntoOut) {
  const std::string dir = temp_dir();
  const std::string config = write_config(dir, "gl");
  testing::ScriptedMaster master;
  testing::FrameScript script;
  NodeRun r;
  std::thread node([&] {
    r = run_node(
        config + " --node solo --port " + std::to_string(master.port()) + " --out " + dir + "/out",
        dir);
  });
  script.run(master, kToken, 3);
  node.join();
  ASSERT_TRUE(script.failure.empty()) << script.failure << "\n" << r.err;
  EXPECT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(script.records.size(), 3u);
  for (const auto& [frame, rec] : script.records) EXPECT_GE(rec.ms_gpu, 0.0);
  EXPECT_TRUE(std::filesystem::exists(dir + "/out/tiles/r0c0.png")) << r.err;
}

}  // namespace
}  // namespace wallsync::node
