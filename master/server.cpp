#include "master/server.h"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <asio.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <optional>
#include <set>
#include <vector>

#include "config/config_loader.h"
#include "master/handshake.h"
#include "sync/master_core.h"
#include "sync/node_core.h"

namespace wallsync::master {

namespace {

std::string endpoint_text(const asio::ip::tcp::endpoint& ep) {
  const auto a = ep.address();
  return (a.is_v6() ? "[" + a.to_string() + "]" : a.to_string()) + ":" + std::to_string(ep.port());
}

using SteadyClock = std::chrono::steady_clock;

std::int64_t ms_of(SteadyClock::duration d) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(d).count();
}

// Short keepalive and user timeout: a peer whose host died or whose cable was
// pulled ends the connection within seconds instead of hours. A stopped but
// living process still answers from its kernel and is not dropped by this.
std::error_code set_liveness_options(asio::ip::tcp::socket& socket) {
  std::error_code ec;
  socket.set_option(asio::socket_base::keep_alive(true), ec);
  const int fd = socket.native_handle();
  const auto set = [&](int level, int name, int value) {
    if (!ec && ::setsockopt(fd, level, name, &value, sizeof value) != 0) {
      ec = std::error_code(errno, std::generic_category());
    }
  };
  set(IPPROTO_TCP, TCP_KEEPIDLE, 2);
  set(IPPROTO_TCP, TCP_KEEPINTVL, 1);
  set(IPPROTO_TCP, TCP_KEEPCNT, 3);
  set(IPPROTO_TCP, TCP_USER_TIMEOUT, 5000);
  return ec;
}

}  // namespace

class Session;

// Server::Impl's state, named at namespace scope so Session can use it.

struct ServerCore {
  ServerCore(asio::io_context& io_in, const config::Config& cfg, ServerListener& l, ServerOptions o)
      : io(io_in), config(cfg), listener(l), options(std::move(o)), acceptor(io_in),
        by_node(cfg.nodes.size()),
        unreported(cfg.nodes.size()),
        max_handshaking(2 * cfg.nodes.size() + 8) {}

  // One line each: a peer's bytes (a node name) may hold newlines or escapes.
  void log(const std::string& text) const {
    std::string line;
    for (const char ch : text) {
      const auto c = static_cast<unsigned char>(ch);
      if (c >= 0x20 && c != 0x7f) {
        line += ch;
      } else {
        char hex[8];
        std::snprintf(hex, sizeof hex, "\\x%02x", static_cast<unsigned>(c));
        line += hex;
      }
    }
    if (options.log) {
      options.log(line);
    } else {
      std::fprintf(stderr, "master: %s\n", line.c_str());
    }
  }
  void accept_next();
  // The Hello check: the listener's, plus "a joined session already holds it".
  // A Hello for a node whose joined session has been silent past replace_after
  // passes here; join() decides once the challenge is answered.
  Result<config::NodeId> check_hello(const sync::msg::Hello& hello);
  // The node passed the challenge: registers it, replacing a silent old
  // session. Returns the refusal reason when it may not join.
  std::optional<std::string> join(const std::shared_ptr<Session>& s, config::NodeId node,
                                  const sync::msg::Hello& hello);
  void forget(Session* s);
  // Ends a joined node's connection with a failed Quit saying why (replaced,
  // or malformed input) and tells the listener at once.
  void retire_joined(config::NodeId node, const std::string& reason);
  // Tells the listener of a joined node's disconnect from the loop, later; until
  // then the node is neither connected nor free to join (join() tells it first).
  void report_later(config::NodeId node, const std::string& reason);
  void report_now_if_pending(config::NodeId node);
  bool is_stale(config::NodeId node) const;
  std::size_t handshaking_count() const;
  void turn_away(asio::ip::tcp::socket socket);

