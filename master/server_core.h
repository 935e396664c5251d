// The server's shared state (ServerCore) and the types both it and a
// connection (master/session.h) use. Internal to master/server.cpp.
// Thread safety: the server's io_context thread only.
#pragma once

#include <asio.hpp>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "master/server.h"
#include "sync/node_core.h"

namespace wallsync::master {

using SteadyClock = std::chrono::steady_clock;

inline std::int64_t ms_of(SteadyClock::duration d) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(d).count();
}

class Session;

// Server::Impl's state, named at namespace scope so Session can use it.

struct ServerCore {
  ServerCore(asio::io_context& io_in, const config::Config& cfg, ServerListener& l, ServerOptions o)
      : io(io_in),
        config(cfg),
        listener(l),
        options(std::move(o)),
        acceptor(io_in),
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
  std::vector<std::shared_ptr<Session>> by_node;       // joined sessions, per NodeId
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

}  // namespace wallsync::master
