// master::Server in-process, on a real loopback socket, against raw clients:
// framing, handshake, and that one bad or slow connection never hurts another.
#include "master/server.h"

#include <gtest/gtest.h>

#include <asio.hpp>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <functional>
#include <future>
#include <mutex>
#include <sstream>
#include <thread>

#include "config/config_loader.h"
#include "master/handshake.h"
#include "cluster_harness.h"
#include "raw_client.h"

namespace wallsync::integration {
namespace {

using namespace std::chrono_literals;

// Accepts every configured node; records what reached it.
class RecordingListener final : public master::ServerListener {
 public:
  explicit RecordingListener(const config::Config& c) : config_(c) {}
  master::Server* server = nullptr;

  Result<config::NodeId> check_hello(const sync::msg::Hello& hello) override {
    if (auto id = config_.find_node(hello.node_name)) return *id;
    return make_error(ErrorCode::kRefused, "unknown node '" + hello.node_name + "'");
  }
  void on_joined(config::NodeId node) override {
    std::lock_guard lock(mu_);
    joined_.push_back(node);
    history_.push_back("joined " + std::to_string(node.value));
    server->send(node, sync::msg::Welcome{node, 0, 16'666'666'666'667, sync::FrameNumber{1}});
  }
  void on_message(config::NodeId node, const sync::Message& m) override {
    {
      std::lock_guard lock(mu_);
      messages_.emplace_back(node, m);
    }
    if (on_message_hook) on_message_hook(node);
  }
  void on_disconnected(config::NodeId node, const std::string& reason) override {
    std::lock_guard lock(mu_);
    left_.emplace_back(node, reason);
    history_.push_back("left " + std::to_string(node.value) + ": " + reason);
    if (inside_send) reported_inside_send = true;
  }
  // Runs on the loop after each message is recorded; set it from the loop.
  std::function<void(config::NodeId from)> on_message_hook;
  // Set by a test around its Server::send calls (on the loop thread).
  std::atomic<bool> inside_send{false};
  std::atomic<bool> reported_inside_send{false};
  std::size_t message_count() {
    std::lock_guard lock(mu_);
    return messages_.size();
  }
  std::vector<std::pair<config::NodeId, sync::Message>> messages() {
    std::lock_guard lock(mu_);
    return messages_;
  }
  std::vector<std::pair<config::NodeId, std::string>> left() {
    std::lock_guard lock(mu_);
    return left_;
  }
  std::size_t joins() {
    std::lock_guard lock(mu_);
    return joined_.size();
  }
  // "joined N" and "left N: reason", in the order the listener heard them.
  std::vector<std::string> history() {
    std::lock_guard lock(mu_);
    return history_;
  }

 private:
  const config::Config& config_;
  std::mutex mu_;
  std::vector<config::NodeId> joined_;
  std::vector<std::pair<config::NodeId, sync::Message>> messages_;
  std::vector<std::pair<config::NodeId, std::string>> left_;
  std::vector<std::string> history_;
};

class ServerTest : public ::testing::Test {
 protected:
  // Runs f on the server's loop thread and waits for it.
  template <typename F>
  auto on_loop(F f) {
    std::packaged_task<decltype(f())()> task(std::move(f));
    auto result = task.get_future();
    asio::post(io_, [&task] { task(); });
    return result.get();
  }

  void SetUp() override {
    ClusterSpec spec;
    spec.nodes = default_nodes(3);
    spec.handshake_timeout_ms = 2000;
    auto loaded = config::parse_config(config_toml(spec), "server_test.toml");
    ASSERT_TRUE(loaded) << loaded.error().to_string();
    config_ = std::move(loaded).value();
    listener_ = std::make_unique<RecordingListener>(*config_);
    master::ServerOptions options;
    options.any_port = true;
    options.log = [this](const std::string& line) {
      std::lock_guard lock(log_mu_);
      log_ += line + "\n";
    };
    server_ = std::make_unique<master::Server>(io_, *config_, *listener_, options);
    listener_->server = server_.get();
    ASSERT_TRUE(server_->start());
    work_.emplace(asio::make_work_guard(io_));
    thread_ = std::thread([this] { io_.run(); });
  }
  void TearDown() override {
    on_loop([this] { server_->stop(); });
    work_.reset();
    io_.stop();
    thread_.join();
  }