  asio::io_context& io;
  const config::Config& config;
  ServerListener& listener;
  ServerOptions options;
  asio::ip::tcp::acceptor acceptor;
  std::set<std::shared_ptr<Session>> sessions;
  std::vector<std::shared_ptr<Session>> by_node;  // joined sessions, per NodeId
  std::vector<std::optional<std::string>> unreported;  // a deferred disconnect reason, per NodeId
  std::uint16_t bound_port = 0;
  bool stopped = false;
  // A live node sends a TimeRequest at least every NodeCore::kMaxRequestGap
  // whatever clock_sync_interval_ms says, so a joined session this quiet
  // belongs to a dead or hung peer (four requests missed: 1 s).
  static constexpr SteadyClock::duration replace_after = 4 * sync::NodeCore::kMaxRequestGap;
  // Bound on connections that have not joined: each holds a buffer and a
  // descriptor until handshake_timeout_ms, so a flood must not grow them.
  const std::size_t max_handshaking;
  SteadyClock::time_point turned_away_logged_at{};
  std::size_t turned_away_unlogged = 0;
  // Expires with the server; deferred reports check it before calling the listener.
  std::shared_ptr<int> alive = std::make_shared<int>(0);
};

struct Server::Impl : ServerCore {
  using ServerCore::ServerCore;
};

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(ServerCore* server, asio::ip::tcp::socket socket, std::string peer)
      : server_(server), socket_(std::move(socket)), timer_(server->io), peer_(std::move(peer)),
        handshake_(server->config.cluster.token, [this](const sync::msg::Hello& h) {
          hello_ = h;
          return server_->check_hello(h);
        }),
        in_(kInitialInputBytes), last_rx_(SteadyClock::now()) {}

  void start() {
    timer_.expires_after(std::chrono::milliseconds(server_->config.cluster.handshake_timeout_ms));
    timer_.async_wait([self = shared_from_this()](const std::error_code& ec) {
      if (ec || !self->server_ || self->node_) return;
      self->fail("no handshake within " +
                 std::to_string(self->server_->config.cluster.handshake_timeout_ms) + " ms");
    });
    read();
  }

  void send(const sync::Message& m) {
    if (closed_) return;
    sync::encode_to(m, pending_);
    if (pending_.size() + in_flight_.size() > Server::kMaxQueuedBytes) {
      // Deferred: the caller is usually the listener itself, mid-way through
      // its own output; telling it now would re-enter it.
      fail("send queue over " + std::to_string(Server::kMaxQueuedBytes) + " bytes (peer too slow)",
           Report::kDeferred);
      return;
    }
    if (!writing_) write();
  }

  // Replaced by a new connection for the same node, or cut off for malformed
  // input: the unsent backlog is
  // dropped (a process that wakes up must read the Quit next, not stale
  // frames), the Quit goes out, and the connection is closed once it is
  // written or after kRetireGrace, whichever is first. The caller tells the listener.
  void retire(const std::string& reason) {
    node_.reset();
    retired_ = true;
    closing_ = true;
    pending_.clear();  // whole messages only: what is in flight stays whole
    sync::encode_to(sync::msg::Quit{reason, true}, pending_);
    if (!writing_) write();
    timer_.expires_after(kRetireGrace);
    timer_.async_wait([self = shared_from_this()](const std::error_code& ec) {
      if (ec || self->closed_ || !self->server_) return;
      // Reset instead of FIN: the peer may never read what is still queued.
      std::error_code ignored;
      self->socket_.set_option(asio::socket_base::linger(true, 0), ignored);
      self->fail("retired connection did not take its Quit within " +
                 std::to_string(ms_of(kRetireGrace)) + " ms");
    });
  }

  void close_after_flush() {
    closing_ = true;
    if (!writing_) close();
  }

  // Ends the connection without telling the listener (the server is stopping,
  // or the listener asked for it).
  void close() {
    if (closed_) return;
    closed_ = true;
    std::error_code ec;
    timer_.cancel();
    socket_.shutdown(asio::ip::tcp::socket::shutdown_both, ec);
    socket_.close(ec);
    if (server_) server_->forget(this);
  }

  void detach() { server_ = nullptr; }

  const std::optional<config::NodeId>& node() const { return node_; }
  std::size_t queued() const { return pending_.size() + in_flight_.size(); }
  const std::string& peer() const { return peer_; }
  SteadyClock::duration quiet_for() const { return SteadyClock::now() - last_rx_; }
  // Bytes the kernel holds that the loop has not read: a master loop that
  // stalled has not heard a live node that did speak.
  bool has_unread() const {
    std::error_code ec;
    return socket_.available(ec) > 0 && !ec;
  }
  bool handshaking() const { return !node_ && !retired_ && !closed_; }
  void set_joined(config::NodeId node) { node_ = node; }

 private:
  std::string who() const {
    std::string s = "connection from " + peer_;
    // A peer's name may be 65535 bytes: the first 64 say who it claims to be.
    const std::string& name = handshake_.claimed_name();
    if (!name.empty())
      s += " (node '" + (name.size() > 64 ? name.substr(0, 64) + "..." : name) + "')";
    return s;
  }

  // Messages start small; the buffer grows only as a message needs.
  static constexpr std::size_t kInitialInputBytes = 4096;
  static constexpr std::size_t kMaxInputBytes = 2 * sync::kMaxMessageBytes;
  static constexpr SteadyClock::duration kRetireGrace = std::chrono::milliseconds(500);

  enum class Report { kNow, kDeferred };

  // Closes because of the peer: logs, and tells the listener when it had joined.
  void fail(const std::string& reason, Report report = Report::kNow) {
    if (closed_ || !server_) return;
    ServerCore* server = server_;
    const auto node = node_;
    server->log("closing " + who() + ": " + reason);
    auto keep = shared_from_this();
    close();
    if (!node) return;
    if (report == Report::kNow) {
      server->listener.on_disconnected(*node, reason);
      return;
    }
    server->report_later(*node, reason);
  }

  // Malformed input. A joined node is told why (Quit, failed: it said "master
  // gone" before) and its connection ends as a replaced one's does; the
  // listener hears at once. Anyone else is just closed.
  void reject(const std::string& reason) {
    if (closed_ || !server_) return;
    if (!node_) {
      fail(reason);
      return;
    }
    server_->log("closing " + who() + ": " + reason);
    auto keep = shared_from_this();
    server_->retire_joined(*node_, reason);
  }

  void read() {
    if (closed_) return;
    socket_.async_read_some(
        asio::buffer(in_.data() + used_, in_.size() - used_),
        [self = shared_from_this()](const std::error_code& ec, std::size_t n) {
          if (!self->server_ || self->closed_) return;
          if (ec) {
            self->fail(ec == asio::error::eof ? "peer closed the connection" : ec.message());
            return;
          }
          self->used_ += n;
          self->last_rx_ = SteadyClock::now();
          if (self->consume()) self->read();
        });
  }

  // Decodes every whole message in the buffer. False when the session ended.
  bool consume() {
    std::size_t start = 0;
    std::size_t needed = 0;
    while (start < used_) {
      auto decoded = sync::decode(std::span<const std::uint8_t>(in_.data() + start, used_ - start));
      if (!decoded) {
        const auto version =
            sync::foreign_version(std::span<const std::uint8_t>(in_.data() + start, used_ - start));
        if (version && !node_) {
          // A node of another version: said in a Refuse, which every version
          // reads, in a header of its version (an older decoder checks it).
          const std::string why = "protocol version " + std::to_string(*version) +
                                  " is not supported (master speaks " +
                                  std::to_string(sync::kProtocolVersion) + ")";
          server_->log("refused " + who() + ": " + why);
          const std::size_t at = pending_.size();
          sync::encode_to(sync::msg::Refuse{why}, pending_);
          pending_[at + 4] = static_cast<std::uint8_t>(*version);
          pending_[at + 5] = static_cast<std::uint8_t>(*version >> 8);
          if (!writing_) write();
          close_after_flush();
          return false;
        }
        reject("malformed input: " + decoded.error().message);
        return false;
      }
      if (decoded->need_more()) {
        needed = decoded->bytes_needed;
        break;
      }
      start += decoded->consumed;
      dispatch(*decoded->message);
      if (closed_ || !server_) return false;
    }
    if (start > 0) {
      std::memmove(in_.data(), in_.data() + start, used_ - start);
      used_ -= start;
    }
    // decode bounds a message's length by its header, so `needed` stays within kMaxInputBytes.
    if (needed > in_.size() || used_ == in_.size()) {
      in_.resize(std::min(kMaxInputBytes, std::max({needed, used_ + 1, 2 * in_.size()})));
    }
    return true;
  }

  void dispatch(const sync::Message& m) {
    if (node_) {
      server_->listener.on_message(*node_, m);
      return;
    }
    if (closing_) return;  // refused: ignore the rest
    ServerHandshake::Step step = handshake_.on_message(m);
    switch (step.outcome) {
      case ServerHandshake::Outcome::kContinue:
        send(*step.reply);
        return;
      case ServerHandshake::Outcome::kRefused:
        server_->log("refused " + who() + ": " + step.reason);
        send(*step.reply);
        close_after_flush();
        return;
      case ServerHandshake::Outcome::kJoined:
        timer_.cancel();
        if (auto refused = server_->join(shared_from_this(), step.node, hello_)) {
          if (!server_) return;  // the listener stopped the server
          server_->log("refused " + who() + ": " + *refused);
          send(sync::msg::Refuse{*refused});
          close_after_flush();
        }
        return;
    }
  }

  void write() {
    if (closed_) return;
    if (pending_.empty()) {
      if (closing_) close();
      return;
    }
    in_flight_.swap(pending_);
    pending_.clear();
    writing_ = true;
    asio::async_write(socket_, asio::buffer(in_flight_),
                      [self = shared_from_this()](const std::error_code& ec, std::size_t) {
                        self->writing_ = false;
                        self->in_flight_.clear();
                        if (!self->server_ || self->closed_) return;
                        if (ec) {
                          self->fail("write failed: " + ec.message());
                          return;
                        }
                        self->write();
                      });
  }

  ServerCore* server_;
  asio::ip::tcp::socket socket_;
  asio::steady_timer timer_;
  std::string peer_;
  ServerHandshake handshake_;
  std::optional<config::NodeId> node_;     // joined
  sync::msg::Hello hello_;                 // the last Hello, checked again on a replacement
  std::vector<std::uint8_t> in_;
  std::size_t used_ = 0;
  SteadyClock::time_point last_rx_;        // when bytes last arrived
  std::vector<std::uint8_t> pending_;   // encoded, not yet handed to the socket
  std::vector<std::uint8_t> in_flight_; // being written
  bool writing_ = false;
  bool closing_ = false;
  bool closed_ = false;
  bool retired_ = false;  // replaced by a newer connection, or cut off for malformed input
};

