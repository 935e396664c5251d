// Helpers for multi-process tests: a temporary folder, a generated cluster
// config, child processes with logs, report files read back.
//
// Every child gets PR_SET_PDEATHSIG(SIGKILL), and ~ChildProcess kills and
// reaps it, so a failing test leaves no process behind. The test binary makes
// itself a child subreaper (install_subreaper), so node processes orphaned by a
// killed launcher come back to it and can be reaped and counted.
// Thread safety: one test thread.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace wallsync::integration {

// Paths of the executables under test (compile definitions).
std::string wallsync_exe();
std::string node_exe();

class TempDir {
 public:
  explicit TempDir(const std::string& prefix);
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string str(const std::string& child = "") const;

 private:
  std::filesystem::path path_;
};

// A loopback port that was free a moment ago (bind to 0, read it, close), so that
// no two tests, or two suites on one machine, share a port.
std::uint16_t free_port();

struct NodeSpec {
  std::string name;
  double render_ms = 2.0;
  double render_jitter_ms = 0.2;
  double clock_offset_ms = 0.0;
  double clock_drift_ppm = 0.0;
  double display_drift_ppm = 0.0;
  double display_phase_ms = 0.0;
};

struct ClusterSpec {
  std::string name = "itest";
  std::uint16_t port = free_port();
  std::string token;
  double refresh_hz = 60.0;
  bool swaplock = true;
  bool genlock = true;
  // Long enough that a node descheduled for a while on a loaded 2-core CI
  // machine (stalls of ~100 ms were seen at load 10) is not dropped; tests of
  // the late policy set their own.
  int barrier_timeout_ms = 1000;
  std::string late_policy = "drop";
  int handshake_timeout_ms = 2000;
  bool keep_cpus_awake = false;
  std::vector<NodeSpec> nodes;  // node i drives tile r0c{i} of a 1 x N grid
};

// `count` nodes n0.. with small, different clock and display parameters.
std::vector<NodeSpec> default_nodes(int count);
std::string config_toml(const ClusterSpec& spec);
// Writes the config into dir/cluster.toml and returns its path.
std::string write_config(const TempDir& dir, const ClusterSpec& spec);

class ChildProcess {
 public:
  // Starts argv[0] with stdout and stderr to `log_path`.
  ChildProcess(const std::vector<std::string>& argv, const std::string& log_path);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  const std::string& log_path() const { return log_path_; }
  void signal(int sig) const;
  // The wait status once it exited within `timeout`, else empty.
  std::optional<int> wait_for(std::chrono::milliseconds timeout);
  bool exited() const { return status_.has_value(); }
  std::optional<int> exit_code() const;  // WEXITSTATUS when it exited normally
  std::string log() const;

 private:
  pid_t pid_ = -1;
  std::string log_path_;
  std::optional<int> status_;
};

void install_subreaper();
// For a process that is not a ChildProcess (e.g. a node orphaned by a killed
// launcher and handed to this subreaper): reaps it if it has exited. True
// when it is gone (reaped, or not alive and not ours).
bool gone_or_reaped(pid_t pid);
// Reaps every exited child of this process that is in process group `pgid`.
void reap_group(pid_t pgid);
// True while some process is in process group `pgid`.
bool group_alive(pid_t pgid);
bool process_alive(pid_t pid);

std::string read_file(const std::string& path);
std::optional<pid_t> read_pid_file(const std::string& path);

// A CSV file as rows of header -> cell. Fails the calling test (ADD_FAILURE)
// on a row whose cell count differs from the header's.
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::map<std::string, std::string>> rows;
};
CsvTable read_csv(const std::string& path);

// Polls `pred` every 20 ms until it holds or `timeout` passes.
template <typename Pred>
bool wait_until(Pred pred, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (pred()) return true;
    struct timespec ts{0, 20'000'000};
    nanosleep(&ts, nullptr);
  }
  return pred();
}

// Highest frame number in frames.csv so far (0 when none).
std::int64_t max_frame_in(const std::string& frames_csv);

}  // namespace wallsync::integration
