// Keeps this machine's CPUs out of idle while a node runs
// (sync.keep_cpus_awake).
//
// A thread woken on an idle CPU waits for that CPU to leave its idle state:
// tens of µs on a virtual machine (the host must run the halted vCPU again,
// now and then milliseconds later), and on bare metal the exit latency of a
// deep C-state (tens to over a hundred µs). That lands on every Swap arrival
// and every retrace wait. KeepCpusAwake starts one thread per CPU of the
// process's affinity mask, created pinned to it and moved to SCHED_IDLE at
// once, spinning on a pause instruction and sched_yield: its CPU does not halt, and a normal or
// real-time thread that wakes there preempts the spinner at once. What it
// still costs: power and heat (every CPU busy for the whole run), turbo
// headroom on bare metal, and on a hyper-threaded core some of the sibling's
// throughput. Under a CPU quota (cgroup CFS bandwidth) below the CPU count the
// spinners would use up the quota and get the whole node throttled, so none
// start there.
// Thread safety: construct, stop and destroy from one thread.
#pragma once

#include <pthread.h>

#include <atomic>
#include <string>
#include <vector>

namespace wallsync::node {

class KeepCpusAwake {
 public:
  // Starts the spinners; a CPU whose spinner cannot be created gets none.
  KeepCpusAwake();
  ~KeepCpusAwake();  // stop(), then joins every spinner
  KeepCpusAwake(const KeepCpusAwake&) = delete;
  KeepCpusAwake& operator=(const KeepCpusAwake&) = delete;

  // Does not block: the spinners leave their loops, raised back to the normal
  // policy where the system allows it, so that on a busy machine they get to
  // run and exit while the caller finishes its own work.
  void stop();

  int spinning() const { return static_cast<int>(threads_.size()); }
  int cpus() const { return cpus_; }  // in the affinity mask
  // Why fewer than cpus() spin (empty when all do), for the node's log.
  const std::string& shortfall() const { return shortfall_; }

 private:
  std::atomic<bool> stop_{false};
  int cpus_ = 0;
  std::string shortfall_;
  std::vector<pthread_t> threads_;
};

// The CFS bandwidth limit of this process's cgroup, or of one above it, that
// allows fewer than `cpus` CPUs, as "FILE: CONTENT"; empty when there is none.
// `proc_self_cgroup` is the text of /proc/self/cgroup and `cgroup_root` the
// cgroup mount folder (/sys/fs/cgroup); both cgroup v2 (cpu.max) and v1
// (cpu.cfs_quota_us, cpu.cfs_period_us) are read.
std::string cpu_quota_below(int cpus, const std::string& proc_self_cgroup,
                            const std::string& cgroup_root);

}  // namespace wallsync::node
