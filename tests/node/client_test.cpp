#include "node/client.h"

#include <sodium.h>

#include <optional>
#include <thread>

#include <gtest/gtest.h>
#include <asio.hpp>

#include "scripted_master.h"

namespace wallsync::node {
namespace {

using std::chrono::milliseconds;
using testing::ScriptedMaster;

const std::string kToken = "0123456789abcdef0123456789abcdef";  // 32 bytes

TEST(Backoff, DoublesFromTheInitialDelayUpToTheCap) {
  Backoff b({milliseconds(20), milliseconds(500), 2.0});
  EXPECT_EQ(b.next(), milliseconds(20));
  EXPECT_EQ(b.next(), milliseconds(40));
  EXPECT_EQ(b.next(), milliseconds(80));
  EXPECT_EQ(b.next(), milliseconds(160));
  EXPECT_EQ(b.next(), milliseconds(320));
  EXPECT_EQ(b.next(), milliseconds(500));
  EXPECT_EQ(b.next(), milliseconds(500));
  EXPECT_EQ(b.attempts(), 7);
}

TEST(Backoff, ResetStartsAgainFromTheInitialDelay) {
  Backoff b({milliseconds(10), milliseconds(100), 3.0});
  (void)b.next();
  EXPECT_EQ(b.next(), milliseconds(30));
  b.reset();
  EXPECT_EQ(b.attempts(), 0);
  EXPECT_EQ(b.next(), milliseconds(10));
}

TEST(Backoff, FactorBelowOneNeverShrinksTheDelay) {
  Backoff b({milliseconds(50), milliseconds(400), 0.5});
  EXPECT_EQ(b.next(), milliseconds(50));
  EXPECT_EQ(b.next(), milliseconds(50));
}

TEST(JoinMac, IsHmacSha256OfNonceThenNodeNameKeyedByTheToken) {
  std::array<std::uint8_t, sync::kNonceBytes> nonce{};
  for (std::size_t i = 0; i < nonce.size(); ++i) nonce[i] = static_cast<std::uint8_t>(i * 7 + 1);
  const JoinMac mac = compute_join_mac(kToken, nonce, "n1");
  std::vector<std::uint8_t> msg(nonce.begin(), nonce.end());
  msg.push_back('n');
  msg.push_back('1');
  std::array<std::uint8_t, 32> expected{};
  crypto_auth_hmacsha256(expected.data(), msg.data(), msg.size(),
                         reinterpret_cast<const unsigned char*>(kToken.data()));
  EXPECT_EQ(mac, expected);
  EXPECT_NE(compute_join_mac("another token", nonce, "n1"), mac);
  EXPECT_NE(compute_join_mac(kToken, nonce, "n2"), mac);
}

// The client under test on the test thread's io_context; the master script on a thread.
struct Outcome {
  std::optional<Result<sync::msg::Welcome>> join;
  std::vector<sync::Message> messages;
  std::optional<Error> closed;
};

ClientOptions options_for(std::uint16_t port) {
  ClientOptions o;
  o.host = "127.0.0.1";
  o.port = port;
  o.token = kToken;
  o.hello.cluster = "wall";
  o.hello.node_name = "n1";
  o.hello.tiles = {"r0c0"};
  o.backoff = {milliseconds(10), milliseconds(50), 2.0};
  o.connect_deadline = std::chrono::seconds(10);
  o.handshake_timeout = std::chrono::seconds(5);
  o.silence_timeout = std::chrono::seconds(5);
  return o;
}

// Runs the client until the join fails, or the connection closes after it.
Outcome run_client(Client& client, asio::io_context& io, std::size_t stop_after_messages = 1000) {
  Outcome out;
  client.start(
      [&](Result<sync::msg::Welcome> w) {
        const bool ok = w.ok();
        out.join = std::move(w);
        if (!ok) io.stop();
      },
      [&](const sync::Message& m) {
        out.messages.push_back(m);
        if (out.messages.size() >= stop_after_messages) io.stop();
      },
      [&](const Error& e) {
        out.closed = e;
        io.stop();
      });
  io.run_for(std::chrono::seconds(20));
  return out;
}

sync::msg::Welcome welcome() {
  sync::msg::Welcome w;
  w.node_id = config::NodeId{3};
  w.house_epoch_ns = 123;
  w.house_period_fs = 16'666'666'666'667;
  w.join_frame = sync::FrameNumber{42};
  return w;
}

TEST(Client, JoinsWithHelloAndTheTokensHmacThenDeliversMessagesInOrder) {
  ScriptedMaster master;
  std::optional<ScriptedMaster::JoinResult> seen;
  std::thread script([&] {
    ASSERT_TRUE(master.accept());
    seen = master.join(kToken, welcome());
    master.write(sync::msg::TimeResponse{1, 2, 3});
    master.write(sync::msg::Quit{"done"});
    master.close_connection();
  });
  asio::io_context io;
  Client client(io, options_for(master.port()));
  const Outcome out = run_client(client, io);
  script.join();
  ASSERT_TRUE(seen && seen->hello);
  EXPECT_EQ(seen->hello->cluster, "wall");
  EXPECT_EQ(seen->hello->node_name, "n1");
  EXPECT_EQ(seen->hello->tiles, std::vector<std::string>{"r0c0"});
  EXPECT_EQ(seen->hello->protocol_version, sync::kProtocolVersion);
  EXPECT_TRUE(seen->mac_ok);
  ASSERT_TRUE(out.join && out.join->ok());
  EXPECT_EQ(out.join->value(), welcome());
  ASSERT_EQ(out.messages.size(), 2u);
  EXPECT_EQ(out.messages[0], sync::Message(sync::msg::TimeResponse{1, 2, 3}));
  EXPECT_EQ(out.messages[1], sync::Message(sync::msg::Quit{"done"}));
  ASSERT_TRUE(out.closed);
  EXPECT_EQ(out.closed->code, ErrorCode::kIo);
  EXPECT_EQ(out.closed->message, "connection closed");
}

TEST(Client, WrongTokenIsRefusedWithTheMastersReason) {
  ScriptedMaster master;
  std::thread script([&] {
    ASSERT_TRUE(master.accept());
    (void)master.join(kToken, welcome());
    master.wait_eof();
  });
  asio::io_context io;
  ClientOptions o = options_for(master.port());
  o.token = "not the cluster token";
  Client client(io, o);
  const Outcome out = run_client(client, io);
  client.close();
  script.join();
  ASSERT_TRUE(out.join && !out.join->ok());
  EXPECT_EQ(out.join->error().code, ErrorCode::kRefused);
  EXPECT_EQ(out.join->error().message, "bad token");
}

TEST(Client, RefusalOfTheHelloNamesTheReason) {
  ScriptedMaster master;
  std::thread script([&] {
    ASSERT_TRUE(master.accept());
    ASSERT_TRUE(master.read_until<sync::msg::Hello>());
    master.write(sync::msg::Refuse{"node 'n1' is already connected"});
    master.wait_eof();
  });
  asio::io_context io;
  Client client(io, options_for(master.port()));
  const Outcome out = run_client(client, io);
  client.close();
  script.join();
  ASSERT_TRUE(out.join && !out.join->ok());
  EXPECT_EQ(out.join->error().code, ErrorCode::kRefused);
  EXPECT_EQ(out.join->error().message, "node 'n1' is already connected");
  EXPECT_TRUE(out.messages.empty());
}

TEST(Client, RetriesWithBackoffUntilAMasterThatStartsLateIsUp) {
  const std::uint16_t port = ScriptedMaster::free_port();
  asio::io_context io;
  Client client(io, options_for(port));
  std::optional<ScriptedMaster::JoinResult> seen;
  std::thread script([&] {
    std::this_thread::sleep_for(milliseconds(300));  // the master is not up yet
    ScriptedMaster master(port);
    ASSERT_TRUE(master.accept());
    seen = master.join(kToken, welcome());
    master.close_connection();
  });
  const Outcome out = run_client(client, io);
  script.join();
  ASSERT_TRUE(out.join && out.join->ok()) << (out.join ? out.join->error().message : "no join");
  EXPECT_TRUE(seen && seen->mac_ok);
  // 300 ms down with 10, 20, 40, 50, 50 ... ms between tries: several refused attempts.
  EXPECT_GE(client.connect_attempts(), 3);
}

TEST(Client, AConnectionClosedBeforeTheJoinIsAnsweredIsRetried) {
  ScriptedMaster master;
  std::optional<ScriptedMaster::JoinResult> seen;
  std::thread script([&] {
    ASSERT_TRUE(master.accept());
    master.close_connection();  // turned away, as a master does while many join
    ASSERT_TRUE(master.accept());
    seen = master.join(kToken, welcome());
    master.close_connection();
  });
  asio::io_context io;
  std::vector<std::string> lines;
  ClientOptions o = options_for(master.port());
  o.log = [&](const std::string& l) { lines.push_back(l); };
  Client client(io, o);
  const Outcome out = run_client(client, io);
  script.join();
  ASSERT_TRUE(out.join && out.join->ok()) << (out.join ? out.join->error().message : "no join");
  EXPECT_TRUE(seen && seen->mac_ok);
  EXPECT_EQ(client.connect_attempts(), 2);
  ASSERT_FALSE(lines.empty());
  EXPECT_NE(lines[0].find("closed the connection before answering the join"), std::string::npos)
      << lines[0];
}

TEST(Client, GivesUpAfterTheConnectDeadlineNamingTheMaster) {
  const std::uint16_t port = ScriptedMaster::free_port();
  asio::io_context io;
  ClientOptions o = options_for(port);
  o.connect_deadline = milliseconds(150);
  std::vector<std::string> lines;
  o.log = [&](const std::string& l) { lines.push_back(l); };
  Client client(io, o);
  const auto t0 = std::chrono::steady_clock::now();
  const Outcome out = run_client(client, io);
  // It kept trying for as long as it was told (a lower bound: noise only adds).
  EXPECT_GE(std::chrono::steady_clock::now() - t0, milliseconds(150));
  ASSERT_TRUE(out.join && !out.join->ok());
  EXPECT_EQ(out.join->error().code, ErrorCode::kUnavailable);
  EXPECT_NE(out.join->error().message.find("127.0.0.1:" + std::to_string(port) + " not reachable"),
            std::string::npos)
      << out.join->error().message;
  EXPECT_GE(client.connect_attempts(), 2);
  EXPECT_NE(out.join->error().message.find("after " + std::to_string(client.connect_attempts()) +
                                           " attempts"),
            std::string::npos)
      << out.join->error().message;
  ASSERT_EQ(lines.size(), 1u);  // one "not up yet" line, not one per attempt
  EXPECT_NE(lines[0].find("not up yet"), std::string::npos);
}

TEST(Client, SilentMasterDuringTheJoinTimesOut) {
  ScriptedMaster master;
  std::thread script([&] {
    ASSERT_TRUE(master.accept());
    master.wait_eof();
  });
  asio::io_context io;
  ClientOptions o = options_for(master.port());
  o.handshake_timeout = milliseconds(100);
  Client client(io, o);
  const Outcome out = run_client(client, io);
  script.join();
  ASSERT_TRUE(out.join && !out.join->ok());
  EXPECT_EQ(out.join->error().code, ErrorCode::kTimeout);
}

TEST(Client, GarbageFromTheMasterIsAProtocolError) {
  ScriptedMaster master;
  std::thread script([&] {
    ASSERT_TRUE(master.accept());
    const std::vector<std::uint8_t> junk(64, 0xAB);
    master.write_bytes(junk);
    master.wait_eof();
  });
  asio::io_context io;
  Client client(io, options_for(master.port()));
  const Outcome out = run_client(client, io);
  script.join();
  ASSERT_TRUE(out.join && !out.join->ok());
  EXPECT_EQ(out.join->error().code, ErrorCode::kProtocol);
}

TEST(Client, OversizedLengthAfterTheJoinClosesTheConnection) {
  ScriptedMaster master;
  std::thread script([&] {
    ASSERT_TRUE(master.accept());
    (void)master.join(kToken, welcome());
    // A valid header that announces a body far over the limit.
    std::vector<std::uint8_t> header = sync::encode(sync::msg::Quit{"x"});
    header.resize(sync::kHeaderBytes);
    header[8] = header[9] = header[10] = header[11] = 0xFF;
    master.write_bytes(header);
    master.wait_eof();
  });
  asio::io_context io;
  Client client(io, options_for(master.port()));
  const Outcome out = run_client(client, io);
  script.join();
  ASSERT_TRUE(out.join && out.join->ok());
  ASSERT_TRUE(out.closed);
  EXPECT_EQ(out.closed->code, ErrorCode::kProtocol);
  EXPECT_TRUE(out.messages.empty());
}

TEST(Client, MasterSilentAfterTheJoinCountsAsGone) {
  ScriptedMaster master;
  std::thread script([&] {
    ASSERT_TRUE(master.accept());
    (void)master.join(kToken, welcome());
    master.write(sync::msg::TimeResponse{1, 2, 3});
    master.wait_eof();
  });
  asio::io_context io;
  ClientOptions o = options_for(master.port());
  o.silence_timeout = milliseconds(150);
  Client client(io, o);
  const Outcome out = run_client(client, io);
  script.join();
  ASSERT_TRUE(out.join && out.join->ok());
  EXPECT_EQ(out.messages.size(), 1u);
  ASSERT_TRUE(out.closed);
  EXPECT_EQ(out.closed->code, ErrorCode::kTimeout);
  EXPECT_NE(out.closed->message.find("no message for"), std::string::npos);
}

TEST(Client, QueuedMessagesAreWrittenBeforeCloseAfterFlush) {
  ScriptedMaster master;
  std::optional<sync::msg::Quit> got;
  bool eof = false;
  std::thread script([&] {
    ASSERT_TRUE(master.accept());
    (void)master.join(kToken, welcome());
    got = master.read_until<sync::msg::Quit>();
    eof = master.wait_eof();
  });
  asio::io_context io;
  Client client(io, options_for(master.port()));
  bool done = false;
  client.start(
      [&](Result<sync::msg::Welcome> w) {
        ASSERT_TRUE(w.ok());
        client.send(sync::msg::TimeRequest{5});
        client.send(sync::msg::Quit{"bye"});
        client.close_after_flush(std::chrono::seconds(2), [&] {
          done = true;
          io.stop();
        });
      },
      [](const sync::Message&) {}, [&](const Error&) { io.stop(); });
  io.run_for(std::chrono::seconds(20));
  script.join();
  EXPECT_TRUE(done);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->reason, "bye");
  EXPECT_TRUE(eof);
}

}  // namespace
}  // namespace wallsync::node
