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
#include "server_fixture.h"

namespace wallsync::integration {
namespace {

using namespace std::chrono_literals;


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

// The loader calls every 127/8 address loopback, v4-mapped ones included; the
// server once refused ::ffff:127.0.0.1 (asio: not loopback) after check passed it.
TEST(ServerStartTest, EveryAddressTheLoaderCallsLoopbackListensWithoutAToken) {
  ClusterSpec spec;
  spec.nodes = default_nodes(1);
  for (const std::string host :
       {"127.0.0.1", "127.0.0.2", "127.1", "localhost", "::ffff:127.0.0.1"}) {
    spec.name = "t";
    std::string toml = config_toml(spec);
    const std::string from = "master_host = \"127.0.0.1\"";
    ASSERT_NE(toml.find(from), std::string::npos) << toml;
    toml.replace(toml.find(from), from.size(), "master_host = \"" + host + "\"");
    auto loaded = config::parse_config(toml, "loopback_test.toml");
    ASSERT_TRUE(loaded) << host << ": " << loaded.error().to_string();
    asio::io_context io;
    NullListener listener;
    master::ServerOptions options;
    options.any_port = true;
    master::Server server(io, loaded.value(), listener, options);
    const Status s = server.start();
    EXPECT_TRUE(s) << host << ": " << (s ? "" : s.error().message);
  }
}

}  // namespace
}  // namespace wallsync::integration
