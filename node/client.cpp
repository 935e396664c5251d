#include "node/client.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <utility>
#include <vector>

#include <asio.hpp>

namespace wallsync::node {

sync::Duration Backoff::next() {
  ++attempts_;
  if (current_ <= sync::Duration::zero()) {
    current_ = policy_.initial;
  } else {
    const double grown = static_cast<double>(current_.count()) * std::max(1.0, policy_.factor);
    const double capped = std::min(grown, static_cast<double>(policy_.max.count()));
    current_ = sync::Duration(static_cast<std::int64_t>(capped));
  }
  return std::min(current_, policy_.max);
}

namespace {

using asio::ip::tcp;
using SteadyTime = std::chrono::steady_clock::time_point;

std::string seconds_text(sync::Duration d) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f s", static_cast<double>(d.count()) * 1e-9);
  return buf;
}

// Silence windows extended in a row because this process itself ran late.
constexpr int kMaxLateChecks = 3;

}  // namespace

struct Client::Impl : std::enable_shared_from_this<Client::Impl> {
  enum class State { kIdle, kConnecting, kAwaitChallenge, kAwaitWelcome, kJoined, kClosed };

  Impl(asio::io_context& io_ctx, ClientOptions opts)
      : io(io_ctx),
        options(std::move(opts)),
        socket(io_ctx),
        retry_timer(io_ctx),
        deadline_timer(io_ctx),
        flush_timer(io_ctx),
        backoff(options.backoff),
        peer(options.host + ":" + std::to_string(options.port)) {}

  asio::io_context& io;
  ClientOptions options;
  tcp::socket socket;
  asio::steady_timer retry_timer;
  asio::steady_timer deadline_timer;  // handshake timeout, then the silence check
  asio::steady_timer flush_timer;
  Backoff backoff;
  std::string peer;
  State state = State::kIdle;
  SteadyTime connect_until{};
  SteadyTime last_rx{};
  int late_checks = 0;  // silence checks in a row that fired late (reset on receipt)
  std::string last_connect_error;
  bool said_waiting = false;
  int attempts = 0;  // connection attempts started
  JoinHandler on_join;
  MessageHandler on_message;
  CloseHandler on_close;
  std::vector<std::uint8_t> rx;
  std::array<std::uint8_t, 16 * 1024> chunk{};
  std::deque<std::vector<std::uint8_t>> tx;
  bool writing = false;
  std::function<void()> flush_done;

  void log(const std::string& line) const {
    if (options.log) options.log(line);
  }

  void connect() {
    ++attempts;
    state = State::kConnecting;
    tcp::resolver resolver(io);
    asio::error_code ec;
    const auto endpoints = resolver.resolve(options.host, std::to_string(options.port),
                                            tcp::resolver::numeric_service, ec);
    if (ec) {
      connect_failed(ec);
      return;
    }
    asio::async_connect(
        socket, endpoints,
        [self = shared_from_this()](const asio::error_code& e, const tcp::endpoint&) {
          self->on_connected(e);
        });
  }

  void connect_failed(const asio::error_code& ec) { connect_failed(ec.message()); }

  void connect_failed(const std::string& reason) {
    if (state != State::kConnecting) return;
    last_connect_error = reason;
    asio::error_code ignored;
    socket.close(ignored);
    const auto now = std::chrono::steady_clock::now();
    // The last try lands on the deadline, so the node waits as long as it said.
    const auto delay = std::min<std::chrono::steady_clock::duration>(backoff.next(), connect_until - now);
    if (now >= connect_until) {
      fail(make_error(ErrorCode::kUnavailable, "master " + peer + " not reachable after " +
                                                   std::to_string(attempts) + " attempts (" +
                                                   last_connect_error + ")"));
      return;
    }
    if (!said_waiting) {
      said_waiting = true;
      log("master " + peer + " not up yet (" + last_connect_error + "); retrying for up to " +
          seconds_text(std::chrono::duration_cast<sync::Duration>(connect_until - now)));
    }
    retry_timer.expires_after(delay);
    retry_timer.async_wait([self = shared_from_this()](const asio::error_code& e) {
      if (!e && self->state == State::kConnecting) self->connect();
    });
  }

