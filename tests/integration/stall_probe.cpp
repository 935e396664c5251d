#include "stall_probe.h"

#include <pthread.h>
#include <sched.h>
#include <time.h>
#include <unistd.h>

namespace wallsync::integration {
namespace {

std::int64_t mono_ns() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

}  // namespace

StallProbe::StallProbe(std::chrono::microseconds threshold)
    : threshold_ns_(threshold.count() * 1000) {
  // One probe per CPU this process may use.
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  std::vector<int> cpus;
  if (sched_getaffinity(0, sizeof allowed, &allowed) == 0) {
    for (int c = 0; c < CPU_SETSIZE; ++c) {
      if (CPU_ISSET(c, &allowed)) cpus.push_back(c);
    }
  }
  if (cpus.empty()) cpus.push_back(-1);  // unpinned
  per_cpu_.resize(cpus.size());
  for (std::size_t i = 0; i < cpus.size(); ++i) {
    threads_.emplace_back([this, i, cpu = cpus[i]] { run(cpu, &per_cpu_[i]); });
  }
}

StallProbe::~StallProbe() { stop(); }

void StallProbe::stop() {
  stop_ = true;
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
  if (stalls_.empty()) {
    for (const auto& v : per_cpu_) stalls_.insert(stalls_.end(), v.begin(), v.end());
  }
}

bool StallProbe::stalled_within(std::int64_t from_ns, std::int64_t to_ns,
                                std::int64_t min_ns) const {
  for (const Stall& s : stalls_) {
    if (s.to_ns - s.from_ns >= min_ns && s.from_ns <= to_ns && s.to_ns >= from_ns) return true;
  }
  return false;
}

void StallProbe::run(int cpu, std::vector<Stall>* out) {
  // A probe that is not pinned and real-time is no witness: realtime() is false.
  bool pinned = false;
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    pinned = pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0;
  }
  sched_param p{};
  p.sched_priority = 30;
  if (!pinned || pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) != 0) realtime_ = false;
  std::int64_t deadline = mono_ns();
  while (!stop_) {
    deadline += 1'000'000;
    const timespec ts{static_cast<time_t>(deadline / 1'000'000'000),
                      static_cast<long>(deadline % 1'000'000'000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0 && !stop_) {
    }
    const std::int64_t woke = mono_ns();
    if (woke - deadline > threshold_ns_) out->push_back(Stall{deadline, woke, cpu});
    if (woke > deadline) deadline = woke;  // no burst of catch-up wake-ups
  }
}

}  // namespace wallsync::integration
