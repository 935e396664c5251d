// A master that speaks the wire protocol by script, for the client and node
// process tests: a real TCP listener on 127.0.0.1 (ephemeral port unless
// given), blocking POSIX I/O with timeouts, one connection at a time. It runs
// on a thread of the test while the code under test runs its own loop.
// Thread safety: one thread uses it (the script's).
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "sync/protocol.h"

namespace wallsync::node::testing {

class ScriptedMaster {
 public:
  using Ms = std::chrono::milliseconds;

  // Listens at once; port 0 picks a free one.
  explicit ScriptedMaster(std::uint16_t port = 0);
  ~ScriptedMaster();
  ScriptedMaster(const ScriptedMaster&) = delete;
  ScriptedMaster& operator=(const ScriptedMaster&) = delete;

  // A port that nothing listens on right now (bound once, then released).
  static std::uint16_t free_port();

  std::uint16_t port() const { return port_; }
  bool accept(Ms timeout = Ms(5000));
  // The next whole message; nullopt on EOF, error, timeout or bad bytes.
  std::optional<sync::Message> read(Ms timeout = Ms(5000));
  // Reads until a message of type T arrives (others are skipped); nullopt as read().
  template <typename T>
  std::optional<T> read_until(Ms timeout = Ms(5000)) {
    for (;;) {
      std::optional<sync::Message> m = read(timeout);
      if (!m) return std::nullopt;
      if (auto* t = std::get_if<T>(&*m)) return *t;
    }
  }
  bool write(const sync::Message& m);
  bool write_bytes(std::span<const std::uint8_t> bytes);
  // True when the peer closed (EOF) within the timeout.
  bool wait_eof(Ms timeout = Ms(5000));
  void close_connection();

  // The whole join, as the real master does it: Hello (returned), Challenge,
  // Auth checked against HMAC-SHA-256(token, nonce || name) with libsodium's
  // one-shot verify (token must be 32 bytes), then Welcome or Refuse.
  struct JoinResult {
    std::optional<sync::msg::Hello> hello;
    bool mac_ok = false;
  };
  JoinResult join(const std::string& token32, const sync::msg::Welcome& welcome);

 private:
  int listen_fd_ = -1;
  int conn_fd_ = -1;
  std::uint16_t port_ = 0;
  std::vector<std::uint8_t> rx_;
};

// Plays the master's part of a whole run for one node (MasterCore's order:
// Swap f, then FrameStart f+1; one more FrameStart drains the last records and
// its Ready is answered with Quit), answering every TimeRequest with master
// time = CLOCK_MONOTONIC. House sync at 60 Hz from the join.
struct FrameScript {
  std::map<std::int64_t, sync::NodeFrameRecord> records;  // by frame
  std::map<std::int64_t, std::int64_t> targets;           // frame -> house retrace
  bool joined = false;
  bool eof_after_quit = false;
  std::string failure;  // empty when the script ran to the end

  void run(ScriptedMaster& m, const std::string& token32, int frames);
};

}  // namespace wallsync::node::testing
