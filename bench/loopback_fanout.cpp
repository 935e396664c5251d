// The floor under a master-based swap barrier on this machine: one sender
// process writes a small message to N receiver processes over loopback TCP,
// as the master sends Swap; the time from the sender's first write to the
// last receiver reading it, on CLOCK_MONOTONIC, with no barrier logic at all.
// Receivers either sleep in recv() between messages (SCHED_FIFO 9, like a
// node's network thread) or poll with MSG_DONTWAIT and sched_yield (normal
// priority, like sync.swap_poll_us); the sender runs at SCHED_FIFO 12 like
// the master's loop. One message every 2 ms, so idle cores do go idle. In
// mode "awake" receivers sleep as in "sleep", and each keeps the CPUs out of
// idle as a node does with sync.keep_cpus_awake (node/keep_cpus_awake.h).
// Usage: wallsync_loopback_fanout N sleep|poll|awake [ITERATIONS]
// Prints: "loopback_fanout receivers=N mode=M iterations=I p50_us=… p99_us=…".
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "node/keep_cpus_awake.h"
#include "sample_stats.h"

namespace {

using wallsync::bench::now_ns;
using wallsync::bench::percentile;

void set_fifo(int priority) {
  sched_param p{};
  p.sched_priority = priority;
  sched_setscheduler(0, SCHED_FIFO, &p);  // refused: run at normal priority
}

[[noreturn]] void die(const char* what) {
  std::perror(what);
  std::exit(2);
}

void no_delay(int fd) {
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
}

// Reads 8-byte iteration numbers until the sender closes; stamps each arrival.
void receive(int fd, bool poll, std::atomic<std::int64_t>* stamps, int iterations) {
  if (!poll) set_fifo(9);
  std::int64_t i = 0;
  std::size_t have = 0;
  for (;;) {
    const ssize_t n =
        recv(fd, reinterpret_cast<char*>(&i) + have, sizeof i - have, poll ? MSG_DONTWAIT : 0);
    if (n == 0) return;
    if (n < 0) {
      if (errno == EAGAIN || errno == EINTR) {
        if (poll) sched_yield();
        continue;
      }
      return;
    }
    have += static_cast<std::size_t>(n);
    if (have < sizeof i) continue;
    have = 0;
    if (i >= 0 && i < iterations) stamps[i].store(now_ns(), std::memory_order_relaxed);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s N sleep|poll|awake [ITERATIONS]\n", argv[0]);
    return 2;
  }
  const int receivers = std::atoi(argv[1]);
  const std::string mode = argv[2];
  const bool poll = mode == "poll";
  const bool awake = mode == "awake";
  if (!poll && !awake && mode != "sleep") {
    std::fprintf(stderr, "%s: mode must be sleep, poll or awake, not \"%s\"\n", argv[0], argv[2]);
    return 2;
  }
  const int iterations = argc > 3 ? std::atoi(argv[3]) : 2000;
  const int warmup = 100;
  if (receivers < 1 || receivers > 64 || iterations < 1) {
    std::fprintf(stderr, "%s: N must be 1..64 and ITERATIONS >= 1\n", argv[0]);
    return 2;
  }
  const int total = warmup + iterations;
  const std::size_t bytes = sizeof(std::atomic<std::int64_t>) * total * receivers;
  void* shared = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  if (shared == MAP_FAILED) die("mmap");
  auto* stamps = static_cast<std::atomic<std::int64_t>*>(shared);

  const int listener = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  if (listener < 0 || bind(listener, reinterpret_cast<sockaddr*>(&addr), len) != 0 ||
      listen(listener, receivers) != 0 ||
      getsockname(listener, reinterpret_cast<sockaddr*>(&addr), &len) != 0)
    die("listen");

  std::vector<pid_t> children;
  std::vector<int> peers;
  for (int r = 0; r < receivers; ++r) {
    const pid_t pid = fork();
    if (pid < 0) die("fork");
    if (pid == 0) {
      const int fd = socket(AF_INET, SOCK_STREAM, 0);
      if (fd < 0 || connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0)
        die("connect");
      no_delay(fd);
      // Threads do not survive fork: each receiver starts its own spinners.
      std::optional<wallsync::node::KeepCpusAwake> awake_cpus;
      if (awake) awake_cpus.emplace();
      receive(fd, poll, stamps + static_cast<std::size_t>(r) * total, total);
      awake_cpus.reset();
      _exit(0);
    }
    children.push_back(pid);
    const int fd = accept(listener, nullptr, nullptr);
    if (fd < 0) die("accept");
    no_delay(fd);
    peers.push_back(fd);
  }

  set_fifo(12);
  std::vector<std::int64_t> sent(static_cast<std::size_t>(total));
  for (std::int64_t i = 0; i < total; ++i) {
    const timespec gap{0, 2'000'000};
    nanosleep(&gap, nullptr);
    sent[i] = now_ns();
    for (const int fd : peers) {
      if (send(fd, &i, sizeof i, MSG_NOSIGNAL) != static_cast<ssize_t>(sizeof i)) die("send");
    }
  }
  const timespec settle{0, 20'000'000};
  nanosleep(&settle, nullptr);
  for (const int fd : peers) close(fd);
  for (const pid_t pid : children) waitpid(pid, nullptr, 0);

  std::vector<double> us;
  int lost = 0;
  for (int i = warmup; i < total; ++i) {
    std::int64_t last = 0;
    for (int r = 0; r < receivers; ++r)
      last = std::max(last, stamps[static_cast<std::size_t>(r) * total + i].load());
    if (last == 0) {
      ++lost;
      continue;
    }
    us.push_back(static_cast<double>(last - sent[i]) * 1e-3);
  }
  if (us.empty()) {
    std::fprintf(stderr, "%s: no message arrived\n", argv[0]);
    return 1;
  }
  std::printf(
      "loopback_fanout receivers=%d mode=%s iterations=%d p50_us=%.1f p99_us=%.1f lost=%d\n",
      receivers, mode.c_str(), iterations, percentile(us, 0.50), percentile(us, 0.99), lost);
  return 0;
}