bool ServerCore::is_stale(config::NodeId node) const {
  const auto& s = by_node[node.value];
  return s && s->quiet_for() >= replace_after && !s->has_unread();
}

Result<config::NodeId> ServerCore::check_hello(const sync::msg::Hello& hello) {
  const auto named = config.find_node(hello.node_name);
  // The listener counts a silent node (or one whose disconnect it has not
  // heard yet) as connected until join() drops it, so here only the config's
  // rules apply; the listener's own check runs in join().
  const bool replacing = named && (is_stale(*named) || unreported[named->value]);
  using sync::MasterCore;
  Result<config::NodeId> node = replacing
                                    ? MasterCore::check_hello_ignoring_connected(config, hello)
                                    : listener.check_hello(hello);
  if (!node) return node;
  if (by_node[node->value] && !replacing) {
    return make_error(ErrorCode::kRefused, "node '" + hello.node_name + "' is already connected");
  }
  // Two Hellos for one node both go on to the challenge: the first to
  // authenticate joins and join() refuses the other. Refusing here would let
  // a connection that never authenticates lock the real node out.
  return node;
}

std::optional<std::string> ServerCore::join(const std::shared_ptr<Session>& s, config::NodeId node,
                                            const sync::msg::Hello& hello) {
  // The listener hears of the node's last connection ending before this one joins.
  report_now_if_pending(node);
  if (stopped) return "the master is stopping";
  if (const std::shared_ptr<Session> old = by_node[node.value]) {
    // It may have spoken again since the Hello: then the newcomer is the duplicate.
    if (!is_stale(node)) return "node '" + hello.node_name + "' is already connected";
    // Only a Hello the node could join with may retire the live connection.
    Result<config::NodeId> fits = sync::MasterCore::check_hello_ignoring_connected(config, hello);
    if (!fits) return fits.error().message;
    const std::string quiet_ms = std::to_string(ms_of(old->quiet_for()));
    const std::string reason =
        "replaced by a new connection from " + s->peer() + " after " + quiet_ms + " ms of silence";
    log("node '" + hello.node_name + "': connection from " + old->peer() + " silent for " +
        quiet_ms + " ms, replaced by the connection from " + s->peer());
    retire_joined(node, reason);
    if (stopped) return "the master is stopping";
  }
  // Again: the Hello may have skipped it (replacing), and the listener's state can change.
  Result<config::NodeId> again = listener.check_hello(hello);
  if (!again) return again.error().message;
  if (by_node[node.value]) return "node '" + hello.node_name + "' is already connected";
  s->set_joined(node);
  by_node[node.value] = s;
  listener.on_joined(node);
  return std::nullopt;
}

