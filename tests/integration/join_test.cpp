// Refused joins against a real `wallsync master` process, through a raw client.
#include <gtest/gtest.h>

#include <csignal>
#include <fstream>

#include <nlohmann/json.hpp>

#include "cluster_harness.h"
#include "raw_client.h"

namespace wallsync::integration {
namespace {

using namespace std::chrono_literals;

class JoinTest : public ::testing::Test {
 protected:
  static constexpr const char* kToken = "s3cret-token";

  void SetUp() override {
    // Every test of the fixture runs its own master; under `ctest -j` they
    // run at once, so each takes a port of its own.
    port_ = free_port();
    ClusterSpec spec;
    spec.port = port_;
    spec.token = kToken;
    spec.handshake_timeout_ms = 300;
    spec.nodes = default_nodes(2);
    const std::string config = write_config(dir_, spec);
    master_ = std::make_unique<ChildProcess>(
        std::vector<std::string>{wallsync_exe(), "master", config, "--out", dir_.str("out"),
                                 "--no-progress"},
        dir_.str("master.log"));
  }
  void TearDown() override {
    EXPECT_FALSE(master_->wait_for(0ms)) << "the master died:\n" << master_->log();
    master_->signal(SIGTERM);
    master_->wait_for(5s);
  }

  sync::msg::Hello hello(const std::string& node, const std::string& tile) const {
    sync::msg::Hello h;
    h.cluster = "itest";
    h.node_name = node;
    h.tiles = {tile};
    return h;
  }

  RawClient::Join join(const sync::msg::Hello& h, const std::string& token) {
    RawClient c(port_, 5s);
    EXPECT_TRUE(c.connected());
    return c.join(h, token);
  }

  // The master logs every refusal with its reason.
  bool master_logged(const std::string& text) {
    return wait_until([&] { return master_->log().find(text) != std::string::npos; }, 2000ms);
  }

