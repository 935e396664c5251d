#include "node/keep_awake.h"

#include <dirent.h>
#include <sched.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace wallsync::node {
namespace {

std::vector<pid_t> threads_of_this_process() {
  std::vector<pid_t> tids;
  DIR* dir = opendir("/proc/self/task");
  if (!dir) return tids;
  while (const dirent* e = readdir(dir)) {
    if (e->d_name[0] != '.') tids.push_back(static_cast<pid_t>(std::atoi(e->d_name)));
  }
  closedir(dir);
  return tids;
}

int allowed_cpus() {
  cpu_set_t mask;
  CPU_ZERO(&mask);
  return sched_getaffinity(0, sizeof mask, &mask) == 0 ? CPU_COUNT(&mask) : 0;
}

// Per-CPU idle time (idle + iowait columns of /proc/stat), in clock ticks.
std::map<int, long long> idle_ticks() {
  std::map<int, long long> idle;
  std::ifstream stat("/proc/stat");
  std::string line;
  while (std::getline(stat, line)) {
    if (line.rfind("cpu", 0) != 0 || line.size() < 4 || line[3] == ' ') continue;
    std::istringstream in(line.substr(3));
    int cpu = 0;
    long long user, nice, system, idl, iowait;
    if (in >> cpu >> user >> nice >> system >> idl >> iowait) idle[cpu] = idl + iowait;
  }
  return idle;
}

TEST(KeepCpusAwake, RunsOnePinnedIdleClassSpinnerPerAllowedCpu) {
  const int cpus = allowed_cpus();
  ASSERT_GT(cpus, 0);
  const KeepCpusAwake awake;
  EXPECT_EQ(awake.cpus(), cpus);
  EXPECT_EQ(awake.spinning(), cpus);
  std::set<int> pinned_to;
  int idle_class = 0;
  for (const pid_t tid : threads_of_this_process()) {
    if (sched_getscheduler(tid) != SCHED_IDLE) continue;
    ++idle_class;
    cpu_set_t mask;
    CPU_ZERO(&mask);
    ASSERT_EQ(sched_getaffinity(tid, sizeof mask, &mask), 0);
    ASSERT_EQ(CPU_COUNT(&mask), 1) << "spinner " << tid << " is not pinned";
    for (int c = 0; c < CPU_SETSIZE; ++c) {
      if (CPU_ISSET(c, &mask)) pinned_to.insert(c);
    }
  }
  EXPECT_EQ(idle_class, cpus);
  EXPECT_EQ(static_cast<int>(pinned_to.size()), cpus) << "two spinners share a CPU";
}

TEST(KeepCpusAwake, StopsEverySpinnerWhenDestroyed) {
  const auto before = threads_of_this_process().size();
  for (int i = 0; i < 5; ++i) {
    const KeepCpusAwake awake;
    EXPECT_EQ(threads_of_this_process().size(), before + static_cast<std::size_t>(awake.cpus()));
  }
  EXPECT_EQ(threads_of_this_process().size(), before);
  for (const pid_t tid : threads_of_this_process()) EXPECT_NE(sched_getscheduler(tid), SCHED_IDLE);
}

// What the option is for: a CPU that never enters idle wakes a thread at once.
TEST(KeepCpusAwake, NoAllowedCpuSitsIdleWhileItRuns) {
  const KeepCpusAwake awake;
  ASSERT_EQ(awake.spinning(), awake.cpus());
  const long long hz = sysconf(_SC_CLK_TCK);
  const auto start = idle_ticks();
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  const auto end = idle_ticks();
  cpu_set_t mask;
  CPU_ZERO(&mask);
  ASSERT_EQ(sched_getaffinity(0, sizeof mask, &mask), 0);
  for (const auto& [cpu, ticks] : end) {
    if (!CPU_ISSET(cpu, &mask) || !start.count(cpu)) continue;
    // 600 ms is 60 ticks at 100 Hz: allow a tenth for tick rounding.
    EXPECT_LE(ticks - start.at(cpu), hz * 6 / 100) << "cpu " << cpu << " went idle";
  }
}

}  // namespace
}  // namespace wallsync::node
