// Prints the machine's stalls while it runs (tests/integration/stall_probe.h):
// one line "stall FROM_NS TO_NS CPU" per wake-up of a pinned SCHED_FIFO 30
// thread more than 1 ms late, after SIGTERM/SIGINT or `seconds`; then
// "probe realtime=0|1". barrier_bench runs it beside each wall to tell the
// missed retraces the machine caused from those the sync caused.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "tests/integration/stall_probe.h"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  const double seconds = argc > 1 ? std::atof(argv[1]) : 3600.0;
  wallsync::integration::StallProbe probe;
  for (double t = 0; t < seconds && !g_stop; t += 0.01) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  probe.stop();
  for (const auto& s : probe.stalls()) {
    std::printf("stall %lld %lld %d\n", static_cast<long long>(s.from_ns),
                static_cast<long long>(s.to_ns), s.cpu);
  }
  std::printf("probe realtime=%d\n", probe.realtime() ? 1 : 0);
  return 0;
}
