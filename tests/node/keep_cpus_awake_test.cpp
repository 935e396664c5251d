#include "node/keep_cpus_awake.h"

#include <dirent.h>
#include <sched.h>
#include <stdlib.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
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

using namespace std::chrono_literals;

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

// A thread that has been joined can stay listed in /proc for a moment.
bool thread_count_becomes(std::size_t n) {
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (threads_of_this_process().size() != n) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(5ms);
  }
  return true;
}

// What the spinners check before they start, read the same way.
bool under_a_quota(int cpus) {
  std::ifstream in("/proc/self/cgroup");
  std::stringstream text;
  text << in.rdbuf();
  return !cpu_quota_below(cpus, text.str(), "/sys/fs/cgroup").empty();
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
  const KeepCpusAwake awake;
  ASSERT_GT(awake.cpus(), 0) << awake.shortfall();
  if (under_a_quota(awake.cpus())) GTEST_SKIP() << "a CPU quota: no spinner starts here";
  ASSERT_EQ(awake.spinning(), awake.cpus()) << awake.shortfall();
  EXPECT_EQ(awake.shortfall(), "");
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
  EXPECT_EQ(idle_class, awake.cpus());
  EXPECT_EQ(static_cast<int>(pinned_to.size()), awake.cpus()) << "two spinners share a CPU";
}

TEST(KeepCpusAwake, StopEndsTheSpinnersWithoutWaitingAndDestroyingJoinsThem) {
  const std::size_t before = threads_of_this_process().size();
  for (int i = 0; i < 5; ++i) {
    KeepCpusAwake awake;
    if (under_a_quota(awake.cpus())) GTEST_SKIP() << "a CPU quota: no spinner starts here";
    ASSERT_EQ(awake.spinning(), awake.cpus()) << awake.shortfall();
    EXPECT_EQ(threads_of_this_process().size(), before + static_cast<std::size_t>(awake.cpus()));
    awake.stop();
    EXPECT_TRUE(thread_count_becomes(before)) << "a spinner outlived stop()";
  }
  { const KeepCpusAwake destroyed_running; }
  EXPECT_TRUE(thread_count_becomes(before));
}

// What the option is for: a CPU that never enters idle wakes a thread at once.
TEST(KeepCpusAwake, NoAllowedCpuSitsIdleWhileItRuns) {
  const KeepCpusAwake awake;
  if (under_a_quota(awake.cpus())) GTEST_SKIP() << "a CPU quota: no spinner starts here";
  ASSERT_EQ(awake.spinning(), awake.cpus()) << awake.shortfall();
  const long long hz = sysconf(_SC_CLK_TCK);
  const auto start = idle_ticks();
  std::this_thread::sleep_for(600ms);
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

// Run by hand inside a cgroup with a quota of less than one CPU per CPU.
TEST(KeepCpusAwake, UnderACpuQuotaBelowTheCpuCountNoneStartsAndItSaysWhy) {
  const KeepCpusAwake awake;
  if (!under_a_quota(awake.cpus())) GTEST_SKIP() << "no CPU quota here";
  EXPECT_EQ(awake.spinning(), 0);
  EXPECT_EQ(
      awake.shortfall().rfind("a CPU quota below " + std::to_string(awake.cpus()) + " CPUs (", 0),
      0u)
      << awake.shortfall();
}

class CpuQuota : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string t = (std::filesystem::temp_directory_path() / "wallsync-cgroup-XXXXXX").string();
    ASSERT_NE(mkdtemp(t.data()), nullptr);
    root_ = t;
  }
  void TearDown() override { std::filesystem::remove_all(root_); }
  void write(const std::string& rel, const std::string& text) {
    const auto path = root_ / rel;
    std::filesystem::create_directories(path.parent_path());
    std::ofstream(path) << text << "\n";
  }
  std::string below(int cpus, const std::string& cgroup) {
    return cpu_quota_below(cpus, cgroup, root_.string());
  }
  std::filesystem::path root_;
};

TEST_F(CpuQuota, V2LimitOnTheGroupOrAnAncestorBelowTheCpuCountIsFound) {
  write("a/b/cpu.max", "max 100000");
  write("a/cpu.max", "150000 100000");  // 1.5 CPUs
  EXPECT_EQ(below(2, "0::/a/b\n"), (root_ / "a/cpu.max").string() + ": 150000 100000");
  EXPECT_EQ(below(1, "0::/a/b\n"), "");  // 1.5 CPUs cover one spinner
}

TEST_F(CpuQuota, V2WithoutALimitIsNone) {
  write("cpu.max", "max 100000");
  write("a/cpu.max", "max 100000");
  EXPECT_EQ(below(64, "0::/a\n"), "");
  EXPECT_EQ(below(64, "0::/\n"), "");
}

TEST_F(CpuQuota, V1QuotaOfTheCpuControllerIsFoundAndMinusOneIsNone) {
  write("cpu,cpuacct/x/cpu.cfs_quota_us", "100000");
  write("cpu,cpuacct/x/cpu.cfs_period_us", "100000");
  const std::string cgroup = "4:memory:/x\n3:cpu,cpuacct:/x\n0::/\n";
  EXPECT_EQ(below(2, cgroup), (root_ / "cpu,cpuacct/x/cpu.cfs_quota_us").string() + ": 100000");
  write("cpu,cpuacct/x/cpu.cfs_quota_us", "-1");
  EXPECT_EQ(below(2, cgroup), "");
  // The memory controller's folder is never read for a CPU limit.
  write("memory/x/cpu.cfs_quota_us", "1000");
  write("memory/x/cpu.cfs_period_us", "100000");
  EXPECT_EQ(below(2, cgroup), "");
}

TEST_F(CpuQuota, UnreadableOrGarbledFilesCountAsNoLimit) {
  write("a/cpu.max", "lots 100000");
  write("cpu/b/cpu.cfs_quota_us", "12x");
  write("cpu/b/cpu.cfs_period_us", "100000");
  EXPECT_EQ(below(2, "0::/a\n1:cpu:/b\n"), "");
  EXPECT_EQ(below(2, "nonsense\n::\n"), "");
  EXPECT_EQ(below(2, "0::/missing/folder\n"), "");
}

}  // namespace
}  // namespace wallsync::node
