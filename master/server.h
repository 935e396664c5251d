// The master's TCP server: one session per node connection.
//
// Listens on cluster.master_host:master_port (TCP_NODELAY on every session,
// and TCP keepalive after 2 s idle with a 5 s user timeout, so a connection to
// a dead host ends by itself). Each session reads a byte stream, cuts it into
// messages with sync::decode, runs the join handshake (master/handshake.h; the
// Hello check is the listener's, normally MasterCore::check_hello) and, once
// joined, hands every message to the listener. Writes are queued per session
// and sent asynchronously, so a slow or stalled peer never blocks the loop or
// another session; a session whose queue passes kMaxQueuedBytes is closed.
// Malformed or oversized input, a wrong handshake message, or silence past
// cluster.handshake_timeout_ms before joining closes only that connection,
// with one log line naming the peer and the reason. At most 2 x nodes + 8
// connections may be joining at once; more are closed on accept.
// Rejoin: a node whose joined session has received nothing for
// 4 x NodeCore::kMaxRequestGap (1 s, whatever sync.clock_sync_interval_ms says)
// may join again on a new connection whose Hello passes the config's checks
// (MasterCore::check_hello_ignoring_connected); once that one has answered the
// challenge, the old session's unsent backlog is dropped, it gets a Quit naming
// the replacement and is closed once that is written or after 500 ms at most,
// and the listener hears on_disconnected for it before on_joined for the new
// one. A duplicate while the old session still talks is refused ("already
// connected"). A disconnect reported later from the loop (overflow) is always
// reported before the same node's next on_joined.
// A master on a non-loopback address without a token refuses to start
// (checked on the resolved address, beside the config loader's check).
// Thread safety: none. Everything runs on the io_context's one thread; the
// listener is called from it, and may call back into the Server. No listener
// method is called from within send() or close_after_flush(): a send that
// overflows the queue closes at once and reports on_disconnected from the loop.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "config/config.h"
#include "config/result.h"
#include "sync/protocol.h"

namespace asio {
class io_context;
}

namespace wallsync::master {

class ServerListener {
 public:
  virtual ~ServerListener() = default;
  // Accepts a Hello (the node it names) or refuses it (kRefused, message = reason).
  virtual Result<config::NodeId> check_hello(const sync::msg::Hello& hello) = 0;
  // The node passed the challenge; the listener sends its Welcome via Server::send.
  virtual void on_joined(config::NodeId node) = 0;
  virtual void on_message(config::NodeId node, const sync::Message& message) = 0;
  // A joined node's connection ended (EOF, error, bad input, overflow, replaced
  // by a new connection); not called for connections the listener closed itself.
  virtual void on_disconnected(config::NodeId node, const std::string& reason) = 0;
};

struct ServerOptions {
  std::uint16_t port_override = 0;  // 0: the config's port
  bool any_port = false;            // bind an ephemeral port (tests); see Server::port()
  std::function<void(const std::string&)> log;  // one line per event; default: stderr
};

class Server {
 public:
  static constexpr std::size_t kMaxQueuedBytes = 8u << 20;

  Server(asio::io_context& io, const config::Config& config, ServerListener& listener,
         ServerOptions options = {});
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Resolves, checks the token rule, binds and starts accepting. kIo or
  // kInvalidInput errors name the address.
  Status start();
  // Stops accepting and closes every connection at once.
  void stop();

  // Queues `message` to a joined node; no effect when it is not connected.
  void send(config::NodeId node, const sync::Message& message);
  // Closes a joined node's connection once its queue is written.
  void close_after_flush(config::NodeId node);
  bool is_connected(config::NodeId node) const;
  std::size_t session_count() const;  // open connections, joined or not
  std::uint16_t port() const;         // the bound port, after start()
  // Bytes queued but not yet written to the node's socket (0 when not connected).
  std::size_t queued_bytes(config::NodeId node) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace wallsync::master