  TempDir dir_{"wallsync-join"};
  std::uint16_t port_ = 0;
  std::unique_ptr<ChildProcess> master_;
};

TEST_F(JoinTest, WrongTokenIsRefusedAsFailedAuthentication) {
  const auto j = join(hello("n0", "r0c0"), "not-the-token");
  ASSERT_TRUE(j.refused) << "closed=" << j.closed;
  EXPECT_NE(j.refused->find("authentication failed"), std::string::npos) << *j.refused;
  EXPECT_TRUE(master_logged("authentication failed")) << master_->log();
}

TEST_F(JoinTest, WrongProtocolVersionIsRefusedNamingTheVersion) {
  auto h = hello("n0", "r0c0");
  h.protocol_version = 99;
  const auto j = join(h, kToken);
  ASSERT_TRUE(j.refused);
  EXPECT_NE(j.refused->find("99"), std::string::npos) << *j.refused;
  EXPECT_NE(j.refused->find("version"), std::string::npos) << *j.refused;
  EXPECT_TRUE(master_logged(*j.refused)) << master_->log();
}

TEST_F(JoinTest, UnknownNodeIsRefusedNamingTheNode) {
  const auto j = join(hello("n9", "r0c0"), kToken);
  ASSERT_TRUE(j.refused);
  EXPECT_NE(j.refused->find("n9"), std::string::npos) << *j.refused;
  EXPECT_NE(j.refused->find("unknown"), std::string::npos) << *j.refused;
  EXPECT_TRUE(master_logged(*j.refused)) << master_->log();
}

TEST_F(JoinTest, SecondConnectionForAConnectedNodeIsRefusedAsDuplicate) {
  RawClient first(port_, 5s);
  ASSERT_TRUE(first.connected());
  const auto j1 = first.join(hello("n0", "r0c0"), kToken);
  ASSERT_TRUE(j1.welcomed) << j1.refused.value_or("(closed)");
  const auto j2 = join(hello("n0", "r0c0"), kToken);
  ASSERT_TRUE(j2.refused);
  EXPECT_NE(j2.refused->find("already connected"), std::string::npos) << *j2.refused;
  EXPECT_TRUE(master_logged("already connected")) << master_->log();
}

// A Hello that never authenticates claims nothing: the real node joins
// meanwhile (it was refused as "already connected" and exited 2).
TEST_F(JoinTest, AConnectionThatNeverAuthenticatesDoesNotLockTheNodeOut) {
  RawClient holder(port_, 5s);
  ASSERT_TRUE(holder.connected());
  ASSERT_TRUE(holder.send(hello("n0", "r0c0")));
  sync::Message challenge;
  ASSERT_EQ(holder.read(challenge, 2s), RawClient::Read::kMessage);
  ASSERT_TRUE(std::holds_alternative<sync::msg::Challenge>(challenge));
  const auto j = join(hello("n0", "r0c0"), kToken);  // within the 300 ms handshake timeout
  EXPECT_TRUE(j.welcomed) << j.refused.value_or("(closed)");
}

// A node started from a copy of the config with another refresh rate joined
// and never locked to the house sync, and neither side said why.
TEST_F(JoinTest, ANodeWhoseConfigHasAnotherRefreshRateSaysSoAndExitsTwo) {
  TempDir other("wallsync-join-120");
  ClusterSpec spec;
  spec.port = port_;
  spec.token = kToken;
  spec.refresh_hz = 120.0;
  spec.nodes = default_nodes(2);
  ChildProcess node({node_exe(), write_config(other, spec), "--node", "n0"}, other.str("n0.log"));
  ASSERT_TRUE(node.wait_for(20s)) << node.log();
  EXPECT_EQ(node.exit_code(), 2) << node.log();
  EXPECT_NE(node.log().find("error: the master's house sync runs at 60 Hz, this node's config says "
                            "display.refresh_hz = 120"),
            std::string::npos)
      << node.log();
  EXPECT_TRUE(master_logged("display.refresh_hz = 120")) << master_->log();
}

// Malformed input from a joined node: it is told why before the connection
// closes (it read "master gone"), and the master's line names node, frame and cause.
TEST_F(JoinTest, AJoinedNodeSendingGarbageIsToldWhyAndTheMasterNamesItsFrame) {
  RawClient c(port_, 5s);
  ASSERT_TRUE(c.connected());
  ASSERT_TRUE(c.join(hello("n0", "r0c0"), kToken).welcomed);
  const std::vector<std::uint8_t> garbage(16, 0xAB);
  ASSERT_TRUE(c.send_bytes(garbage));
  sync::Message m;
  sync::msg::Quit quit;
  bool got_quit = false;
  while (!got_quit && c.read(m, 3s) == RawClient::Read::kMessage) {
    if (const auto* q = std::get_if<sync::msg::Quit>(&m)) {
      quit = *q;
      got_quit = true;
    }
  }
  ASSERT_TRUE(got_quit);
  EXPECT_TRUE(quit.failed);
  EXPECT_EQ(quit.reason.rfind("malformed input: bad magic", 0), 0u) << quit.reason;
  EXPECT_TRUE(
      master_logged("master: frame 0: node 'n0' left (disconnected: malformed input: bad magic"))
      << master_->log();
}

// A node of another protocol version (in the header, where a newer build
// puts it): refused with the reason, which it reads whatever its version.
// The master used to close without a word, and the node retried for 30 s.
TEST_F(JoinTest, AHelloOfAnotherVersionInItsHeaderIsRefusedNamingTheVersion) {
  RawClient c(port_, 5s);
  ASSERT_TRUE(c.connected());
  auto h = hello("n0", "r0c0");
  h.protocol_version = 9;
  auto bytes = sync::encode(h);
  bytes[4] = 9;  // the header's version
  ASSERT_TRUE(c.send_bytes(bytes));
  sync::Message m;
  ASSERT_EQ(c.read(m, 3s), RawClient::Read::kMessage);  // a Refuse of any version is read
  ASSERT_TRUE(std::holds_alternative<sync::msg::Refuse>(m));
  EXPECT_EQ(std::get<sync::msg::Refuse>(m).reason,
            "protocol version 9 is not supported (master speaks 4)");
  EXPECT_TRUE(c.wait_closed(3s));
  EXPECT_TRUE(master_logged("protocol version 9 is not supported")) << master_->log();
}

// A peer's node name went into the master's log whole and raw: one refusal
// spread over many lines, 65 KB long.
TEST_F(JoinTest, ARefusedNameWithANewlineIsLoggedOnOneShortLine) {
  const auto j = join(hello("evil\nname" + std::string(5000, 'x'), "r0c0"), kToken);
  ASSERT_TRUE(j.refused);
  ASSERT_TRUE(master_logged("refused connection from")) << master_->log();
  const std::string log = master_->log();
  const std::size_t at = log.find("refused connection from");
  const std::string line = log.substr(at, log.find('\n', at) - at);
  EXPECT_NE(line.find("(node 'evil\\x0anamexxx"), std::string::npos) << line;
  EXPECT_LT(line.size(), 600u) << line;
}

TEST_F(JoinTest, TilesThatDoNotMatchTheConfigAreRefused) {
  const auto j = join(hello("n0", "r0c1"), kToken);
  ASSERT_TRUE(j.refused);
  EXPECT_NE(j.refused->find("tile"), std::string::npos) << *j.refused;
}

TEST_F(JoinTest, WrongClusterNameIsRefused) {
  auto h = hello("n0", "r0c0");
  h.cluster = "other-wall";
  const auto j = join(h, kToken);
  ASSERT_TRUE(j.refused);
  EXPECT_NE(j.refused->find("other-wall"), std::string::npos) << *j.refused;
}

TEST_F(JoinTest, SilentConnectionIsClosedAfterTheHandshakeTimeout) {
  RawClient silent(port_, 5s);
  ASSERT_TRUE(silent.connected());
  EXPECT_TRUE(silent.wait_closed(5s));
  EXPECT_TRUE(master_logged("no handshake within 300 ms")) << master_->log();
  // The master still takes a proper join afterwards.
  const auto j = join(hello("n1", "r0c1"), kToken);
  EXPECT_TRUE(j.welcomed) << j.refused.value_or("(closed)");
}

// The master's answers to a peer that sends but never reads pile up past the
// send queue bound; that node is dropped (reported from the loop, not from
// inside the send that overflowed) and the run's reports stay whole.
TEST(MasterOverflowTest, NodeThatNeverReadsIsDroppedAndTheReportsStayWhole) {
  TempDir dir("wallsync-overflow");
  ClusterSpec spec;
  spec.nodes = default_nodes(2);
  const std::string config = write_config(dir, spec);
  const std::string out = dir.str("out");
  ChildProcess master({wallsync_exe(), "master", config, "--out", out, "--no-progress"},
                      dir.str("master.log"));
  RawClient c(spec.port, 5s);
  ASSERT_TRUE(c.connected());
  sync::msg::Hello h;
  h.cluster = "itest";
  h.node_name = "n0";
  h.tiles = {"r0c0"};
  ASSERT_TRUE(c.join(h, "").welcomed);
  // Each TimeRequest gets a longer TimeResponse: ~800k of them are well past
  // the 8 MiB queue plus what the socket buffers hold.
  std::vector<std::uint8_t> batch;
  for (int i = 0; i < 10000; ++i) sync::encode_to(sync::msg::TimeRequest{i + 1}, batch);
  for (int i = 0; i < 80 && c.send_bytes(batch); ++i) {
  }
  const auto logged = [&](const std::string& text) {
    return wait_until([&] { return master.log().find(text) != std::string::npos; }, 5000ms);
  };
  EXPECT_TRUE(logged("send queue over")) << master.log();
  EXPECT_TRUE(logged("node 'n0' left (disconnected: send queue over")) << master.log();
  ASSERT_FALSE(master.wait_for(0ms)) << "the master died:\n" << master.log();
  // The master still takes a join, and ends in order.
  RawClient other(spec.port, 5s);
  h.node_name = "n1";
  h.tiles = {"r0c1"};
  EXPECT_TRUE(other.join(h, "").welcomed);
  master.signal(SIGTERM);
  ASSERT_TRUE(master.wait_for(10s)) << master.log();
  EXPECT_EQ(master.exit_code(), 0) << master.log();
  const auto summary = nlohmann::json::parse(read_file(out + "/summary.json"), nullptr, false);
  ASSERT_FALSE(summary.is_discarded()) << read_file(out + "/summary.json");
  EXPECT_EQ(summary["nodes"]["n0"]["status"], "disconnected") << summary.dump(2);
  int left = 0;  // it was joining, not in the wall: "left", said once
  for (const auto& e : summary["cluster"]["events"]) {
    left += e.value("kind", "") == "left" && e.value("node", "") == "n0";
    EXPECT_NE(e.value("kind", ""), "dropped") << summary.dump(2);
  }
  EXPECT_EQ(left, 1) << summary.dump(2);
  const std::string text = master.log();
  const auto first = text.find("node 'n0' left (disconnected");
  EXPECT_EQ(text.find("node 'n0' left (disconnected", first + 1), std::string::npos) << text;
}

TEST(MasterStartTest, NonLoopbackAddressWithoutTokenIsRefusedAtStart) {
  TempDir dir("wallsync-bind");
  ClusterSpec spec;
  spec.nodes = default_nodes(1);
  std::string toml = config_toml(spec);
  const std::string from = "master_host = \"127.0.0.1\"";
  toml.replace(toml.find(from), from.size(), "master_host = \"0.0.0.0\"");
  const std::string config = dir.str("cluster.toml");
  std::ofstream(config) << toml;
  ChildProcess master({wallsync_exe(), "master", config, "--out", dir.str("out")},
                      dir.str("master.log"));
  ASSERT_TRUE(master.wait_for(10s));
  EXPECT_EQ(master.exit_code(), 2);
  EXPECT_NE(master.log().find("token"), std::string::npos) << master.log();
}

}  // namespace
}  // namespace wallsync::integration