  void on_connected(const asio::error_code& ec) {
    if (state != State::kConnecting) return;
    if (ec) {
      connect_failed(ec);
      return;
    }
    asio::error_code ignored;
    socket.set_option(tcp::no_delay(true), ignored);
    state = State::kAwaitChallenge;
    send(options.hello);
    deadline_timer.expires_after(options.handshake_timeout);
    deadline_timer.async_wait([self = shared_from_this()](const asio::error_code& e) {
      if (e) return;
      if (self->state == State::kAwaitChallenge || self->state == State::kAwaitWelcome) {
        self->fail(make_error(ErrorCode::kTimeout,
                              "no answer to the join from master " + self->peer + " within " +
                                  seconds_text(self->options.handshake_timeout)));
      }
    });
    read();
  }

  void read() {
    socket.async_read_some(asio::buffer(chunk),
                           [self = shared_from_this()](const asio::error_code& e, std::size_t n) {
                             self->on_read(e, n);
                           });
  }

  void on_read(const asio::error_code& ec, std::size_t n) {
    if (state == State::kClosed) return;
    if (ec) {
      const bool eof = ec == asio::error::eof || ec == asio::error::connection_reset;
      if (state == State::kAwaitChallenge && rx.empty()) {
        // Closed before any answer: a master turning connections away while
        // many join, or one stopping. Retried like a refused connect, within
        // the connect deadline; a refusal always comes as a Refuse first.
        deadline_timer.cancel();
        state = State::kConnecting;
        connect_failed("it closed the connection before answering the join");
        return;
      }
      if (state == State::kJoined) {
        fail(make_error(ErrorCode::kIo, eof ? "connection closed" : ec.message()));
      } else {
        fail(make_error(ErrorCode::kIo, "master " + peer +
                                            " closed the connection during the join" +
                                            (eof ? std::string() : " (" + ec.message() + ")")));
      }
      return;
    }
    last_rx = std::chrono::steady_clock::now();
    late_checks = 0;
    rx.insert(rx.end(), chunk.begin(), chunk.begin() + static_cast<std::ptrdiff_t>(n));
    std::size_t used = 0;
    while (state != State::kClosed) {
      auto decoded = sync::decode(std::span<const std::uint8_t>(rx).subspan(used));
      if (!decoded) {
        fail(make_error(ErrorCode::kProtocol,
                        "malformed message from master " + peer + ": " + decoded.error().message));
        return;
      }
      if (decoded->need_more()) break;
      used += decoded->consumed;
      dispatch(*decoded->message);
    }
    if (state == State::kClosed) return;
    rx.erase(rx.begin(), rx.begin() + static_cast<std::ptrdiff_t>(used));
    read();
  }

  void dispatch(const sync::Message& m) {
    if (state == State::kJoined) {
      if (on_message) on_message(m);
      return;
    }
    if (const auto* refuse = std::get_if<sync::msg::Refuse>(&m)) {
      fail(make_error(ErrorCode::kRefused, refuse->reason));
    } else if (const auto* ch = std::get_if<sync::msg::Challenge>(&m);
               ch && state == State::kAwaitChallenge) {
      sync::msg::Auth auth;
      auth.mac = compute_join_mac(options.token, ch->nonce, options.hello.node_name);
      send(auth);
      state = State::kAwaitWelcome;
    } else if (const auto* w = std::get_if<sync::msg::Welcome>(&m);
               w && state == State::kAwaitWelcome) {
      state = State::kJoined;
      arm_silence_check(options.silence_timeout);
      JoinHandler handler = std::move(on_join);
      on_join = nullptr;
      if (handler) handler(*w);
    } else {
      fail(make_error(ErrorCode::kProtocol, std::string("unexpected ") +
                                                sync::type_name(sync::type_of(m)) +
                                                " from master " + peer + " during the join"));
    }
  }

