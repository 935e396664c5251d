#include "node/keep_awake.h"

#include <pthread.h>
#include <sched.h>

namespace wallsync::node {
namespace {

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();  // spares a hyper-thread sibling, and power
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}

}  // namespace

KeepCpusAwake::KeepCpusAwake() {
  cpu_set_t mask;
  CPU_ZERO(&mask);
  if (sched_getaffinity(0, sizeof mask, &mask) != 0) return;
  cpus_ = CPU_COUNT(&mask);
  for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu) {
    if (CPU_ISSET(cpu, &mask)) threads_.emplace_back([this, cpu] { spin(cpu); });
  }
  // Constructed means running: callers and tests may count the spinners.
  while (settled_.load() < static_cast<int>(threads_.size())) std::this_thread::yield();
}

KeepCpusAwake::~KeepCpusAwake() {
  stop_.store(true, std::memory_order_relaxed);
  for (auto& t : threads_) t.join();
}

void KeepCpusAwake::spin(int cpu) {
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(cpu, &one);
  const sched_param none{};
  // Both or neither: an unpinned spinner would crowd the CPUs it wanders to,
  // and one at normal priority would take time from the wall's own threads.
  const bool ok = pthread_setaffinity_np(pthread_self(), sizeof one, &one) == 0 &&
                  pthread_setschedparam(pthread_self(), SCHED_IDLE, &none) == 0;
  if (ok) running_.fetch_add(1);
  settled_.fetch_add(1);
  if (!ok) return;
  while (!stop_.load(std::memory_order_relaxed)) {
    cpu_relax();
    // SCHED_IDLE is only a small weight, not a lower class: the scheduler may
    // pick a spinner over a runnable ordinary thread (one it preempted, not
    // woke) and leave it there until the next tick, milliseconds. Yielding
    // hands such a thread the CPU within one turn of this loop.
    sched_yield();
  }
  running_.fetch_sub(1);
}

}  // namespace wallsync::node