std::size_t ServerCore::handshaking_count() const {
  return static_cast<std::size_t>(std::count_if(
      sessions.begin(), sessions.end(), [](const auto& s) { return s->handshaking(); }));
}

// Over the cap: closed at once, one log line a second at most.
void ServerCore::turn_away(asio::ip::tcp::socket socket) {
  std::error_code ec;
  const auto remote = socket.remote_endpoint(ec);
  socket.close(ec);
  const auto now = SteadyClock::now();
  if (now - turned_away_logged_at < std::chrono::seconds(1)) {
    ++turned_away_unlogged;
    return;
  }
  std::string line = "closing connection from " +
                     (remote == asio::ip::tcp::endpoint{} ? std::string("unknown peer")
                                                          : endpoint_text(remote)) +
                     ": " + std::to_string(max_handshaking) + " connections are already joining";
  if (turned_away_unlogged > 0) {
    line += " (" + std::to_string(turned_away_unlogged) +
            " more turned away since the last such line)";
  }
  log(line);
  turned_away_logged_at = now;
  turned_away_unlogged = 0;
}

void ServerCore::report_later(config::NodeId node, const std::string& reason) {
  unreported[node.value] = reason;
  asio::post(io, [this, alive = std::weak_ptr<int>(alive), node] {
    if (!alive.expired()) report_now_if_pending(node);
  });
}

