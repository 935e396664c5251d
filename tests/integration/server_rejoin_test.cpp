// master::Server replacing a joined node's silent connection when the node
// restarts (DESIGN.md, "Failure semantics"), and never a live one.
#include <gtest/gtest.h>

#include <thread>

#include "master/handshake.h"
#include "raw_client.h"
#include "server_fixture.h"

namespace wallsync::integration {
namespace {

using namespace std::chrono_literals;

// Default clock_sync_interval_ms is 250: a joined session silent for 1 s is stale.
constexpr auto kPastStale = 1300ms;

TEST_F(ServerTest, NodeSilentPastTheRejoinLimitIsReplacedByItsNewConnection) {
  RawClient old_conn(server_->port(), 2s);
  ASSERT_TRUE(old_conn.join(hello(0), "").welcomed);
  std::this_thread::sleep_for(kPastStale);
  RawClient fresh(server_->port(), 2s);
  ASSERT_TRUE(fresh.join(hello(0), "").welcomed) << log();
  // The old one is told why, then closed.
  sync::Message m;
  ASSERT_EQ(old_conn.read(m, 3s), RawClient::Read::kMessage);
  ASSERT_TRUE(std::holds_alternative<sync::msg::Quit>(m));
  const std::string why = std::get<sync::msg::Quit>(m).reason;
  EXPECT_NE(why.find("replaced by a new connection from 127.0.0.1:"), std::string::npos) << why;
  EXPECT_NE(why.find("ms of silence"), std::string::npos) << why;
  EXPECT_TRUE(old_conn.wait_closed(3s));
  const auto left = listener_->left();
  ASSERT_EQ(left.size(), 1u);
  EXPECT_EQ(left[0].first, config::NodeId{0});
  EXPECT_EQ(left[0].second, why);
  EXPECT_NE(log().find("replaced by the connection from"), std::string::npos) << log();
  // The new connection is the node now.
  ASSERT_TRUE(fresh.send(sync::msg::TimeRequest{11}));
  ASSERT_TRUE(wait_until([&] { return listener_->message_count() == 1; }, 3000ms));
  EXPECT_EQ(std::get<sync::msg::TimeRequest>(listener_->messages()[0].second).t1_ns, 11);
  EXPECT_TRUE(on_loop([&] { return server_->is_connected(config::NodeId{0}); }));
}

TEST_F(ServerTest, NodeThatKeepsTalkingIsNotReplaced) {
  RawClient first(server_->port(), 2s);
  ASSERT_TRUE(first.join(hello(0), "").welcomed);
  for (int i = 0; i < 13; ++i) {
    ASSERT_TRUE(first.send(sync::msg::TimeRequest{i}));
    std::this_thread::sleep_for(100ms);
  }
  RawClient second(server_->port(), 2s);
  const auto j = second.join(hello(0), "");
  ASSERT_TRUE(j.refused) << "welcomed=" << j.welcomed;
  EXPECT_NE(j.refused->find("already connected"), std::string::npos) << *j.refused;
  EXPECT_TRUE(listener_->left().empty());
  ASSERT_TRUE(first.send(sync::msg::TimeRequest{99}));
  ASSERT_TRUE(wait_until([&] { return listener_->message_count() == 14; }, 3000ms));
}

TEST_F(ServerTest, SilentNodeIsNotReplacedByAHelloForTheWrongTiles) {
  RawClient old_conn(server_->port(), 2s);
  ASSERT_TRUE(old_conn.join(hello(0), "").welcomed);
  std::this_thread::sleep_for(kPastStale);
  // The right token, but tiles the config does not give n0: refused before the
  // live (only quiet) connection is touched.
  auto wrong = hello(0);
  wrong.tiles = {"r0c1"};
  RawClient other(server_->port(), 2s);
  const auto j = other.join(wrong, "");
  ASSERT_TRUE(j.refused) << "welcomed=" << j.welcomed << "\n" << log();
  EXPECT_NE(j.refused->find("must drive tiles [r0c0]"), std::string::npos) << *j.refused;
  EXPECT_TRUE(listener_->left().empty()) << log();
  ASSERT_TRUE(old_conn.send(sync::msg::TimeRequest{5}));
  ASSERT_TRUE(wait_until([&] { return listener_->message_count() == 1; }, 3000ms));
  EXPECT_TRUE(on_loop([&] { return server_->is_connected(config::NodeId{0}); }));
  sync::Message m;
  EXPECT_EQ(old_conn.read(m, 200ms), RawClient::Read::kTimeout);  // no Quit, still open
}

TEST_F(ServerTest, DisconnectReportedFromTheLoopComesBeforeTheNodesNextJoin) {
  RawClient old_conn(server_->port(), 2s);  // never reads: overflows below
  ASSERT_TRUE(old_conn.join(hello(0), "").welcomed);
  RawClient trigger(server_->port(), 2s);
  ASSERT_TRUE(trigger.join(hello(1), "").welcomed);
  std::this_thread::sleep_for(kPastStale);
  RawClient fresh(server_->port(), 2s);
  ASSERT_TRUE(fresh.send(hello(0)));
  sync::Message m;
  ASSERT_EQ(fresh.read(m, 3s), RawClient::Read::kMessage);
  ASSERT_TRUE(std::holds_alternative<sync::msg::Challenge>(m));
  sync::msg::Auth auth;
  auth.mac = master::compute_join_mac("", std::get<sync::msg::Challenge>(m).nonce, "n0");
  // A message from n1 makes the listener overflow n0's queue, as a master's
  // frame output would; its disconnect is reported later, from the loop.
  on_loop([&] {
    listener_->on_message_hook = [this](config::NodeId from) {
      if (from != config::NodeId{1} || listener_->joins() != 2) return;
      const sync::msg::Quit big{std::string(60000, 'x')};
      for (int i = 0; i < 700; ++i) server_->send(config::NodeId{0}, big);
    };
  });
  // Both arrive while the loop is busy, so it handles them in one batch: the
  // overflow first, then n0's new Auth, before the deferred report could run.
  asio::post(io_, [] { std::this_thread::sleep_for(300ms); });
  std::this_thread::sleep_for(50ms);
  ASSERT_TRUE(trigger.send(sync::msg::TimeRequest{1}));
  ASSERT_TRUE(fresh.send(auth));
  ASSERT_EQ(fresh.read(m, 3s), RawClient::Read::kMessage) << log();
  ASSERT_TRUE(std::holds_alternative<sync::msg::Welcome>(m)) << log();
  on_loop([&] { listener_->on_message_hook = nullptr; });
  const auto h = listener_->history();
  ASSERT_EQ(h.size(), 4u) << log();
  EXPECT_EQ(h[0], "joined 0");
  EXPECT_EQ(h[1], "joined 1");
  EXPECT_EQ(h[2].rfind("left 0: send queue over", 0), 0u) << h[2];
  EXPECT_EQ(h[3], "joined 0") << h[2];
  EXPECT_TRUE(on_loop([&] { return server_->is_connected(config::NodeId{0}); }));
  // Nothing more is reported for n0 later.
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(listener_->history().size(), 4u);
}

TEST_F(ServerTest, ReplacedConnectionThatNeverReadsIsClosedWithinASecond) {
  RawClient old_conn(server_->port(), 2s);  // never reads
  ASSERT_TRUE(old_conn.join(hello(0), "").welcomed);
  // Fill the kernel's buffers, then leave MiBs queued in the session.
  const sync::msg::Quit big{std::string(60000, 'x')};
  for (int round = 0; round < 40; ++round) {
    const std::size_t queued = on_loop([&] {
      if (server_->queued_bytes(config::NodeId{0}) < (5u << 20)) {
        for (int i = 0; i < 20; ++i) server_->send(config::NodeId{0}, big);
      }
      return server_->queued_bytes(config::NodeId{0});
    });
    if (queued >= (5u << 20)) break;
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_GE(on_loop([&] { return server_->queued_bytes(config::NodeId{0}); }), 5u << 20);
  std::this_thread::sleep_for(kPastStale);
  RawClient fresh(server_->port(), 2s);
  ASSERT_TRUE(fresh.join(hello(0), "").welcomed) << log();
  // The backlog is dropped and the Quit is not waited for past a short grace:
  // the old socket goes, leaving only the new one.
  EXPECT_TRUE(
      wait_until([&] { return on_loop([&] { return server_->session_count(); }) == 1; }, 1500ms))
      << log();
  EXPECT_NE(log().find("did not take its Quit"), std::string::npos) << log();
  EXPECT_TRUE(old_conn.wait_closed(3s));
  ASSERT_EQ(listener_->left().size(), 1u);
  EXPECT_NE(listener_->left()[0].second.find("replaced by a new connection"), std::string::npos);
}

// Nodes send a TimeRequest at least every 250 ms whatever clock_sync_interval_ms
// says, so a long interval must not stretch the 1 s limit (4 x 1000 ms = 4 s).
class ServerRejoinIntervalTest : public ServerTest {
 protected:
  std::string config_text() override {
    std::string toml = ServerTest::config_text();
    toml.insert(toml.find("[sync]\n") + 7, "clock_sync_interval_ms = 1000\n");
    return toml;
  }
};

TEST_F(ServerRejoinIntervalTest, SilentNodeIsReplacedAfterOneSecondWhateverTheClockSyncInterval) {
  ASSERT_EQ(config_->sync.clock_sync_interval_ms, 1000);
  RawClient old_conn(server_->port(), 2s);
  ASSERT_TRUE(old_conn.join(hello(0), "").welcomed);
  std::this_thread::sleep_for(kPastStale);
  RawClient fresh(server_->port(), 2s);
  const auto j = fresh.join(hello(0), "");
  EXPECT_TRUE(j.welcomed) << (j.refused ? *j.refused : std::string("closed"));
  EXPECT_EQ(listener_->left().size(), 1u);
}

class ServerRejoinTokenTest : public ServerTest {
 protected:
  std::string config_text() override {
    ClusterSpec spec;
    spec.nodes = default_nodes(2);
    spec.token = "right-token";
    return config_toml(spec);
  }
};

TEST_F(ServerRejoinTokenTest, WrongTokenNeverReplacesASilentNode) {
  RawClient old_conn(server_->port(), 2s);
  ASSERT_TRUE(old_conn.join(hello(0), "right-token").welcomed);
  std::this_thread::sleep_for(kPastStale);
  RawClient impostor(server_->port(), 2s);
  const auto j = impostor.join(hello(0), "wrong-token");
  ASSERT_TRUE(j.refused);
  EXPECT_NE(j.refused->find("authentication failed"), std::string::npos) << *j.refused;
  EXPECT_TRUE(listener_->left().empty());
  // The silent node is still there: a message from it still arrives.
  ASSERT_TRUE(old_conn.send(sync::msg::TimeRequest{5}));
  EXPECT_TRUE(wait_until([&] { return listener_->message_count() == 1; }, 3000ms));
}

}  // namespace
}  // namespace wallsync::integration
