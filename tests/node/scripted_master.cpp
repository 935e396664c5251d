#include "scripted_master.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sodium.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdlib>

#include "node/system_clock.h"
#include "sync/house_sync.h"

namespace wallsync::node::testing {
namespace {

int make_listener(std::uint16_t port, std::uint16_t* bound) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) std::abort();
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(fd, 8) != 0)
    std::abort();
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  *bound = ntohs(a.sin_port);
  return fd;
}

bool wait_readable(int fd, std::chrono::milliseconds timeout) {
  pollfd p{fd, POLLIN, 0};
  return ::poll(&p, 1, static_cast<int>(timeout.count())) > 0;
}

}  // namespace

ScriptedMaster::ScriptedMaster(std::uint16_t port) {
  listen_fd_ = make_listener(port, &port_);
}

ScriptedMaster::~ScriptedMaster() {
  close_connection();
  if (listen_fd_ >= 0) ::close(listen_fd_);
}

std::uint16_t ScriptedMaster::free_port() {
  std::uint16_t port = 0;
  ::close(make_listener(0, &port));
  return port;
}

bool ScriptedMaster::accept(Ms timeout) {
  if (!wait_readable(listen_fd_, timeout)) return false;
  close_connection();
  conn_fd_ = ::accept(listen_fd_, nullptr, nullptr);
  const int one = 1;
  if (conn_fd_ >= 0) ::setsockopt(conn_fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return conn_fd_ >= 0;
}

std::optional<sync::Message> ScriptedMaster::read(Ms timeout) {
  for (;;) {
    auto d = sync::decode(rx_);
    if (!d) return std::nullopt;
    if (!d->need_more()) {
      rx_.erase(rx_.begin(), rx_.begin() + static_cast<std::ptrdiff_t>(d->consumed));
      return std::move(d->message);
    }
    if (conn_fd_ < 0 || !wait_readable(conn_fd_, timeout)) return std::nullopt;
    std::uint8_t buf[4096];
    const ssize_t n = ::recv(conn_fd_, buf, sizeof buf, 0);
    if (n <= 0) return std::nullopt;
    rx_.insert(rx_.end(), buf, buf + n);
  }
}

bool ScriptedMaster::write(const sync::Message& m) {
  return write_bytes(sync::encode(m));
}

bool ScriptedMaster::write_bytes(std::span<const std::uint8_t> bytes) {
  std::size_t done = 0;
  while (conn_fd_ >= 0 && done < bytes.size()) {
    const ssize_t n = ::send(conn_fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return done == bytes.size();
}

bool ScriptedMaster::wait_eof(Ms timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (conn_fd_ >= 0) {
    const auto left = std::chrono::duration_cast<Ms>(until - std::chrono::steady_clock::now());
    if (left <= Ms(0) || !wait_readable(conn_fd_, left)) return false;
    std::uint8_t buf[4096];
    const ssize_t n = ::recv(conn_fd_, buf, sizeof buf, 0);
    if (n <= 0) return true;
  }
  return false;
}

void ScriptedMaster::close_connection() {
  if (conn_fd_ >= 0) ::close(conn_fd_);
  conn_fd_ = -1;
  rx_.clear();
}

ScriptedMaster::JoinResult ScriptedMaster::join(const std::string& token32,
                                                const sync::msg::Welcome& welcome) {
  JoinResult r;
  r.hello = read_until<sync::msg::Hello>();
  if (!r.hello) return r;
  sync::msg::Challenge challenge;
  randombytes_buf(challenge.nonce.data(), challenge.nonce.size());
  write(challenge);
  const std::optional<sync::msg::Auth> auth = read_until<sync::msg::Auth>();
  if (!auth || token32.size() != crypto_auth_hmacsha256_KEYBYTES) return r;
  std::vector<std::uint8_t> signed_bytes(challenge.nonce.begin(), challenge.nonce.end());
  signed_bytes.insert(signed_bytes.end(), r.hello->node_name.begin(), r.hello->node_name.end());
  r.mac_ok =
      crypto_auth_hmacsha256_verify(auth->mac.data(), signed_bytes.data(), signed_bytes.size(),
                                    reinterpret_cast<const unsigned char*>(token32.data())) == 0;
  write(r.mac_ok ? sync::Message(welcome) : sync::Message(sync::msg::Refuse{"bad token"}));
  return r;
}

void FrameScript::run(ScriptedMaster& m, const std::string& token32, int frames) {
  const sync::HouseSync house = sync::HouseSync::from_refresh(60.0, SystemClock::read());
  if (!m.accept(std::chrono::milliseconds(20000))) return void(failure = "no connection");
  sync::msg::Welcome w;
  w.node_id = config::NodeId{0};
  w.house_epoch_ns = house.epoch_ns;
  w.house_period_fs = house.period_fs;
  w.join_frame = sync::FrameNumber{1};
  joined = m.join(token32, w).mac_ok;
  if (!joined) return void(failure = "join failed");
  std::int64_t started = 0;
  for (;;) {
    std::optional<sync::Message> msg = m.read(std::chrono::milliseconds(20000));
    if (!msg) return void(failure = "node went silent");
    if (const auto* tr = std::get_if<sync::msg::TimeRequest>(&*msg)) {
      const std::int64_t t = sync::to_ns(SystemClock::read());
      m.write(sync::msg::TimeResponse{tr->t1_ns, t, t});
    } else if (std::get_if<sync::msg::GenlockReport>(&*msg) && started == 0) {
      m.write(sync::msg::FrameStart{sync::FrameNumber{started = 1}, 0, {}});
    } else if (const auto* ready = std::get_if<sync::msg::Ready>(&*msg)) {
      for (const auto& r : ready->records) records[r.frame.value] = r;
      if (ready->frame.value > frames) {  // the drain frame: its records are in
        m.write(sync::msg::Quit{"run complete"});
        eof_after_quit = m.wait_eof();
        return;
      }
      const sync::TimePoint now = SystemClock::read();
      const std::int64_t target = house.index_at_or_after(now + std::chrono::milliseconds(5));
      targets[ready->frame.value] = target;
      m.write(sync::msg::Swap{ready->frame, target, sync::to_ns(now)});
      m.write(sync::msg::FrameStart{sync::FrameNumber{++started}, started * 16'666'667, {}});
    }
  }
}

}  // namespace wallsync::node::testing
