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
#include "master/server_core.h"
#include "master/session.h"
#include "sync/master_core.h"

namespace wallsync::master {

namespace {

std::string endpoint_text(const asio::ip::tcp::endpoint& ep) {
  const auto a = ep.address();
  return (a.is_v6() ? "[" + a.to_string() + "]" : a.to_string()) + ":" + std::to_string(ep.port());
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

struct Server::Impl : ServerCore {
  using ServerCore::ServerCore;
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