void ServerCore::report_now_if_pending(config::NodeId node) {
  std::optional<std::string> reason = std::move(unreported[node.value]);
  unreported[node.value].reset();
  if (reason) listener.on_disconnected(node, *reason);
}

void ServerCore::retire_joined(config::NodeId node, const std::string& reason) {
  const std::shared_ptr<Session> s = std::move(by_node[node.value]);
  by_node[node.value].reset();
  if (s) s->retire(reason);
  listener.on_disconnected(node, reason);
}

void ServerCore::forget(Session* s) {
  for (auto& b : by_node) {
    if (b.get() == s) b.reset();
  }
  for (auto it = sessions.begin(); it != sessions.end(); ++it) {
    if (it->get() == s) {
      sessions.erase(it);
      break;
    }
  }
}

void ServerCore::accept_next() {
  acceptor.async_accept([this](const std::error_code& ec, asio::ip::tcp::socket socket) {
    if (stopped) return;
    if (ec) {
      if (ec != asio::error::operation_aborted) log("accept failed: " + ec.message());
      if (ec == asio::error::operation_aborted) return;
      // Out of descriptors or similar: retry shortly instead of spinning on the error.
      auto retry = std::make_shared<asio::steady_timer>(acceptor.get_executor());
      retry->expires_after(std::chrono::milliseconds(100));
      retry->async_wait([this, retry](const std::error_code& wait_ec) {
        if (!wait_ec && !stopped) accept_next();
      });
      return;
    }
    if (handshaking_count() >= max_handshaking) {
      turn_away(std::move(socket));
      accept_next();
      return;
    }
    std::error_code opt_ec;
    socket.set_option(asio::ip::tcp::no_delay(true), opt_ec);
    if (const std::error_code live_ec = set_liveness_options(socket)) {
      log("cannot set keepalive options: " + live_ec.message());
    }
    const auto remote = socket.remote_endpoint(opt_ec);
    const std::string peer = opt_ec ? std::string("unknown peer") : endpoint_text(remote);
    auto session = std::make_shared<Session>(this, std::move(socket), peer);
    sessions.insert(session);
    session->start();
    accept_next();
  });
}