  sync::msg::Hello hello(int i) {
    sync::msg::Hello h;
    h.cluster = "itest";
    h.node_name = "n" + std::to_string(i);
    h.tiles = {"r0c" + std::to_string(i)};
    return h;
  }
  std::string log() {
    std::lock_guard lock(log_mu_);
    return log_;
  }

  std::optional<config::Config> config_;
  asio::io_context io_;
  std::optional<asio::executor_work_guard<asio::io_context::executor_type>> work_;
  std::unique_ptr<RecordingListener> listener_;
  std::unique_ptr<master::Server> server_;
  std::thread thread_;
  std::mutex log_mu_;
  std::string log_;
};

TEST_F(ServerTest, JoinedNodeMessagesReachTheListenerInOrder) {
  RawClient c(server_->port(), 2s);
  ASSERT_TRUE(c.join(hello(0), "").welcomed);
  for (int i = 1; i <= 50; ++i) ASSERT_TRUE(c.send(sync::msg::TimeRequest{i}));
  ASSERT_TRUE(wait_until([&] { return listener_->message_count() == 50; }, 3000ms));
  const auto msgs = listener_->messages();
  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(msgs[i].first, config::NodeId{0});
    EXPECT_EQ(std::get<sync::msg::TimeRequest>(msgs[i].second).t1_ns, i + 1);
  }
}

TEST_F(ServerTest, MessageArrivingOneByteAtATimeIsReassembled) {
  RawClient c(server_->port(), 2s);
  ASSERT_TRUE(c.join(hello(1), "").welcomed);
  const auto bytes = sync::encode(sync::msg::Quit{"one byte at a time"});
  for (const std::uint8_t b : bytes) {
    ASSERT_TRUE(c.send_bytes(std::span<const std::uint8_t>(&b, 1)));
    std::this_thread::sleep_for(1ms);
  }
  ASSERT_TRUE(wait_until([&] { return listener_->message_count() == 1; }, 3000ms));
  EXPECT_EQ(std::get<sync::msg::Quit>(listener_->messages()[0].second).reason, "one byte at a time");
}

TEST_F(ServerTest, GarbageClosesOnlyThatConnection) {
  RawClient good(server_->port(), 2s);
  ASSERT_TRUE(good.join(hello(0), "").welcomed);
  RawClient bad(server_->port(), 2s);
  const std::string junk = "GET / HTTP/1.1\r\nHost: wall\r\n\r\n";
  ASSERT_TRUE(bad.send_bytes(std::span(reinterpret_cast<const std::uint8_t*>(junk.data()), junk.size())));
  EXPECT_TRUE(bad.wait_closed(3s));
  EXPECT_NE(log().find("malformed input"), std::string::npos) << log();
  // The joined one still works both ways.
  ASSERT_TRUE(good.send(sync::msg::TimeRequest{7}));
  ASSERT_TRUE(wait_until([&] { return listener_->message_count() == 1; }, 3000ms));
  on_loop([&] { server_->send(config::NodeId{0}, sync::msg::Quit{"still here"}); });
  sync::Message m;
  ASSERT_EQ(good.read(m, 3s), RawClient::Read::kMessage);
  EXPECT_EQ(std::get<sync::msg::Quit>(m).reason, "still here");
  EXPECT_TRUE(listener_->left().empty());
}

TEST_F(ServerTest, OversizedLengthClosesTheConnectionBeforeReadingTheBody) {
  RawClient good(server_->port(), 2s);
  ASSERT_TRUE(good.join(hello(0), "").welcomed);
  RawClient bad(server_->port(), 2s);
  ASSERT_TRUE(bad.join(hello(1), "").welcomed);
  // A valid header announcing a 4 GiB body: rejected from the header alone.
  auto header = sync::encode(sync::msg::Quit{""});
  header.resize(sync::kHeaderBytes);
  header[8] = header[9] = header[10] = header[11] = 0xFF;
  ASSERT_TRUE(bad.send_bytes(header));
  EXPECT_TRUE(bad.wait_closed(3s));
  ASSERT_TRUE(wait_until([&] { return listener_->left().size() == 1; }, 3000ms));
  EXPECT_EQ(listener_->left()[0].first, config::NodeId{1});
  EXPECT_TRUE(on_loop([&] { return server_->is_connected(config::NodeId{0}); }));
  EXPECT_FALSE(on_loop([&] { return server_->is_connected(config::NodeId{1}); }));
}

TEST_F(ServerTest, PeerThatNeverReadsIsClosedWithoutStallingOthers) {
  RawClient slow(server_->port(), 2s);
  ASSERT_TRUE(slow.join(hello(0), "").welcomed);
  RawClient fast(server_->port(), 2s);
  ASSERT_TRUE(fast.join(hello(1), "").welcomed);
  // ~40 MiB to a peer that reads nothing: the socket buffers fill, the queue
  // passes its bound, and that session alone is closed. Each send returns at once.
  const sync::msg::Quit big{std::string(60000, 'x')};
  on_loop([&] {
    listener_->inside_send = true;
    for (int i = 0; i < 700; ++i) server_->send(config::NodeId{0}, big);
    server_->send(config::NodeId{1}, sync::msg::Quit{"for the fast one"});
    listener_->inside_send = false;
    // Closed at once: nothing more is queued to it.
    return server_->is_connected(config::NodeId{0});
  });
  sync::Message m;
  ASSERT_EQ(fast.read(m, 3s), RawClient::Read::kMessage);
  EXPECT_EQ(std::get<sync::msg::Quit>(m).reason, "for the fast one");
  ASSERT_TRUE(wait_until([&] { return !listener_->left().empty(); }, 3000ms)) << log();
  EXPECT_EQ(listener_->left()[0].first, config::NodeId{0});
  EXPECT_NE(listener_->left()[0].second.find("send queue"), std::string::npos);
  // Reported from the loop afterwards, not from inside the send that overflowed:
  // the listener is never re-entered mid-way through its own output.
  EXPECT_FALSE(listener_->reported_inside_send);
  EXPECT_EQ(listener_->left().size(), 1u);
  EXPECT_TRUE(on_loop([&] { return server_->is_connected(config::NodeId{1}); }));
}

TEST_F(ServerTest, OverflowIsReportedOnceEvenWhenMoreIsSentAfterIt) {
  RawClient slow(server_->port(), 2s);
  ASSERT_TRUE(slow.join(hello(0), "").welcomed);
  const sync::msg::Quit big{std::string(60000, 'x')};
  const bool connected_after = on_loop([&] {
    listener_->inside_send = true;
    for (int i = 0; i < 700; ++i) server_->send(config::NodeId{0}, big);
    server_->close_after_flush(config::NodeId{0});
    listener_->inside_send = false;
    return server_->is_connected(config::NodeId{0});
  });
  EXPECT_FALSE(connected_after);
  ASSERT_TRUE(wait_until([&] { return !listener_->left().empty(); }, 3000ms)) << log();
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(listener_->left().size(), 1u);
  EXPECT_FALSE(listener_->reported_inside_send);
}

TEST_F(ServerTest, LargestMessageFromAPeerIsReassembledPastTheInitialBuffer) {
  RawClient c(server_->port(), 2s);
  ASSERT_TRUE(c.join(hello(0), "").welcomed);
  const std::string text(60000, 'q');
  ASSERT_TRUE(c.send(sync::msg::Quit{text}));
  ASSERT_TRUE(c.send(sync::msg::TimeRequest{3}));
  ASSERT_TRUE(wait_until([&] { return listener_->message_count() == 2; }, 3000ms)) << log();
  EXPECT_EQ(std::get<sync::msg::Quit>(listener_->messages()[0].second).reason, text);
  EXPECT_EQ(std::get<sync::msg::TimeRequest>(listener_->messages()[1].second).t1_ns, 3);
}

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

TEST(ServerRejoinIntervalTest, SilentNodeIsReplacedAfterOneSecondWhateverTheClockSyncInterval) {
  ClusterSpec spec;
  spec.nodes = default_nodes(2);
  std::string toml = config_toml(spec);
  // Nodes send a TimeRequest at least every 250 ms whatever this says, so it
  // must not stretch the 1 s limit (4 x 1000 ms would be 4 s).
  const auto at = toml.find("[sync]\n");
  ASSERT_NE(at, std::string::npos);
  toml.insert(at + 7, "clock_sync_interval_ms = 1000\n");
  auto loaded = config::parse_config(toml, "interval_test.toml");
  ASSERT_TRUE(loaded) << loaded.error().to_string();
  const config::Config cfg = std::move(loaded).value();
  ASSERT_EQ(cfg.sync.clock_sync_interval_ms, 1000);
  asio::io_context io;
  RecordingListener listener(cfg);
  master::ServerOptions options;
  options.any_port = true;
  options.log = [](const std::string&) {};
  master::Server server(io, cfg, listener, options);
  listener.server = &server;
  ASSERT_TRUE(server.start());
  std::thread loop([&] { io.run_for(10s); });
  sync::msg::Hello h;
  h.cluster = "itest";
  h.node_name = "n0";
  h.tiles = {"r0c0"};
  RawClient old_conn(server.port(), 2s);
  ASSERT_TRUE(old_conn.join(h, "").welcomed);
  std::this_thread::sleep_for(kPastStale);
  RawClient fresh(server.port(), 2s);
  const auto j = fresh.join(h, "");
  EXPECT_TRUE(j.welcomed) << (j.refused ? *j.refused : std::string("closed"));
  EXPECT_EQ(listener.left().size(), 1u);
  asio::post(io, [&] { server.stop(); io.stop(); });
  loop.join();
}

TEST(ServerRejoinTokenTest, WrongTokenNeverReplacesASilentNode) {
  ClusterSpec spec;
  spec.nodes = default_nodes(2);
  spec.token = "right-token";
  auto loaded = config::parse_config(config_toml(spec), "token_test.toml");
  ASSERT_TRUE(loaded) << loaded.error().to_string();
  const config::Config cfg = std::move(loaded).value();
  asio::io_context io;
  RecordingListener listener(cfg);
  master::ServerOptions options;
  options.any_port = true;
  options.log = [](const std::string&) {};
  master::Server server(io, cfg, listener, options);
  listener.server = &server;
  ASSERT_TRUE(server.start());
  std::thread loop([&] { io.run_for(10s); });
  sync::msg::Hello h;
  h.cluster = "itest";
  h.node_name = "n0";
  h.tiles = {"r0c0"};
  RawClient old_conn(server.port(), 2s);
  ASSERT_TRUE(old_conn.join(h, "right-token").welcomed);
  std::this_thread::sleep_for(kPastStale);
  RawClient impostor(server.port(), 2s);
  const auto j = impostor.join(h, "wrong-token");
  ASSERT_TRUE(j.refused);
  EXPECT_NE(j.refused->find("authentication failed"), std::string::npos) << *j.refused;
  EXPECT_TRUE(listener.left().empty());
  // The silent node is still there: a message from it still arrives.
  ASSERT_TRUE(old_conn.send(sync::msg::TimeRequest{5}));
  EXPECT_TRUE(wait_until([&] { return listener.message_count() == 1; }, 3000ms));
  asio::post(io, [&] { server.stop(); io.stop(); });
  loop.join();
}

TEST_F(ServerTest, ConnectionsPastTheJoiningCapAreClosedAtOnce) {
  RawClient member(server_->port(), 2s);
  ASSERT_TRUE(member.join(hello(0), "").welcomed);
  // 3 nodes: 2 x 3 + 8 = 14 may be mid-handshake; the joined one does not count.
  constexpr std::size_t kCap = 14;
  std::vector<std::unique_ptr<RawClient>> idle;
  for (std::size_t i = 0; i < kCap; ++i) {
    idle.push_back(std::make_unique<RawClient>(server_->port(), 2s));
    ASSERT_TRUE(idle.back()->connected());
  }
  const auto sessions = [&] { return on_loop([&] { return server_->session_count(); }); };
  ASSERT_TRUE(wait_until([&] { return sessions() == kCap + 1; }, 2000ms));
  const auto flood_at = std::chrono::steady_clock::now();
  std::vector<std::unique_ptr<RawClient>> extra;
  for (int i = 0; i < 4; ++i) {
    extra.push_back(std::make_unique<RawClient>(server_->port(), 2s));
    ASSERT_TRUE(extra.back()->connected());
  }
  // Closed long before the 2000 ms handshake timeout that ends the idle ones.
  for (auto& c : extra) EXPECT_TRUE(c->wait_closed(1000ms));
  EXPECT_LT(std::chrono::steady_clock::now() - flood_at, 1500ms);
  EXPECT_EQ(sessions(), kCap + 1);
  // One log line for the burst.
  const std::string text = log();
  const auto first = text.find("connections are already joining");
  ASSERT_NE(first, std::string::npos) << text;
  EXPECT_EQ(text.find("connections are already joining", first + 1), std::string::npos) << text;
  // The joined node keeps working both ways meanwhile.
  ASSERT_TRUE(member.send(sync::msg::TimeRequest{21}));
  ASSERT_TRUE(wait_until([&] { return listener_->message_count() == 1; }, 3000ms));
  on_loop([&] { server_->send(config::NodeId{0}, sync::msg::Quit{"still served"}); });
  sync::Message m;
  ASSERT_EQ(member.read(m, 3s), RawClient::Read::kMessage);
  EXPECT_EQ(std::get<sync::msg::Quit>(m).reason, "still served");
  // Once the idle ones go, a real node joins again.
  idle.clear();
  ASSERT_TRUE(wait_until([&] { return sessions() == 1; }, 2000ms));
  RawClient late(server_->port(), 2s);
  EXPECT_TRUE(late.join(hello(1), "").welcomed) << log();
}

// The kernel's view (/proc/net/tcp, "tr:tm->when"): timer kind 2 is the
// keepalive timer, due in clock ticks. Empty when no such socket.
std::optional<std::pair<int, long>> server_side_timer(std::uint16_t port) {
  std::ifstream in("/proc/net/tcp");
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string slot, local, remote, state, queues, timer;
    row >> slot >> local >> remote >> state >> queues >> timer;
    const auto colon = local.find(':');
    if (colon == std::string::npos || state != "01") continue;  // 01: established
    if (std::stoul(local.substr(colon + 1), nullptr, 16) != port) continue;
    return std::pair{std::stoi(timer.substr(0, 2), nullptr, 16),
                     std::stol(timer.substr(3), nullptr, 16)};
  }
  return std::nullopt;
}

