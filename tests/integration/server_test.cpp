// master::Server in-process, on a real loopback socket, against raw clients:
// framing, handshake, and that one bad or slow connection never hurts another.
#include "master/server.h"

#include <gtest/gtest.h>

#include <asio.hpp>

#include <atomic>
#include <future>
#include <mutex>
#include <thread>

#include "config/config_loader.h"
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
    server->send(node, sync::msg::Welcome{node, 0, 16'666'666'666'667, sync::FrameNumber{1}});
  }
  void on_message(config::NodeId node, const sync::Message& m) override {
    std::lock_guard lock(mu_);
    messages_.emplace_back(node, m);
  }
  void on_disconnected(config::NodeId node, const std::string& reason) override {
    std::lock_guard lock(mu_);
    left_.emplace_back(node, reason);
  }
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

 private:
  const config::Config& config_;
  std::mutex mu_;
  std::vector<config::NodeId> joined_;
  std::vector<std::pair<config::NodeId, sync::Message>> messages_;
  std::vector<std::pair<config::NodeId, std::string>> left_;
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
    for (int i = 0; i < 700; ++i) server_->send(config::NodeId{0}, big);
    server_->send(config::NodeId{1}, sync::msg::Quit{"for the fast one"});
    return 0;
  });
  sync::Message m;
  ASSERT_EQ(fast.read(m, 3s), RawClient::Read::kMessage);
  EXPECT_EQ(std::get<sync::msg::Quit>(m).reason, "for the fast one");
  ASSERT_TRUE(wait_until([&] { return !listener_->left().empty(); }, 3000ms)) << log();
  EXPECT_EQ(listener_->left()[0].first, config::NodeId{0});
  EXPECT_NE(listener_->left()[0].second.find("send queue"), std::string::npos);
  EXPECT_TRUE(on_loop([&] { return server_->is_connected(config::NodeId{1}); }));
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
