// A tiny blocking TCP client that speaks the wire protocol, for tests that
// poke the master directly: refused joins, garbage, oversized lengths.
// Thread safety: one thread.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "sync/protocol.h"

namespace wallsync::integration {

class RawClient {
 public:
  // Connects to 127.0.0.1:port, retrying until `timeout`; check connected().
  RawClient(std::uint16_t port, std::chrono::milliseconds timeout);
  ~RawClient();
  RawClient(const RawClient&) = delete;
  RawClient& operator=(const RawClient&) = delete;

  bool connected() const { return fd_ >= 0; }
  bool send_bytes(std::span<const std::uint8_t> bytes);
  bool send(const sync::Message& m);

  enum class Read { kMessage, kClosed, kTimeout, kError };
  // The next message, waiting up to `timeout`.
  Read read(sync::Message& out, std::chrono::milliseconds timeout);
  // Reads (and drops) messages until the master closes the connection.
  bool wait_closed(std::chrono::milliseconds timeout);

  struct Join {
    bool welcomed = false;
    std::optional<std::string> refused;  // the Refuse reason
    bool closed = false;                 // closed without Refuse or Welcome
  };
  // Hello, then answers a Challenge with HMAC(token, nonce || node name).
  Join join(const sync::msg::Hello& hello, const std::string& token,
            std::chrono::milliseconds timeout = std::chrono::milliseconds(3000));

 private:
  int fd_ = -1;
  std::vector<std::uint8_t> buf_;
};

}  // namespace wallsync::integration