TEST_F(ServerTest, JoinedConnectionCarriesAShortKeepalive) {
  RawClient c(server_->port(), 2s);
  ASSERT_TRUE(c.join(hello(0), "").welcomed);
  std::this_thread::sleep_for(100ms);  // the Welcome is acknowledged: no retransmit timer
  const auto timer = server_side_timer(server_->port());
  ASSERT_TRUE(timer) << "no established socket on port " << server_->port();
  EXPECT_EQ(timer->first, 2) << "keepalive timer not armed";
  // Due within the 2 s idle time (ticks are 1/100 s).
  EXPECT_LE(timer->second, 200);
}

TEST_F(ServerTest, HelloForAnUnknownNodeGetsRefuseAndClose) {
  RawClient c(server_->port(), 2s);
  auto h = hello(0);
  h.node_name = "ghost";
  const auto j = c.join(h, "");
  ASSERT_TRUE(j.refused);
  EXPECT_EQ(*j.refused, "unknown node 'ghost'");
  EXPECT_TRUE(c.wait_closed(3s));
}

TEST_F(ServerTest, MessageOtherThanHelloFirstIsRefused) {
  RawClient c(server_->port(), 2s);
  ASSERT_TRUE(c.send(sync::msg::TimeRequest{1}));
  sync::Message m;
  ASSERT_EQ(c.read(m, 3s), RawClient::Read::kMessage);
  ASSERT_TRUE(std::holds_alternative<sync::msg::Refuse>(m));
  EXPECT_NE(std::get<sync::msg::Refuse>(m).reason.find("expected Hello"), std::string::npos);
  EXPECT_TRUE(c.wait_closed(3s));
}

}  // namespace
}  // namespace wallsync::integration