  // Fires at last_rx + silence; re-arms itself while messages keep coming.
  // Silence counts only while this process runs: a check that fires far past
  // its due time means the node itself was stopped or starved (SIGSTOP, a
  // stalled machine), and bytes already waiting on the socket mean the master
  // did talk. Either way the master gets a fresh window.
  void arm_silence_check(sync::Duration after) {
    const auto due = std::chrono::steady_clock::now() + after;
    deadline_timer.expires_at(due);
    deadline_timer.async_wait([self = shared_from_this(), due](const asio::error_code& e) {
      if (e || self->state != State::kJoined) return;
      const auto now = std::chrono::steady_clock::now();
      const auto limit = self->options.silence_timeout;
      asio::error_code ignored;
      if (self->socket.available(ignored) > 0) {
        self->last_rx = now;
      } else if (now - due > limit / 4 && self->late_checks < kMaxLateChecks) {
        ++self->late_checks;  // bounded: a node that is always late still concludes
        self->last_rx = now;
      }
      const auto quiet = now - self->last_rx;
      if (quiet >= limit) {
        self->fail(make_error(ErrorCode::kTimeout, "no message for " + seconds_text(limit)));
      } else {
        self->arm_silence_check(std::chrono::duration_cast<sync::Duration>(limit - quiet));
      }
    });
  }

  void send(const sync::Message& m) {
    if (state == State::kClosed || state == State::kIdle || state == State::kConnecting) return;
    tx.push_back(sync::encode(m));
    write();
  }

  void write() {
    if (writing || tx.empty()) {
      if (!writing && tx.empty() && flush_done) finish_flush();
      return;
    }
    writing = true;
    asio::async_write(socket, asio::buffer(tx.front()),
                      [self = shared_from_this()](const asio::error_code& e, std::size_t) {
                        self->writing = false;
                        if (self->state == State::kClosed) return;
                        if (e) {
                          self->fail(make_error(ErrorCode::kIo, e.message()));
                          return;
                        }
                        self->tx.pop_front();
                        self->write();
                      });
  }

  void finish_flush() {
    std::function<void()> done = std::move(flush_done);
    flush_done = nullptr;
    close();
    if (done) done();
  }

  void close_after_flush(sync::Duration grace, std::function<void()> done) {
    if (state == State::kClosed) {
      if (done) done();
      return;
    }
    flush_done = std::move(done);
    flush_timer.expires_after(grace);
    flush_timer.async_wait([self = shared_from_this()](const asio::error_code& e) {
      if (!e && self->flush_done) self->finish_flush();
    });
    write();
  }

  // Ends the connection and reports why, once.
  void fail(const Error& error) {
    const bool was_joined = state == State::kJoined;
    JoinHandler join = std::move(on_join);
    CloseHandler closed = std::move(on_close);
    std::function<void()> done = std::move(flush_done);
    close();
    if (was_joined) {
      if (closed) closed(error);
    } else if (join) {
      join(error);
    }
    if (done) done();
  }

  void close() {
    state = State::kClosed;
    on_join = nullptr;
    on_message = nullptr;
    on_close = nullptr;
    asio::error_code ignored;
    retry_timer.cancel();
    deadline_timer.cancel();
    flush_timer.cancel();
    socket.shutdown(tcp::socket::shutdown_both, ignored);
    socket.close(ignored);
  }
};

Client::Client(asio::io_context& io, ClientOptions options)
    : impl_(std::make_shared<Impl>(io, std::move(options))) {}

Client::~Client() {
  impl_->close();
}

void Client::start(JoinHandler on_join, MessageHandler on_message, CloseHandler on_close) {
  Impl& s = *impl_;
  if (s.state != Impl::State::kIdle) return;
  s.on_join = std::move(on_join);
  s.on_message = std::move(on_message);
  s.on_close = std::move(on_close);
  s.connect_until =
      std::chrono::steady_clock::now() +
      std::chrono::duration_cast<std::chrono::steady_clock::duration>(s.options.connect_deadline);
  s.connect();
}

void Client::send(const sync::Message& message) {
  impl_->send(message);
}

void Client::close_after_flush(sync::Duration grace, std::function<void()> done) {
  impl_->close_after_flush(grace, std::move(done));
}

void Client::close() {
  impl_->close();
}

bool Client::joined() const {
  return impl_->state == Impl::State::kJoined;
}
int Client::connect_attempts() const {
  return impl_->attempts;
}
const std::string& Client::peer() const {
  return impl_->peer;
}

}  // namespace wallsync::node