Server::Server(asio::io_context& io, const config::Config& config, ServerListener& listener,
               ServerOptions options)
    : impl_(std::make_unique<Impl>(io, config, listener, std::move(options))) {}

Server::~Server() { stop(); }

Status Server::start() {
  const config::ClusterConfig& cc = impl_->config.cluster;
  const std::uint16_t port = impl_->options.any_port          ? std::uint16_t{0}
                             : impl_->options.port_override ? impl_->options.port_override
                                                            : cc.master_port;
  std::error_code ec;
  asio::ip::tcp::resolver resolver(impl_->io);
  const auto results = resolver.resolve(cc.master_host, std::to_string(port),
                                        asio::ip::tcp::resolver::passive, ec);
  if (ec || results.empty()) {
    return make_error(ErrorCode::kInvalidInput,
                      "cannot resolve master_host '" + cc.master_host + "': " +
                          (ec ? ec.message() : std::string("no address")));
  }
  const asio::ip::tcp::endpoint ep = results.begin()->endpoint();
  // The config's rule on the address itself (asio calls v4-mapped 127.0.0.1 not loopback).
  if (!config::is_loopback(ep.address().to_string()) && cc.token.empty()) {
    return make_error(ErrorCode::kInvalidInput,
                      "refusing to listen on non-loopback address " + endpoint_text(ep) +
                          " without a cluster token (set cluster.token)");
  }
  auto& acc = impl_->acceptor;
  const std::string where = "cannot listen on " + endpoint_text(ep) + ": ";
  acc.open(ep.protocol(), ec);
  if (!ec) acc.set_option(asio::ip::tcp::acceptor::reuse_address(true), ec);
  if (!ec) acc.bind(ep, ec);
  if (!ec) acc.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    std::error_code ignored;
    acc.close(ignored);
    return make_error(ErrorCode::kIo, where + ec.message());
  }
  impl_->bound_port = acc.local_endpoint(ec).port();
  impl_->accept_next();
  return {};
}

void Server::stop() {
  if (!impl_ || impl_->stopped) return;
  impl_->stopped = true;
  std::error_code ec;
  impl_->acceptor.close(ec);
  // Copy: close() erases from the set.
  const auto sessions = impl_->sessions;
  for (const auto& s : sessions) {
    s->close();
    s->detach();
  }
  impl_->sessions.clear();
  for (auto& b : impl_->by_node) b.reset();
  for (auto& u : impl_->unreported) u.reset();
  impl_->alive.reset();
}

void Server::send(config::NodeId node, const sync::Message& message) {
  if (node.value >= impl_->by_node.size()) return;
  if (const auto& s = impl_->by_node[node.value]) s->send(message);
}

void Server::close_after_flush(config::NodeId node) {
  if (node.value >= impl_->by_node.size()) return;
  if (auto s = impl_->by_node[node.value]) s->close_after_flush();
}

bool Server::is_connected(config::NodeId node) const {
  return node.value < impl_->by_node.size() && impl_->by_node[node.value] != nullptr;
}

std::size_t Server::session_count() const { return impl_->sessions.size(); }

std::uint16_t Server::port() const { return impl_->bound_port; }

std::size_t Server::queued_bytes(config::NodeId node) const {
  if (node.value >= impl_->by_node.size() || !impl_->by_node[node.value]) return 0;
  return impl_->by_node[node.value]->queued();
}

}  // namespace wallsync::master
