// The node's TCP connection to the master: connect, join, framed messages.
//
// start() connects to host:port, retrying with exponential backoff (Backoff)
// while the master is not up yet, until connect_deadline; sets TCP_NODELAY;
// then runs the join handshake: Hello → (Challenge → Auth{HMAC}) → Welcome or
// Refuse. The HMAC is HMAC-SHA-256 keyed by the cluster token's bytes over the
// 32-byte nonce followed by the node name (the master's rule,
// master/handshake.h). The join ends in exactly one call of the JoinHandler:
// the Welcome, or an Error — kRefused with the master's reason, kTimeout
// (no Welcome within handshake_timeout), kUnavailable (could not connect
// before the deadline), kIo (connection lost), kProtocol (bad bytes or an
// unexpected message). After the join every message goes to the
// MessageHandler, in order, and the end of the connection (EOF, socket error,
// malformed input, or no message at all for silence_timeout) is reported once
// to the CloseHandler: the master is gone. Silence counts while this process
// runs: bytes waiting on the socket, or a check that fires far past its time
// (the node itself was stopped or starved; at most three times in a row),
// give the master a fresh window. Bytes are cut into messages with
// sync::decode, which checks every length before use. Writes are queued and
// sent asynchronously, in order.
// Nothing is reported after close(); handlers run on the io_context's thread.
// Thread safety: none; every call from the thread that runs the io_context.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "config/result.h"
#include "sync/join_mac.h"
#include "sync/protocol.h"
#include "sync/time.h"

namespace asio {
class io_context;
}

namespace wallsync::node {

struct BackoffPolicy {
  sync::Duration initial = std::chrono::milliseconds(20);
  sync::Duration max = std::chrono::milliseconds(500);
  double factor = 2.0;  // >= 1
};

// The delays between connection attempts: initial, initial·factor, … up to max.
// Thread safety: a value with one owner.
class Backoff {
 public:
  explicit Backoff(BackoffPolicy policy = {}) : policy_(policy) {}
  // The delay to wait before the next attempt; each call grows the next one.
  sync::Duration next();
  void reset() {
    attempts_ = 0;
    current_ = sync::Duration::zero();
  }
  int attempts() const { return attempts_; }

 private:
  BackoffPolicy policy_;
  int attempts_ = 0;
  sync::Duration current_{};
};

using sync::compute_join_mac;  // sync/join_mac.h, as the master checks it
using sync::JoinMac;

struct ClientOptions {
  std::string host = "127.0.0.1";
  std::uint16_t port = 0;
  std::string token;
  sync::msg::Hello hello;  // sent first; hello.node_name also goes into the HMAC
  BackoffPolicy backoff;
  sync::Duration connect_deadline = std::chrono::seconds(30);  // from start()
  sync::Duration handshake_timeout = std::chrono::seconds(3);  // connected → Welcome
  sync::Duration silence_timeout = std::chrono::seconds(2);    // joined: master gone
  std::function<void(const std::string&)> log;                 // progress lines; may be empty
};

class Client {
 public:
  using JoinHandler = std::function<void(Result<sync::msg::Welcome>)>;
  using MessageHandler = std::function<void(const sync::Message&)>;
  using CloseHandler = std::function<void(const Error&)>;

  Client(asio::io_context& io, ClientOptions options);
  ~Client();  // close()
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  // Requires: called once.
  void start(JoinHandler on_join, MessageHandler on_message, CloseHandler on_close);
  // Queues a message; ignored once closed.
  void send(const sync::Message& message);
  // Writes what is queued (at most `grace`), then closes; `done` runs after.
  void close_after_flush(sync::Duration grace, std::function<void()> done);
  // Closes now; no handler is called afterwards.
  void close();

  bool joined() const;
  int connect_attempts() const;
  const std::string& peer() const;  // "host:port"

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace wallsync::node
