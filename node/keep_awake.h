// Keeps this machine's CPUs out of idle while a node runs
// (sync.keep_cpus_awake).
//
// A thread woken on an idle CPU waits for that CPU to leave its idle state:
// tens of µs on a virtual machine (the host must run the halted vCPU again,
// now and then milliseconds later), and on bare metal the exit latency of a
// deep C-state (tens to over a hundred µs). That lands on every Swap arrival
// and every retrace wait. KeepCpusAwake runs one thread per CPU of the
// process's affinity mask, pinned to it, under SCHED_IDLE, spinning on a
// pause instruction and sched_yield: the CPU never halts, and any normal or
// real-time thread that wakes there preempts the spinner at once, so the
// spinners take only time nothing else wants. The price is power: every CPU
// shows busy for the whole run.
// Thread safety: construct and destroy from one thread.
#pragma once

#include <atomic>
#include <thread>
#include <vector>

namespace wallsync::node {

class KeepCpusAwake {
 public:
  // Starts the spinners; a CPU that refuses the pin or SCHED_IDLE gets none.
  KeepCpusAwake();
  ~KeepCpusAwake();  // stops and joins every spinner (within microseconds)
  KeepCpusAwake(const KeepCpusAwake&) = delete;
  KeepCpusAwake& operator=(const KeepCpusAwake&) = delete;

  // How many spinners run: one per CPU they were pinned to under SCHED_IDLE.
  int spinning() const { return running_.load(); }
  // The CPUs of the affinity mask when constructed.
  int cpus() const { return cpus_; }

 private:
  void spin(int cpu);

  std::atomic<bool> stop_{false};
  std::atomic<int> running_{0};
  std::atomic<int> settled_{0};  // spinners that have pinned (or given up)
  int cpus_ = 0;
  std::vector<std::thread> threads_;
};

}  // namespace wallsync::node
