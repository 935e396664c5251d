#include "raw_client.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <thread>

#include "master/handshake.h"

namespace wallsync::integration {

RawClient::RawClient(std::uint16_t port, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  do {
    const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(port);
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) {
      int one = 1;
      setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      fd_ = fd;
      return;
    }
    close(fd);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  } while (std::chrono::steady_clock::now() < deadline);
}

RawClient::~RawClient() {
  if (fd_ >= 0) close(fd_);
}

bool RawClient::send_bytes(std::span<const std::uint8_t> bytes) {
  std::size_t off = 0;
  while (off < bytes.size()) {
    const ssize_t n = ::send(fd_, bytes.data() + off, bytes.size() - off, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    off += static_cast<std::size_t>(n);
  }
  return true;
}

bool RawClient::send(const sync::Message& m) { return send_bytes(sync::encode(m)); }

RawClient::Read RawClient::read(sync::Message& out, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (!buf_.empty()) {
      auto d = sync::decode(buf_);
      if (!d) return Read::kError;
      if (!d->need_more()) {
        out = *d->message;
        buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(d->consumed));
        return Read::kMessage;
      }
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return Read::kTimeout;
    pollfd p{fd_, POLLIN, 0};
    const int r = poll(&p, 1, static_cast<int>(left.count()));
    if (r == 0) return Read::kTimeout;
    if (r < 0) {
      if (errno == EINTR) continue;
      return Read::kError;
    }
    std::uint8_t chunk[8192];
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
    if (n == 0) return Read::kClosed;
    if (n < 0) return errno == ECONNRESET ? Read::kClosed : Read::kError;
    buf_.insert(buf_.end(), chunk, chunk + n);
  }
}

bool RawClient::wait_closed(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    sync::Message m;
    switch (read(m, left)) {
      case Read::kMessage: continue;
      case Read::kClosed: return true;
      case Read::kError: buf_.clear(); continue;  // undecodable tail: keep waiting for EOF
      case Read::kTimeout: return false;
    }
  }
}

RawClient::Join RawClient::join(const sync::msg::Hello& hello, const std::string& token,
                                std::chrono::milliseconds timeout) {
  Join j;
  if (!send(hello)) {
    j.closed = true;
    return j;
  }
  for (;;) {
    sync::Message m;
    const Read r = read(m, timeout);
    if (r != Read::kMessage) {
      j.closed = true;
      return j;
    }
    if (const auto* c = std::get_if<sync::msg::Challenge>(&m)) {
      sync::msg::Auth auth;
      auth.mac = master::compute_join_mac(token, c->nonce, hello.node_name);
      send(auth);
      continue;
    }
    if (const auto* f = std::get_if<sync::msg::Refuse>(&m)) {
      j.refused = f->reason;
      return j;
    }
    if (std::holds_alternative<sync::msg::Welcome>(m)) {
      j.welcomed = true;
      return j;
    }
  }
}

}  // namespace wallsync::integration
