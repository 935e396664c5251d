#include "node/keep_cpus_awake.h"

#include <sched.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>

namespace wallsync::node {
namespace {

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();  // spares a hyper-thread sibling, and power
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}

void* spin(void* stop_flag) {
  const auto* stop = static_cast<const std::atomic<bool>*>(stop_flag);
  while (!stop->load(std::memory_order_relaxed)) {
    cpu_relax();
    // SCHED_IDLE is only a small weight, not a lower class: the scheduler may
    // pick a spinner over a runnable ordinary thread (one it preempted, not
    // woke) and leave it there until the next tick, milliseconds. Yielding
    // hands such a thread the CPU within one turn of this loop.
    sched_yield();
  }
  return nullptr;
}

// The CPUs this process may run on; more than CPU_SETSIZE are allowed for.
std::vector<int> allowed_cpus(std::string& error) {
  for (int n = CPU_SETSIZE; n <= (1 << 20); n *= 2) {
    cpu_set_t* set = CPU_ALLOC(n);
    if (!set) break;
    const std::size_t size = CPU_ALLOC_SIZE(n);
    CPU_ZERO_S(size, set);
    const int rc = sched_getaffinity(0, size, set);
    const int err = errno;
    std::vector<int> cpus;
    for (int c = 0; rc == 0 && c < n; ++c) {
      if (CPU_ISSET_S(c, size, set)) cpus.push_back(c);
    }
    CPU_FREE(set);
    if (rc == 0) return cpus;
    if (err != EINVAL) {
      error = std::string("sched_getaffinity: ") + std::strerror(err);
      return {};
    }
  }
  error = "sched_getaffinity: no mask size fits";
  return {};
}

// Creates a thread already pinned to `cpu` and moves it to SCHED_IDLE (which
// glibc's thread attributes cannot name) before it has spun more than a few
// turns; 0 or the error number.
int start_spinner(int cpu, std::atomic<bool>* stop, pthread_t& thread) {
  pthread_attr_t attr;
  if (pthread_attr_init(&attr) != 0) return ENOMEM;
  cpu_set_t* one = CPU_ALLOC(cpu + 1);
  int rc = one ? 0 : ENOMEM;
  if (rc == 0) {
    const std::size_t size = CPU_ALLOC_SIZE(cpu + 1);
    CPU_ZERO_S(size, one);
    CPU_SET_S(cpu, size, one);
    rc = pthread_attr_setaffinity_np(&attr, size, one);
    if (rc == 0) rc = pthread_create(&thread, &attr, spin, stop);
    CPU_FREE(one);
  }
  pthread_attr_destroy(&attr);
  return rc;
}

std::string read_first_line(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  return in ? line : std::string();
}

// "/a/b" -> {"/a/b", "/a", ""}: a limit on any ancestor applies too.
std::vector<std::string> self_and_ancestors(std::string path) {
  std::vector<std::string> out;
  while (!path.empty() && path.back() == '/') path.pop_back();
  for (;;) {
    out.push_back(path);
    const std::size_t slash = path.rfind('/');
    if (path.empty() || slash == std::string::npos) break;
    path.resize(slash);
  }
  return out;
}

// A whole decimal or floating number, or false (cgroup files are
// kernel-written, but a bind-mounted fake must not throw).
bool parse_number(const std::string& text, double& out) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtod(text.c_str(), &end);
  return errno == 0 && end && *end == '\0';
}

bool has_token(const std::string& list, const std::string& token) {
  std::istringstream in(list);
  std::string t;
  while (std::getline(in, t, ',')) {
    if (t == token) return true;
  }
  return false;
}

struct CpuLimit {
  double cpus;         // quota / period
  std::string source;  // "FILE: CONTENT"
};

// cgroup v2: cpu.max is "max PERIOD" (no limit) or "QUOTA PERIOD".
std::optional<CpuLimit> v2_limit(const std::string& dir) {
  const std::string file = dir + "/cpu.max";
  const std::string text = read_first_line(file);
  std::istringstream in(text);
  std::string quota, period;
  double q = 0, p = 0;
  if (!(in >> quota >> period) || !parse_number(quota, q) || !parse_number(period, p) || p <= 0)
    return std::nullopt;
  return CpuLimit{q / p, file + ": " + text};
}

