// The master's pure pieces: join MAC and handshake steps, launch command
// templates, the launcher's process group, the progress line.
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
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
  EXPECT_NE(sync::make_join_nonce(), sync::make_join_nonce());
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
  // Quoted once more, as one word: ssh joins its arguments for the remote shell.
  EXPECT_EQ(master::expand_launch_command("ssh {host} {quoted_command}", "h", "'/a b/x' y", "n"),
            R"(ssh h ''\''/a b/x'\'' y')");
}

TEST(LaunchCommandTest, ShellQuoteSurvivesQuotesAndSpaces) {
  EXPECT_EQ(master::shell_quote("a b"), "'a b'");
  EXPECT_EQ(master::shell_quote("it's"), "'it'\\''s'");
}

TEST(LaunchCommandTest, LoopbackNamesAreLocal) {
  EXPECT_TRUE(master::is_local_host("127.0.0.1"));
  EXPECT_TRUE(master::is_local_host("localhost"));
  EXPECT_TRUE(master::is_local_host("::1"));
  EXPECT_TRUE(master::is_local_host(""));
  // What the config calls loopback is launched here, not through ssh.
  for (const char* host : {"LOCALHOST", "127.0.0.2", "127.1", "::ffff:127.0.0.1"})
    EXPECT_TRUE(master::is_local_host(host)) << host;
  EXPECT_FALSE(master::is_local_host("wall-node-1"));
  EXPECT_FALSE(master::is_local_host("10.0.0.7"));
  EXPECT_FALSE(master::is_local_host("127.evil.example"));
}

TEST(LaunchCommandTest, ExecFormPutsExecAfterLeadingAssignments) {
  EXPECT_EQ(master::exec_form("ssh -n wall-3 'node' 'c.toml'"),
            "exec ssh -n wall-3 'node' 'c.toml'");
  EXPECT_EQ(master::exec_form("FAKE_HOST=h cmd"), "FAKE_HOST=h exec cmd");
  EXPECT_EQ(master::exec_form("A='x y' B=\"p \\\" q\" C=a\\ b ssh h"),
            "A='x y' B=\"p \\\" q\" C=a\\ b exec ssh h");
  EXPECT_EQ(master::exec_form("'/opt/my ssh' h=1"), "exec '/opt/my ssh' h=1");
  EXPECT_EQ(master::exec_form("exec ssh h"), "exec ssh h");
  EXPECT_EQ(master::exec_form("A='open ssh h"), "A='open ssh h");  // sh reports the quote
  // Redirections, expansions, quoted control characters and comments keep it simple.
  EXPECT_EQ(master::exec_form("ssh h 'a; b' \"c | d\" e\\;f 2>&1 >|log <&0 # x; y"),
            "exec ssh h 'a; b' \"c | d\" e\\;f 2>&1 >|log <&0 # x; y");
  EXPECT_EQ(master::exec_form("ssh ${SSH_OPTS:-${X}} h c\n"), "exec ssh ${SSH_OPTS:-${X}} h c\n");
  EXPECT_EQ(master::exec_form("ssh a#b c"), "exec ssh a#b c");
  // exec runs programs, not builtins: those stay as they are.
  for (const std::string builtin : {"eval ssh $OPTS h c", "command ssh h c", ". ./env h c",
                                    "FAKE=1 builtin ssh h"}) {
    EXPECT_EQ(master::exec_form(builtin), builtin) << builtin;
  }
  EXPECT_EQ(master::exec_form("evaluate h"), "exec evaluate h");
}

TEST(LaunchCommandTest, RunsAsExecOnlyWhereItsProgramReplacesTheShell) {
  // A builtin as the command word used to pass for one simple command, with no warning.
  for (const std::string yes : {"ssh -n h c", "FAKE=1 ssh h c", "exec ssh h c", "A=1 exec ssh h"})
    EXPECT_TRUE(master::runs_as_exec(yes)) << yes;
  for (const std::string no :
       {"eval ssh h c", "command ssh h c", ". ./env h c", "cd /x && ssh h c"})
    EXPECT_FALSE(master::runs_as_exec(no)) << no;
}

