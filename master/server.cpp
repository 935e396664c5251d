#include "master/server.h"

#include <asio.hpp>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <set>
#include <vector>

#include "master/handshake.h"

namespace wallsync::master {

namespace {

std::string endpoint_text(const asio::ip::tcp::endpoint& ep) {
  const auto a = ep.address();
  return (a.is_v6() ? "[" + a.to_string() + "]" : a.to_string()) + ":" + std::to_string(ep.port());
}

}  // namespace

class Session;

// Server::Impl's state, named at namespace scope so Session can use it.

struct ServerCore {
  ServerCore(asio::io_context& io_in, const config::Config& cfg, ServerListener& l, ServerOptions o)
      : io(io_in), config(cfg), listener(l), options(std::move(o)), acceptor(io_in),
        by_node(cfg.nodes.size()) {}

  void log(const std::string& line) const {
    if (options.log) {
      options.log(line);
    } else {
      std::fprintf(stderr, "master: %s\n", line.c_str());
    }
  }
  void accept_next();
  // The Hello check: the listener's, plus "a session mid-handshake already claims it".
  Result<config::NodeId> check_hello(const Session* asking, const sync::msg::Hello& hello);
  void joined(const std::shared_ptr<Session>& s, config::NodeId node);
  void forget(Session* s);

  asio::io_context& io;
  const config::Config& config;
  ServerListener& listener;
  ServerOptions options;
  asio::ip::tcp::acceptor acceptor;
  std::set<std::shared_ptr<Session>> sessions;
  std::vector<std::shared_ptr<Session>> by_node;  // joined sessions, per NodeId
  std::uint16_t bound_port = 0;
  bool stopped = false;
};

struct Server::Impl : ServerCore {
  using ServerCore::ServerCore;
};

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(ServerCore* server, asio::ip::tcp::socket socket, std::string peer)
      : server_(server), socket_(std::move(socket)), timer_(server->io), peer_(std::move(peer)),
        handshake_(server->config.cluster.token, [this](const sync::msg::Hello& h) {
          return server_->check_hello(this, h);
        }),
        in_(2 * sync::kMaxMessageBytes) {}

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
      fail("send queue over " + std::to_string(Server::kMaxQueuedBytes) + " bytes (peer too slow)");
      return;
    }
    if (!writing_) write();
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
  std::optional<config::NodeId> claimed() const { return claimed_; }
  std::size_t queued() const { return pending_.size() + in_flight_.size(); }

 private:
  std::string who() const {
    std::string s = "connection from " + peer_;
    if (!handshake_.claimed_name().empty()) s += " (node '" + handshake_.claimed_name() + "')";
    return s;
  }

  // Closes because of the peer: logs, and tells the listener when it had joined.
  void fail(const std::string& reason) {
    if (closed_ || !server_) return;
    ServerCore* server = server_;
    const auto node = node_;
    server->log("closing " + who() + ": " + reason);
    auto keep = shared_from_this();
    close();
    if (node) server->listener.on_disconnected(*node, reason);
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
          if (self->consume()) self->read();
        });
  }

  // Decodes every whole message in the buffer. False when the session ended.
  bool consume() {
    std::size_t start = 0;
    while (start < used_) {
      auto decoded = sync::decode(std::span<const std::uint8_t>(in_.data() + start, used_ - start));
      if (!decoded) {
        fail("malformed input: " + decoded.error().message);
        return false;
      }
      if (decoded->need_more()) break;
      start += decoded->consumed;
      dispatch(*decoded->message);
      if (closed_ || !server_) return false;
    }
    if (start > 0) {
      std::memmove(in_.data(), in_.data() + start, used_ - start);
      used_ -= start;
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
        claimed_ = step.node;
        send(*step.reply);
        return;
      case ServerHandshake::Outcome::kRefused:
        server_->log("refused " + who() + ": " + step.reason);
        claimed_.reset();
        send(*step.reply);
        close_after_flush();
        return;
      case ServerHandshake::Outcome::kJoined:
        timer_.cancel();
        node_ = step.node;
        claimed_.reset();
        server_->joined(shared_from_this(), step.node);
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
  std::optional<config::NodeId> claimed_;  // accepted Hello, awaiting Auth
  std::vector<std::uint8_t> in_;
  std::size_t used_ = 0;
  std::vector<std::uint8_t> pending_;   // encoded, not yet handed to the socket
  std::vector<std::uint8_t> in_flight_; // being written
  bool writing_ = false;
  bool closing_ = false;
  bool closed_ = false;
};

Result<config::NodeId> ServerCore::check_hello(const Session* asking,
                                                 const sync::msg::Hello& hello) {
  Result<config::NodeId> node = listener.check_hello(hello);
  if (!node) return node;
  if (by_node[node->value]) {
    return make_error(ErrorCode::kRefused, "node '" + hello.node_name + "' is already connected");
  }
  for (const auto& s : sessions) {
    if (s.get() != asking && s->claimed() == *node) {
      return make_error(ErrorCode::kRefused,
                        "node '" + hello.node_name + "' is already connected");
    }
  }
  return node;
}

void ServerCore::joined(const std::shared_ptr<Session>& s, config::NodeId node) {
  by_node[node.value] = s;
  listener.on_joined(node);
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
    std::error_code opt_ec;
    socket.set_option(asio::ip::tcp::no_delay(true), opt_ec);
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
  if (!ep.address().is_loopback() && cc.token.empty()) {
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