namespace wallsync::integration {
namespace {

class NullListener final : public master::ServerListener {
 public:
  Result<config::NodeId> check_hello(const sync::msg::Hello&) override {
    return make_error(ErrorCode::kRefused, "no");
  }
  void on_joined(config::NodeId) override {}
  void on_message(config::NodeId, const sync::Message&) override {}
  void on_disconnected(config::NodeId, const std::string&) override {}
};

// The loader already rejects this config; the server checks again on the
// address it resolved, so a Config built any other way cannot slip through.
TEST(ServerStartTest, NonLoopbackAddressWithoutTokenRefusesToListen) {
  ClusterSpec spec;
  spec.nodes = default_nodes(1);
  auto loaded = config::parse_config(config_toml(spec), "bind_test.toml");
  ASSERT_TRUE(loaded) << loaded.error().to_string();
  config::Config cfg = std::move(loaded).value();
  cfg.cluster.master_host = "0.0.0.0";
  cfg.cluster.token.clear();
  asio::io_context io;
  NullListener listener;
  master::ServerOptions options;
  options.any_port = true;
  master::Server server(io, cfg, listener, options);
  const Status s = server.start();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidInput);
  EXPECT_NE(s.error().message.find("without a cluster token"), std::string::npos) << s.error().message;
  // With a token the same address is fine.
  cfg.cluster.token = "t";
  master::Server with_token(io, cfg, listener, options);
  EXPECT_TRUE(with_token.start());
}

}  // namespace
}  // namespace wallsync::integration
