// The master's pure pieces: join MAC and handshake steps, launch command
// templates, the launcher's process group, the progress line.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <thread>

#include "cluster_harness.h"
#include "config/config_loader.h"
#include "master/handshake.h"
#include "master/launcher.h"
#include "master/progress.h"

namespace wallsync::integration {
namespace {

using namespace std::chrono_literals;

TEST(JoinMacTest, DependsOnTokenNonceAndNodeName) {
  master::Nonce nonce{};
  nonce[0] = 1;
  const auto mac = master::compute_join_mac("token", nonce, "n0");
  EXPECT_TRUE(master::verify_join_mac("token", nonce, "n0", mac));
  EXPECT_FALSE(master::verify_join_mac("token2", nonce, "n0", mac));
  EXPECT_FALSE(master::verify_join_mac("token", nonce, "n1", mac));
  master::Nonce other = nonce;
  other[31] ^= 0x80;
  EXPECT_FALSE(master::verify_join_mac("token", other, "n0", mac));
}

std::string hex(const master::Mac& mac) {
  std::string out;
  char b[3];
  for (auto v : mac) {
    std::snprintf(b, sizeof b, "%02x", v);
    out += b;
  }
  return out;
}

TEST(JoinMacTest, IsHmacSha256OfNonceThenNameKeyedByToken) {
  // Known answers from an independent HMAC-SHA-256 (Python's hmac module):
  // key "Jefe" (and an empty key), message bytes 0..31 followed by "n0".
  master::Nonce nonce{};
  for (std::size_t i = 0; i < nonce.size(); ++i) nonce[i] = static_cast<std::uint8_t>(i);
  EXPECT_EQ(hex(master::compute_join_mac("Jefe", nonce, "n0")),
            "efae597eec6d8a23688b6319b537e6147dbbaf346fcd5d98887aa6343cb68d1e");
  EXPECT_EQ(hex(master::compute_join_mac("", nonce, "n0")),
            "1473ef0b9830c40fa58bdb9acc37715ae8bf880d4f8a1fae886117399cbb3e30");
}

TEST(JoinMacTest, NoncesAreFreshEachTime) {
  EXPECT_NE(master::make_nonce(), master::make_nonce());
}

TEST(ServerHandshakeTest, HelloThenCorrectAuthJoins) {
  master::ServerHandshake hs("tok", [](const sync::msg::Hello&) -> Result<config::NodeId> {
    return config::NodeId{2};
  });
  sync::msg::Hello hello;
  hello.node_name = "n2";
  auto s1 = hs.on_message(hello);
  ASSERT_EQ(s1.outcome, master::ServerHandshake::Outcome::kContinue);
  const auto& challenge = std::get<sync::msg::Challenge>(*s1.reply);
  sync::msg::Auth auth;
  auth.mac = master::compute_join_mac("tok", challenge.nonce, "n2");
  auto s2 = hs.on_message(auth);
  EXPECT_EQ(s2.outcome, master::ServerHandshake::Outcome::kJoined);
  EXPECT_EQ(s2.node, config::NodeId{2});
  EXPECT_TRUE(hs.finished());
}

TEST(ServerHandshakeTest, RefusedHelloCarriesTheCheckersReason) {
  master::ServerHandshake hs("tok", [](const sync::msg::Hello&) -> Result<config::NodeId> {
    return make_error(ErrorCode::kRefused, "unknown node 'x'");
  });
  auto s = hs.on_message(sync::msg::Hello{});
  EXPECT_EQ(s.outcome, master::ServerHandshake::Outcome::kRefused);
  EXPECT_EQ(std::get<sync::msg::Refuse>(*s.reply).reason, "unknown node 'x'");
}

TEST(ServerHandshakeTest, AuthWithAnotherTokensMacIsRefused) {
  master::ServerHandshake hs("tok", [](const sync::msg::Hello&) -> Result<config::NodeId> {
    return config::NodeId{0};
  });
  sync::msg::Hello hello;
  hello.node_name = "n0";
  const auto nonce = std::get<sync::msg::Challenge>(*hs.on_message(hello).reply).nonce;
  sync::msg::Auth auth;
  auth.mac = master::compute_join_mac("other", nonce, "n0");
  auto s = hs.on_message(auth);
  EXPECT_EQ(s.outcome, master::ServerHandshake::Outcome::kRefused);
  EXPECT_NE(s.reason.find("authentication failed"), std::string::npos);
}

TEST(ServerHandshakeTest, AuthBeforeHelloIsRefused) {
  master::ServerHandshake hs("", [](const sync::msg::Hello&) -> Result<config::NodeId> {
    return config::NodeId{0};
  });
  auto s = hs.on_message(sync::msg::Auth{});
  EXPECT_EQ(s.outcome, master::ServerHandshake::Outcome::kRefused);
  EXPECT_EQ(s.reason, "expected Hello, got Auth");
}

TEST(LaunchCommandTest, SubstitutesHostCommandAndNode) {
  EXPECT_EQ(master::expand_launch_command("ssh -n {host} {command} # {node}", "wall-3",
                                          "'/opt/wallsync-node' 'c.toml'", "n3"),
            "ssh -n wall-3 '/opt/wallsync-node' 'c.toml' # n3");
  // Unknown fields and lone braces are left alone.
  EXPECT_EQ(master::expand_launch_command("{x} {host", "h", "c", "n"), "{x} {host");
}

TEST(LaunchCommandTest, ShellQuoteSurvivesQuotesAndSpaces) {
  EXPECT_EQ(master::shell_quote("a b"), "'a b'");
  EXPECT_EQ(master::shell_quote("it's"), "'it'\\''s'");
}

TEST(LaunchCommandTest, LoopbackNamesAreLocal) {
  EXPECT_TRUE(master::is_local_host("127.0.0.1"));
  EXPECT_TRUE(master::is_local_host("localhost"));
  EXPECT_TRUE(master::is_local_host("::1"));
  EXPECT_FALSE(master::is_local_host("wall-node-1"));
}

// A launcher whose "node executable" is /bin/sh running a script: the script
// gets --node NAME as $1 $2 (the "config" is the script itself) and sleeps, standing in for a node.
class LauncherTest : public ::testing::Test {
 protected:
  void SetUp() override {
    script_ = dir_.str("fake_node.sh");
    std::ofstream(script_) << "echo \"node $2 host=${FAKE_HOST:-local}\"\nexec sleep 30\n";
    ClusterSpec spec;
    spec.nodes = default_nodes(3);
    std::string toml = config_toml(spec);
    // n2 is "remote": started through the launch command template.
    const std::string n2 = "name = \"n2\"\nhost = \"127.0.0.1\"";
    toml.replace(toml.find(n2), n2.size(), "name = \"n2\"\nhost = \"far-host\"");
    toml.replace(toml.find("[cluster]\n"), 10,
                 "[cluster]\nlaunch_command = \"FAKE_HOST={host} {command}\"\ntoken = \"t\"\n");
    // A remote node needs a master address it can reach (the launcher binds nothing).
    const std::string host = "master_host = \"127.0.0.1\"";
    toml.replace(toml.find(host), host.size(), "master_host = \"192.0.2.1\"");
    auto loaded = config::parse_config(toml, "launcher_test.toml");
    ASSERT_TRUE(loaded) << loaded.error().to_string();
    config_ = std::move(loaded).value();
  }
  master::LaunchOptions options() {
    master::LaunchOptions o;
    o.node_exe = "/bin/sh";
    o.config_path = script_;
    o.log_dir = dir_.str("logs");
    return o;
  }
  TempDir dir_{"wallsync-launcher"};
  std::string script_;
  std::optional<config::Config> config_;
};

TEST_F(LauncherTest, StartsEveryNodeInOneGroupWithItsOwnLog) {
  master::Launcher launcher(*config_, options());
  ASSERT_TRUE(launcher.start_all());
  EXPECT_EQ(launcher.running_count(), 3u);
  const pid_t group = launcher.process_group();
  for (std::uint32_t i = 0; i < 3; ++i) {
    const pid_t pid = *launcher.pid_of(config::NodeId{i});
    EXPECT_EQ(getpgid(pid), group);
    EXPECT_EQ(read_pid_file(dir_.str("logs/n" + std::to_string(i) + ".pid")), pid);
  }
  const auto log_of = [&](int i) { return read_file(dir_.str("logs/n" + std::to_string(i) + ".log")); };
  ASSERT_TRUE(wait_until([&] { return !log_of(0).empty() && !log_of(2).empty(); }, 3000ms));
  EXPECT_EQ(log_of(0), "node n0 host=local\n");
  EXPECT_EQ(log_of(2), "node n2 host=far-host\n");  // through the template
  launcher.stop_all(1s);
  EXPECT_EQ(launcher.running_count(), 0u);
  EXPECT_FALSE(group_alive(group));
}

TEST_F(LauncherTest, ReapReportsAKilledNodeAndItCanBeRestarted) {
  master::Launcher launcher(*config_, options());
  ASSERT_TRUE(launcher.start_all());
  const pid_t victim = *launcher.pid_of(config::NodeId{1});
  kill(victim, SIGKILL);
  std::vector<master::ChildExit> exits;
  ASSERT_TRUE(wait_until([&] {
    auto e = launcher.reap();
    exits.insert(exits.end(), e.begin(), e.end());
    return !exits.empty();
  }, 3000ms));
  ASSERT_EQ(exits.size(), 1u);
  EXPECT_EQ(exits[0].node, config::NodeId{1});
  EXPECT_EQ(exits[0].describe().rfind("killed by signal 9", 0), 0u) << exits[0].describe();
  // The group outlives its members, so the restarted node joins it again.
  ASSERT_TRUE(launcher.start_node(config::NodeId{1}));
  EXPECT_EQ(getpgid(*launcher.pid_of(config::NodeId{1})), launcher.process_group());
  EXPECT_FALSE(launcher.start_node(config::NodeId{1}));  // already running
}

TEST_F(LauncherTest, StopAllLeavesNoProcessEvenIfANodeIgnoresSigterm) {
  std::ofstream(script_) << "trap '' TERM\nsleep 30 & wait\nsleep 30\n";
  master::Launcher launcher(*config_, options());
  ASSERT_TRUE(launcher.start_all());
  const pid_t group = launcher.process_group();
  std::this_thread::sleep_for(100ms);  // let the traps be installed
  launcher.stop_all(200ms);
  EXPECT_FALSE(group_alive(group));
}

TEST_F(LauncherTest, MissingExecutableIsReportedInTheNodeLog) {
  auto o = options();
  o.node_exe = dir_.str("no-such-node");
  master::Launcher launcher(*config_, o);
  ASSERT_TRUE(launcher.start_node(config::NodeId{0}));
  std::vector<master::ChildExit> exits;
  ASSERT_TRUE(wait_until([&] {
    auto e = launcher.reap();
    exits.insert(exits.end(), e.begin(), e.end());
    return !exits.empty();
  }, 3000ms));
  EXPECT_EQ(exits[0].describe(), "exited with status 127");
  EXPECT_NE(read_file(dir_.str("logs/n0.log")).find("cannot run"), std::string::npos);
}

TEST(ProgressTest, LineShowsFrameRateSkewAndNodes) {
  master::ProgressSnapshot s;
  s.frame = 120;
  s.total = 600;
  s.achieved_hz = 59.94;
  s.worst_skew_us = 35.4;
  s.nodes_up = 3;
  s.nodes_total = 4;
  s.nodes_dropped = 1;
  EXPECT_EQ(master::format_progress(s), "frame 120/600  59.9 Hz  skew max 35 us  nodes 3/4 up, 1 dropped");
  s.total.reset();
  s.total_s = 10.0;
  s.elapsed_s = 2.5;
  s.worst_skew_us.reset();
  EXPECT_EQ(master::format_progress(s), "frame 120  2.5/10.0 s  59.9 Hz  skew max -  nodes 3/4 up, 1 dropped");
}

TEST(ProgressTest, PlainOutputPrintsAtMostOncePerInterval) {
  char* buf = nullptr;
  std::size_t len = 0;
  std::FILE* f = open_memstream(&buf, &len);
  master::ProgressLine line(f, /*tty=*/false, std::chrono::seconds(1));
  master::ProgressSnapshot s;
  line.update(s, sync::from_ns(0));
  line.update(s, sync::from_ns(500'000'000));
  line.update(s, sync::from_ns(1'000'000'000));
  std::fclose(f);
  const std::string out(buf, len);
  std::free(buf);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 2);
  EXPECT_EQ(out.find('\r'), std::string::npos);
}

TEST(ProgressTest, TerminalOutputRedrawsOneLine) {
  char* buf = nullptr;
  std::size_t len = 0;
  std::FILE* f = open_memstream(&buf, &len);
  master::ProgressLine line(f, /*tty=*/true);
  master::ProgressSnapshot s;
  line.update(s, sync::from_ns(0));
  s.frame = 1;
  line.update(s, sync::from_ns(1));
  line.finish();
  std::fclose(f);
  const std::string out(buf, len);
  std::free(buf);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\r'), 2);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1);  // only finish() ends the line
}

}  // namespace
}  // namespace wallsync::integration
