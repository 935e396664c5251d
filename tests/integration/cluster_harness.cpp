#include "cluster_harness.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

namespace wallsync::integration {

std::string wallsync_exe() { return WALLSYNC_EXE; }
std::string node_exe() { return WALLSYNC_NODE_EXE; }

TempDir::TempDir(const std::string& prefix) {
  std::string tmpl = (std::filesystem::temp_directory_path() / (prefix + "-XXXXXX")).string();
  if (!mkdtemp(tmpl.data())) {
    ADD_FAILURE() << "mkdtemp: " << std::strerror(errno);
  }
  path_ = tmpl;
}

TempDir::~TempDir() {
  // Keep the folder of a failed test for a look at its logs.
  if (::testing::Test::HasFailure()) {
    std::fprintf(stderr, "kept %s\n", path_.c_str());
    return;
  }
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string TempDir::str(const std::string& child) const {
  return child.empty() ? path_.string() : (path_ / child).string();
}

std::vector<NodeSpec> default_nodes(int count) {
  std::vector<NodeSpec> nodes;
  for (int i = 0; i < count; ++i) {
    NodeSpec n;
    n.name = "n" + std::to_string(i);
    n.render_ms = 2.0 + 0.5 * i;
    n.render_jitter_ms = 0.3;
    n.clock_offset_ms = (i % 2 ? -1.0 : 1.0) * (2.0 + 3.0 * i);
    n.clock_drift_ppm = (i % 2 ? -1.0 : 1.0) * (10.0 + 7.0 * i);
    n.display_drift_ppm = (i % 2 ? 1.0 : -1.0) * (15.0 + 5.0 * i);
    n.display_phase_ms = 1.5 + 3.1 * i;
    nodes.push_back(n);
  }
  return nodes;
}

std::string config_toml(const ClusterSpec& s) {
  std::ostringstream o;
  o << "[cluster]\nname = \"" << s.name << "\"\nmaster_host = \"127.0.0.1\"\nmaster_port = "
    << s.port << "\nhandshake_timeout_ms = " << s.handshake_timeout_ms << "\n";
  if (!s.token.empty()) o << "token = \"" << s.token << "\"\n";
  o << "\n[display]\nrefresh_hz = " << s.refresh_hz << "\nresolution = [64, 36]\n";
  o << "\n[wall]\nrows = 1\ncolumns = " << s.nodes.size()
    << "\ntile_size_m = [1.0, 0.5625]\ncenter_m = [0.0, 1.5, 0.0]\n";
  o << "\n[sync]\nswaplock = " << (s.swaplock ? "true" : "false")
    << "\ngenlock = " << (s.genlock ? "true" : "false")
    << "\nbarrier_timeout_ms = " << s.barrier_timeout_ms << "\nlate_policy = \"" << s.late_policy
    << "\"\nkeep_cpus_awake = " << (s.keep_cpus_awake ? "true" : "false") << "\n";
  for (std::size_t i = 0; i < s.nodes.size(); ++i) {
    const NodeSpec& n = s.nodes[i];
    o << "\n[[node]]\nname = \"" << n.name << "\"\nhost = \"127.0.0.1\"\ntiles = [\"r0c" << i
      << "\"]\nclock_offset_ms = " << n.clock_offset_ms << "\nclock_drift_ppm = "
      << n.clock_drift_ppm << "\ndisplay_drift_ppm = " << n.display_drift_ppm
      << "\ndisplay_phase_ms = " << n.display_phase_ms << "\nrender_ms = " << n.render_ms
      << "\nrender_jitter_ms = " << n.render_jitter_ms << "\n";
  }
  return o.str();
}

std::string write_config(const TempDir& dir, const ClusterSpec& spec) {
  const std::string path = dir.str("cluster.toml");
  std::ofstream(path) << config_toml(spec);
  return path;
}

ChildProcess::ChildProcess(const std::vector<std::string>& argv, const std::string& log_path)
    : log_path_(log_path) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const int fd = open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  const pid_t parent = getpid();
  pid_ = fork();
  if (pid_ == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    if (fd >= 0) {
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
    }
    execv(args[0], args.data());
    _exit(127);
  }
  if (fd >= 0) close(fd);
  if (pid_ < 0) ADD_FAILURE() << "fork: " << std::strerror(errno);
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && !status_) {
    kill(pid_, SIGKILL);
    int st = 0;
    waitpid(pid_, &st, 0);
  }
}

void ChildProcess::signal(int sig) const {
  if (pid_ > 0 && !status_) kill(pid_, sig);
}

std::optional<int> ChildProcess::wait_for(std::chrono::milliseconds timeout) {
  if (status_) return status_;
  wait_until(
      [&] {
        int st = 0;
        if (waitpid(pid_, &st, WNOHANG) == pid_) status_ = st;
        return status_.has_value();
      },
      timeout);
  return status_;
}

std::optional<int> ChildProcess::exit_code() const {
  if (!status_ || !WIFEXITED(*status_)) return std::nullopt;
  return WEXITSTATUS(*status_);
}

std::string ChildProcess::log() const { return read_file(log_path_); }

std::uint16_t free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  std::uint16_t port = 0;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  close(fd);
  if (port == 0) ADD_FAILURE() << "no free port";
  return port;
}

void install_subreaper() { prctl(PR_SET_CHILD_SUBREAPER, 1); }

bool gone_or_reaped(pid_t pid) {
  int st = 0;
  const pid_t r = waitpid(pid, &st, WNOHANG);
  if (r == pid) return true;
  if (r < 0 && errno == ECHILD) return !process_alive(pid);
  return false;
}

void reap_group(pid_t pgid) {
  int st = 0;
  while (waitpid(-pgid, &st, WNOHANG) > 0) {
  }
}

bool group_alive(pid_t pgid) { return pgid > 0 && (kill(-pgid, 0) == 0 || errno == EPERM); }
bool process_alive(pid_t pid) { return pid > 0 && (kill(pid, 0) == 0 || errno == EPERM); }

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::optional<pid_t> read_pid_file(const std::string& path) {
  std::ifstream in(path);
  long pid = 0;
  if (!(in >> pid) || pid <= 0) return std::nullopt;
  return static_cast<pid_t>(pid);
}

namespace {
std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') {
      quoted = !quoted;
    } else if (c == ',' && !quoted) {
      cells.push_back(cell);
      cell.clear();
    } else {
      cell += c;
    }
  }
  cells.push_back(cell);
  return cells;
}
}  // namespace

CsvTable read_csv(const std::string& path) {
  CsvTable t;
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return t;
  t.header = split_csv_line(line);
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    const auto cells = split_csv_line(line);
    if (cells.size() != t.header.size()) {
      ADD_FAILURE() << path << ":" << line_no << ": " << cells.size() << " cells, header has "
                    << t.header.size();
      continue;
    }
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < cells.size(); ++i) row[t.header[i]] = cells[i];
    t.rows.push_back(std::move(row));
  }
  return t;
}

std::int64_t max_frame_in(const std::string& frames_csv) {
  std::ifstream in(frames_csv);
  std::string line;
  std::int64_t best = 0;
  std::getline(in, line);
  while (std::getline(in, line)) {
    const auto cells = split_csv_line(line);
    if (cells.size() < 2) continue;
    best = std::max<std::int64_t>(best, std::strtoll(cells[1].c_str(), nullptr, 10));
  }
  return best;
}

}  // namespace wallsync::integration
