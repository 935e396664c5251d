// One connection to the master: its framing, handshake, write queue, and
// how it ends (closed, refused, retired). Internal to master/server.cpp,
// which defines ServerCore's side of the pair.
// Thread safety: the server's io_context thread only.
#pragma once

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <span>

#include "master/handshake.h"
#include "master/server_core.h"
#include "sync/master_core.h"

namespace wallsync::master {

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(ServerCore* server, asio::ip::tcp::socket socket, std::string peer)
      : server_(server),
        socket_(std::move(socket)),
        timer_(server->io),
        peer_(std::move(peer)),
        handshake_(server->config.cluster.token,
                   [this](const sync::msg::Hello& h) {
                     hello_ = h;
                     return server_->check_hello(h);
                   }),
        in_(kInitialInputBytes),
        last_rx_(SteadyClock::now()) {}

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
  std::optional<config::NodeId> node_;  // joined
  sync::msg::Hello hello_;              // the last Hello, checked again on a replacement
  std::vector<std::uint8_t> in_;
  std::size_t used_ = 0;
  SteadyClock::time_point last_rx_;      // when bytes last arrived
  std::vector<std::uint8_t> pending_;    // encoded, not yet handed to the socket
  std::vector<std::uint8_t> in_flight_;  // being written
  bool writing_ = false;
  bool closing_ = false;
  bool closed_ = false;
  bool retired_ = false;  // replaced by a newer connection, or cut off for malformed input
};

}  // namespace wallsync::master