// cgroup v1: cpu.cfs_quota_us -1 is no limit.
std::optional<CpuLimit> v1_limit(const std::string& dir) {
  const std::string file = dir + "/cpu.cfs_quota_us";
  const std::string quota = read_first_line(file);
  double q = 0, p = 0;
  if (!parse_number(quota, q) || q < 0 ||
      !parse_number(read_first_line(dir + "/cpu.cfs_period_us"), p) || p <= 0)
    return std::nullopt;
  return CpuLimit{q / p, file + ": " + quota};
}

}  // namespace

std::string cpu_quota_below(int cpus, const std::string& proc_self_cgroup,
                            const std::string& cgroup_root) {
  std::istringstream lines(proc_self_cgroup);
  std::string line;
  while (std::getline(lines, line)) {
    const std::size_t a = line.find(':');
    const std::size_t b = a == std::string::npos ? a : line.find(':', a + 1);
    if (b == std::string::npos) continue;
    const std::string controllers = line.substr(a + 1, b - a - 1);
    const bool v2 = controllers.empty();
    if (!v2 && !has_token(controllers, "cpu")) continue;
    const std::vector<std::string> roots =
        v2 ? std::vector<std::string>{cgroup_root, cgroup_root + "/unified"}
           : std::vector<std::string>{cgroup_root + "/" + controllers, cgroup_root + "/cpu"};
    for (const auto& root : roots) {
      for (const auto& dir : self_and_ancestors(line.substr(b + 1))) {
        const auto limit = v2 ? v2_limit(root + dir) : v1_limit(root + dir);
        if (limit && limit->cpus < cpus) return limit->source;
      }
    }
  }
  return {};
}

KeepCpusAwake::KeepCpusAwake() {
  std::string error;
  const std::vector<int> cpus = allowed_cpus(error);
  cpus_ = static_cast<int>(cpus.size());
  if (cpus.empty()) {
    shortfall_ = error.empty() ? "no CPU in the affinity mask" : error;
    return;
  }
  std::ifstream cgroup("/proc/self/cgroup");
  std::stringstream text;
  text << cgroup.rdbuf();
  if (const std::string limit = cpu_quota_below(cpus_, text.str(), "/sys/fs/cgroup");
      !limit.empty()) {
    shortfall_ = "a CPU quota below " + std::to_string(cpus_) + " CPUs (" + limit +
                 ") would throttle the node";
    return;
  }
  const sched_param none{};
  threads_.reserve(cpus.size());  // no allocation between a create and its record
  for (const int cpu : cpus) {
    pthread_t t{};
    if (const int rc = start_spinner(cpu, &stop_, t); rc != 0) {
      if (shortfall_.empty()) {
        shortfall_ = "CPU " + std::to_string(cpu) + ": " + std::strerror(rc);
      }
      continue;
    }
    threads_.push_back(t);
    // A spinner at normal priority would take time from the wall: all or none.
    if (const int rc = pthread_setschedparam(t, SCHED_IDLE, &none); rc != 0) {
      shortfall_ = std::string("SCHED_IDLE refused: ") + std::strerror(rc);
      stop();
      for (const pthread_t s : threads_) pthread_join(s, nullptr);
      threads_.clear();
      return;
    }
  }
}

KeepCpusAwake::~KeepCpusAwake() {
  stop();
  for (const pthread_t t : threads_) pthread_join(t, nullptr);
}

void KeepCpusAwake::stop() {
  if (stop_.exchange(true)) return;
  const sched_param none{};
  // Refused without CAP_SYS_NICE (RLIMIT_NICE): then they exit at idle weight.
  for (const pthread_t t : threads_) pthread_setschedparam(t, SCHED_OTHER, &none);
}

}  // namespace wallsync::node
