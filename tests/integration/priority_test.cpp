// Scheduling of a running wall: the master's loop and each node's network
// thread yield to normal priority after a release only until they next wait,
// so whenever one of them is found asleep it sleeps real-time (SCHED_FIFO) and
// the next Ready or Swap is taken at once.
#include <gtest/gtest.h>
#include <sched.h>
#include <time.h>

#include <fstream>
#include <iterator>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cluster_harness.h"

namespace wallsync::integration {
namespace {

using namespace std::chrono_literals;

struct ThreadState {
  char state = '?';
  int policy = -1;
};

// proc(5): after the command name in parentheses, field 3 is the state and
// field 41 the scheduling policy.
std::optional<ThreadState> thread_state(pid_t pid) {
  const std::string path = "/proc/" + std::to_string(pid) + "/task/" + std::to_string(pid) + "/stat";
  std::ifstream in(path);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto close = text.rfind(')');
  if (close == std::string::npos || close + 2 > text.size()) return std::nullopt;
  std::istringstream rest(text.substr(close + 2));
  std::vector<std::string> fields;
  for (std::string f; rest >> f;) fields.push_back(f);
  constexpr std::size_t kPolicy = 41 - 3;
  if (fields.size() <= kPolicy) return std::nullopt;
  return ThreadState{fields[0][0], std::stoi(fields[kPolicy])};
}

bool realtime_allowed() {
  sched_param p{};
  p.sched_priority = 1;
  if (sched_setscheduler(0, SCHED_FIFO, &p) != 0) return false;
  sched_param normal{};
  sched_setscheduler(0, SCHED_OTHER, &normal);
  return true;
}

TEST(PriorityTest, MasterLoopAndNodeNetworkThreadsSleepRealTimeBetweenReleases) {
  if (!realtime_allowed()) GTEST_SKIP() << "this system refuses SCHED_FIFO";
  TempDir dir("wallsync-priority");
  ClusterSpec spec;
  spec.nodes = default_nodes(2);
  const std::string out = dir.str("out");
  ChildProcess launch({wallsync_exe(), "launch", write_config(dir, spec), "--out", out, "--frames",
                       "600", "--no-progress"},
                      dir.str("launch.log"));
  ASSERT_TRUE(wait_until([&] { return max_frame_in(out + "/frames.csv") >= 30; }, 60s))
      << launch.log();

  // The launcher runs the master's loop on its main thread; a node's main
  // thread is its network thread.
  std::map<std::string, pid_t> who = {{"master", launch.pid()}};
  for (const auto& n : spec.nodes) {
    const auto pid = read_pid_file(out + "/logs/" + n.name + ".pid");
    ASSERT_TRUE(pid) << n.name;
    who[n.name] = *pid;
  }
  std::map<std::string, int> asleep, asleep_fifo;
  for (int i = 0; i < 1500; ++i) {
    for (const auto& [name, pid] : who) {
      const auto s = thread_state(pid);
      if (!s || s->state != 'S') continue;
      ++asleep[name];
      asleep_fifo[name] += s->policy == SCHED_FIFO;
    }
    const timespec gap{0, 500'000};
    nanosleep(&gap, nullptr);
  }
  ASSERT_TRUE(launch.wait_for(60s)) << launch.log();
  ASSERT_EQ(launch.exit_code(), 0) << launch.log();

  for (const auto& [name, pid] : who) {
    // Each sleeps most of every 16.7 ms frame; a loop left at normal
    // priority after a release would be found so nearly every time.
    EXPECT_GE(asleep[name], 300) << name;
    EXPECT_GE(asleep_fifo[name] * 10, asleep[name] * 9)
        << name << ": " << asleep_fifo[name] << " of " << asleep[name]
        << " samples asleep at SCHED_FIFO";
  }
}

}  // namespace
}  // namespace wallsync::integration