TEST(LaunchCommandTest, ExecFormLeavesCompoundCommandsToTheShell) {
  // `exec` there would replace the shell with the first command only.
  for (const std::string compound :
       {"cd /x && ssh h c", "sleep 1; ssh h c", "( ssh h c )", "{ ssh h c; }", "ssh h c &",
        "ssh h c | tee log", "ssh h c || true", "cd /x\nssh h c", "ssh `hostname` c",
        "ssh $(cat host) c", "ssh \"$(cat host)\" c", "ssh ${H:-$(cat host)} c", "! ssh h c",
        "A=1 ! ssh h c", "ssh h c # x\nrm f", "A='x;y' cd /x&&ssh h c", "ssh h\\\nc; x"}) {
    EXPECT_FALSE(master::is_simple_command(compound)) << compound;
    EXPECT_EQ(master::exec_form(compound), compound);
  }
  EXPECT_TRUE(master::is_simple_command("A='x;y' ssh h c"));
  EXPECT_TRUE(master::is_simple_command("ssh h\\\nc"));  // a line continuation
  EXPECT_TRUE(master::is_simple_command("ssh !h c"));
}

// A launcher whose "node executable" is /bin/sh running a script: the script
// gets --node NAME as $1 $2 (the "config" is the script itself) and sleeps, standing in for a node.
class LauncherTest : public ::testing::Test {
 protected:
  void SetUp() override {
    script_ = dir_.str("fake_node.sh");
    std::ofstream(script_) << "echo \"node $2 host=${FAKE_HOST:-local}\"\nexec sleep 30\n";
    config_ = make_config("FAKE_HOST={host} {command}");
    ASSERT_TRUE(config_);
  }
  // Three nodes; n2 is "remote": started through `launch_command`.
  std::optional<config::Config> make_config(const std::string& launch_command) {
    ClusterSpec spec;
    spec.nodes = default_nodes(3);
    std::string toml = config_toml(spec);
    const std::string n2 = "name = \"n2\"\nhost = \"127.0.0.1\"";
    toml.replace(toml.find(n2), n2.size(), "name = \"n2\"\nhost = \"far-host\"");
    toml.replace(toml.find("[cluster]\n"), 10,
                 "[cluster]\nlaunch_command = \"" + launch_command + "\"\ntoken = \"t\"\n");
    // A remote node needs a master address it can reach (the launcher binds nothing).
    const std::string host = "master_host = \"127.0.0.1\"";
    toml.replace(toml.find(host), host.size(), "master_host = \"192.0.2.1\"");
    auto loaded = config::parse_config(toml, "launcher_test.toml");
    if (!loaded) {
      ADD_FAILURE() << loaded.error().to_string();
      return std::nullopt;
    }
    return std::move(loaded).value();
  }
  // A stand-in for ssh: records its pid and arguments, then becomes the node
  // command (exec), so the process the template started stays alive, as ssh does.
  std::string fake_ssh_template() {
    const std::string ssh = dir_.str("fake_ssh");
    std::ofstream(ssh) << "#!/bin/sh\npwd > '" << dir_.str("ssh.pwd") << "'\necho \"$@\" > '"
                       << dir_.str("ssh.args") << "'\necho $$ > '" << dir_.str("ssh.pid")
                       << "'\nshift\nexec \"$@\"\n";
    std::filesystem::permissions(ssh, std::filesystem::perms::owner_all);
    return "'" + ssh + "' {host} {command}";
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

// The parent pid from /proc/PID/stat ("pid (comm) state ppid ..."); 0 when gone.
pid_t parent_of(pid_t pid) {
  const std::string stat = read_file("/proc/" + std::to_string(pid) + "/stat");
  const std::size_t close = stat.rfind(')');
  if (close == std::string::npos) return 0;
  char state = 0;
  int ppid = 0;
  if (std::sscanf(stat.c_str() + close + 1, " %c %d", &state, &ppid) != 2) return 0;
  return static_cast<pid_t>(ppid);
}

TEST_F(LauncherTest, StartsEveryNodeInOneGroupWithItsOwnLog) {
  std::filesystem::create_directories(dir_.str("logs"));
  std::ofstream(dir_.str("logs/n0.log")) << "a line of an earlier run in this folder\n";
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
  ASSERT_TRUE(wait_until([&] { return !read_file(dir_.str("logs/n1.log")).empty(); }, 3000ms));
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
  // The restart's log follows the first start's in the same file.
  const std::string both = "node n1 host=local\nnode n1 host=local\n";
  EXPECT_TRUE(wait_until([&] { return read_file(dir_.str("logs/n1.log")) == both; }, 3000ms))
      << read_file(dir_.str("logs/n1.log"));
  launcher.stop_all(1s);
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

TEST_F(LauncherTest, StopAllEndsAStoppedNodeWithSigtermNotAfterTheGrace) {
  master::Launcher launcher(*config_, options());
  ASSERT_TRUE(launcher.start_all());
  kill(*launcher.pid_of(config::NodeId{1}), SIGSTOP);
  const auto t0 = std::chrono::steady_clock::now();
  launcher.stop_all(20s);
  // Held to the grace, SIGTERM would wait pending in the stopped node for all 20 s.
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 10s);
  EXPECT_EQ(launcher.running_count(), 0u);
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

// Everything written to `f` so far.
std::string contents(std::FILE* f) {
  std::fflush(f);
  std::rewind(f);
  std::string out;
  for (int c; (c = std::fgetc(f)) != EOF;) out += static_cast<char>(c);
  return out;
}

TEST_F(LauncherTest, RemoteTemplateProgramIsTheLaunchersDirectChild) {
  const auto config = make_config(fake_ssh_template());
  ASSERT_TRUE(config);
  std::FILE* notices = std::tmpfile();
  ASSERT_NE(notices, nullptr);
  auto o = options();
  o.notice_out = notices;
  master::Launcher launcher(*config, o);
  ASSERT_TRUE(launcher.start_node(config::NodeId{2}));
  const pid_t child = *launcher.pid_of(config::NodeId{2});
  ASSERT_TRUE(wait_until([&] { return read_pid_file(dir_.str("ssh.pid")).has_value(); }, 3000ms));
  // No shell in between: the launcher's child is the template's program itself.
  EXPECT_EQ(*read_pid_file(dir_.str("ssh.pid")), child);
  EXPECT_EQ(parent_of(child), getpid());
  EXPECT_EQ(getpgid(child), launcher.process_group());
  EXPECT_EQ(read_file(dir_.str("ssh.args")), "far-host /bin/sh " + script_ + " --node n2\n");
  ASSERT_TRUE(wait_until([&] { return !read_file(dir_.str("logs/n2.log")).empty(); }, 3000ms));
  EXPECT_EQ(read_file(dir_.str("logs/n2.log")), "node n2 host=local\n");
  EXPECT_EQ(contents(notices), "");  // one simple command: nothing to say
  std::fclose(notices);
  const pid_t group = launcher.process_group();
  launcher.stop_all(1s);
  EXPECT_FALSE(group_alive(group));
}

// ssh joins its arguments into one line for the remote shell, which splits it
// again: {command} lost its quoting there, so a config path with a space broke.
TEST_F(LauncherTest, AQuotedCommandReachesTheNodeWholeThroughASshLikeShell) {
  const std::string spaced = dir_.str("my wall");
  std::filesystem::create_directories(spaced);
  const std::string script = spaced + "/fake node.sh";
  std::filesystem::copy_file(script_, script);
  const std::string ssh = dir_.str("joining_ssh");
  std::ofstream(ssh)
      << "#!/bin/sh\nshift\nexec /bin/sh -c \"$*\"\n";  // as ssh: args joined, a shell splits
  std::filesystem::permissions(ssh, std::filesystem::perms::owner_all);
  auto cfg = make_config("'" + ssh + "' {host} {quoted_command}");
  ASSERT_TRUE(cfg);
  master::LaunchOptions o = options();
  o.config_path = script;
  master::Launcher launcher(*cfg, o);
  ASSERT_TRUE(launcher.start_node(config::NodeId{2}));
  EXPECT_TRUE(wait_until(
      [&] { return read_file(dir_.str("logs/n2.log")) == "node n2 host=local\n"; }, 3000ms))
      << read_file(dir_.str("logs/n2.log"));
  launcher.stop_all(1s);
}

TEST_F(LauncherTest, CompoundTemplateRunsWholeAndSaysThePidIsTheShells) {
  for (const std::string prefix : {"cd /tmp && ", "cd /tmp; ", "cd /tmp\n"}) {
    SCOPED_TRACE(prefix);
    const std::string tmpl = fake_ssh_template();
    // A newline in a TOML basic string is written \n.
    const std::string escaped = prefix.back() == '\n' ? "cd /tmp\\n" : prefix;
    const auto config = make_config(escaped + tmpl);
    ASSERT_TRUE(config);
    std::filesystem::remove(dir_.str("ssh.pid"));
    std::filesystem::remove(dir_.str("logs/n2.log"));
    std::FILE* notices = std::tmpfile();
    ASSERT_NE(notices, nullptr);
    auto o = options();
    o.notice_out = notices;
    master::Launcher launcher(*config, o);
    ASSERT_TRUE(launcher.start_node(config::NodeId{2}));
    // The whole template ran: the directory change, then the program, then the node.
    ASSERT_TRUE(wait_until([&] { return read_pid_file(dir_.str("ssh.pid")).has_value(); }, 3000ms));
    const pid_t ssh = *read_pid_file(dir_.str("ssh.pid"));
    EXPECT_EQ(read_file(dir_.str("ssh.pwd")), "/tmp\n");
    EXPECT_EQ(read_file(dir_.str("ssh.args")), "far-host /bin/sh " + script_ + " --node n2\n");
    ASSERT_TRUE(wait_until([&] { return !read_file(dir_.str("logs/n2.log")).empty(); }, 3000ms));
    EXPECT_EQ(read_file(dir_.str("logs/n2.log")), "node n2 host=local\n");
    EXPECT_EQ(getpgid(ssh), launcher.process_group());
    // A restart in the same run does not repeat the notice.
    kill(*launcher.pid_of(config::NodeId{2}), SIGKILL);
    ASSERT_TRUE(wait_until([&] { return !launcher.reap().empty(); }, 3000ms));
    ASSERT_TRUE(launcher.start_node(config::NodeId{2}));
    const std::string said = contents(notices);
    std::fclose(notices);
    EXPECT_EQ(said,
              "launch: cluster.launch_command is not one simple command (or its command word is "
              "a shell builtin), so it runs under /bin/sh -c without exec: a node's .pid file "
              "names that shell, not the template's program\n");
    const pid_t group = launcher.process_group();
    launcher.stop_all(1s);
    EXPECT_FALSE(group_alive(group));
    EXPECT_TRUE(gone_or_reaped(ssh));
  }
}

TEST_F(LauncherTest, RemoteTemplateProgramDiesWithAKilledLauncher) {
  install_subreaper();  // the orphaned program is handed here, so it can be reaped
  // One simple command (its program is the launcher's child, with PDEATHSIG),
  // and a compound one (its program is the shell's child: the group's anchor kills it).
  for (const std::string prefix : {"", "cd /tmp && "}) {
    SCOPED_TRACE(prefix);
    std::filesystem::remove(dir_.str("ssh.pid"));
    const auto config = make_config(prefix + fake_ssh_template());
    ASSERT_TRUE(config);
    master::LaunchOptions launch_options = options();
    launch_options.notice_out = nullptr;
    const pid_t launcher_pid = fork();
    ASSERT_GE(launcher_pid, 0);
    if (launcher_pid == 0) {  // the launching process, to be killed with SIGKILL
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      master::Launcher launcher(*config, launch_options);
      if (!launcher.start_node(config::NodeId{2})) _exit(1);
      for (;;) pause();
    }
    // Whatever happens below, neither process outlives the test.
    struct Cleanup {
      pid_t launcher;
      std::optional<pid_t> ssh;
      ~Cleanup() {
        for (const std::optional<pid_t> pid : {std::optional<pid_t>(launcher), ssh}) {
          if (pid && *pid > 0 && !gone_or_reaped(*pid)) {
            kill(*pid, SIGKILL);
            waitpid(*pid, nullptr, 0);
          }
        }
      }
    } cleanup{launcher_pid, std::nullopt};
    ASSERT_TRUE(wait_until([&] { return read_pid_file(dir_.str("ssh.pid")).has_value(); }, 3000ms));
    const pid_t ssh = *read_pid_file(dir_.str("ssh.pid"));
    cleanup.ssh = ssh;
    const pid_t group = getpgid(ssh);
    // (A compound template's program is the shell's child here; a shell that
    // exec'd its last command would make it the launcher's.)
    if (prefix.empty()) {
      EXPECT_EQ(parent_of(ssh), launcher_pid);
    }
    kill(launcher_pid, SIGKILL);
    ASSERT_EQ(waitpid(launcher_pid, nullptr, 0), launcher_pid);
    cleanup.launcher = 0;  // reaped: its pid may be reused
    EXPECT_TRUE(wait_until([&] { return gone_or_reaped(ssh); }, 1000ms))
        << "pid " << ssh << " outlived its launcher";
    EXPECT_TRUE(wait_until([&] {
      reap_group(group);  // the anchor and the shell, orphaned to us
      return !group_alive(group);
    }, 1000ms));
  }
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
  s.nodes_up = 0;
  s.nodes_joining = 3;  // locking genlock before the first frame
  EXPECT_EQ(master::format_progress(s), "frame 120/600  59.9 Hz  skew max 35 us  nodes 0/4 up, 1 dropped, 3 joining");
  s.nodes_joining = 2;
  s.nodes_absent = 1;  // never connected
  EXPECT_EQ(master::format_progress(s),
            "frame 120/600  59.9 Hz  skew max 35 us  nodes 0/4 up, 1 dropped, 2 joining, 1 absent");
  s.nodes_absent = 0;
  s.nodes_up = 3;
  s.nodes_joining = 0;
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
