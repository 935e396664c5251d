#include "master/launcher.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string_view>
#include <thread>

#include "config/config_loader.h"

namespace wallsync::master {

namespace {

Error io_error(const std::string& what) {
  return make_error(ErrorCode::kIo, what + ": " + std::strerror(errno));
}

// Runs in a freshly forked child: join the run's group, die with the launcher,
// and start from a clean signal state (exec keeps the mask and ignored signals).
void child_common_setup(pid_t pgid, pid_t launcher) {
  setpgid(0, pgid);
  prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (getppid() != launcher) _exit(127);  // the launcher died before prctl took effect
  sigset_t none;
  sigemptyset(&none);
  sigprocmask(SIG_SETMASK, &none, nullptr);
  for (int sig : {SIGINT, SIGTERM, SIGPIPE, SIGHUP, SIGCHLD}) signal(sig, SIG_DFL);
}

// The group's anchor and guard: it lives until the group is killed, and when
// the launcher dies, however it dies, it kills the whole group. A node has its
// own PDEATHSIG, but a compound template's shell children (its ssh) do not.
[[noreturn]] void guard_group(pid_t launcher) {
  sigset_t death;
  sigemptyset(&death);
  sigaddset(&death, SIGUSR1);
  sigprocmask(SIG_BLOCK, &death, nullptr);
  prctl(PR_SET_PDEATHSIG, SIGUSR1);
  if (getppid() == launcher) {
    int sig = 0;
    while (sigwait(&death, &sig) != 0) {
    }
  }
  kill(0, SIGKILL);  // the group, this process included
  _exit(0);
}

}  // namespace

bool is_local_host(const std::string& host) {
  return host.empty() || config::is_loopback(host);
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  out += '\'';
  return out;
}

std::string expand_launch_command(const std::string& tmpl, const std::string& host,
                                  const std::string& command, const std::string& node) {
  std::string out;
  for (std::size_t i = 0; i < tmpl.size();) {
    if (tmpl[i] == '{') {
      const std::size_t close = tmpl.find('}', i);
      if (close != std::string::npos) {
        const std::string field = tmpl.substr(i + 1, close - i - 1);
        const std::string quoted = field == "quoted_command" ? shell_quote(command) : "";
        const std::string* value = field == "host"             ? &host
                                   : field == "command"        ? &command
                                   : field == "quoted_command" ? &quoted
                                   : field == "node"           ? &node
                                                               : nullptr;
        if (value) {
          out += *value;
          i = close + 1;
          continue;
        }
      }
    }
    out += tmpl[i++];
  }
  return out;
}

namespace {

bool is_blank(char c) {
  return c == ' ' || c == '\t';
}

// Where the command word starts, after leading NAME=value words: `exec
// NAME=value cmd` would look for a program called "NAME=value", while
// `NAME=value exec cmd` exports it. npos for an unbalanced quote.
std::size_t command_word_start(const std::string& command) {
  const auto name_char = [](char c, bool first) {
    return c == '_' || (first ? std::isalpha(static_cast<unsigned char>(c))
                              : std::isalnum(static_cast<unsigned char>(c)));
  };
  const std::size_t n = command.size();
  std::size_t i = 0;
  for (;;) {
    while (i < n && is_blank(command[i])) ++i;
    std::size_t j = i;
    while (j < n && name_char(command[j], j == i)) ++j;
    if (j == i || j == n || command[j] != '=') return i;
    for (++j; j < n && !is_blank(command[j]); ++j) {  // the value ends at an unquoted blank
      if (command[j] == '\\') {
        ++j;
      } else if (command[j] == '\'') {
        j = command.find('\'', j + 1);
      } else if (command[j] == '"') {
        for (++j; j < n && command[j] != '"'; ++j) j += command[j] == '\\' ? 1 : 0;
      }
      if (j >= n) return std::string::npos;
    }
    i = j;
  }
}

bool starts_substitution(const std::string& s, std::size_t i) {
  return s[i] == '`' || (s[i] == '$' && i + 1 < s.size() && s[i + 1] == '(');
}

}  // namespace

bool is_simple_command(const std::string& command) {
  const std::size_t n = command.size();
  const std::size_t word = command_word_start(command);
  if (word == std::string::npos) return true;  // an unbalanced quote: sh reports it either way
  if (command.compare(word, 1, "!") == 0 && (word + 1 == n || is_blank(command[word + 1]))) {
    return false;
  }
  char last = ' ';  // the previous character, 'a' for one that was quoted
  for (std::size_t i = 0; i < n; ++i) {
    const char c = command[i];
    const char before = last;
    last = c;
    if (c == '\\') {
      ++i;  // an escaped character (or a line continuation) is literal
      last = 'a';
      continue;
    }
    if (c == '\'') {
      i = command.find('\'', i + 1);
      if (i == std::string::npos) return true;
      continue;
    }
    if (c == '"') {
      for (++i; i < n && command[i] != '"'; ++i) {
        if (command[i] == '\\') {
          ++i;
        } else if (starts_substitution(command, i)) {
          return false;
        }
      }
      if (i >= n) return true;
      continue;
    }
    if (c == '$' && i + 1 < n && command[i + 1] == '{') {
      int depth = 0;
      for (++i; i < n; ++i) {
        if (command[i] == '\\') {
          ++i;
        } else if (starts_substitution(command, i)) {
          return false;
        } else if (command[i] == '{') {
          ++depth;
        } else if (command[i] == '}' && --depth == 0) {
          break;
        }
      }
      if (i >= n) return true;
      continue;
    }
    if (c == '#' && (is_blank(before) || before == '\n')) {
      i = command.find('\n', i);  // a comment runs to the end of its line
      if (i == std::string::npos) return true;
    }
    if (command[i] == '\n') {
      if (command.find_first_not_of(" \t\n", i) == std::string::npos) return true;
      return false;
    }
    if ((c == '&' && (before == '>' || before == '<')) || (c == '|' && before == '>')) continue;
    if (starts_substitution(command, i)) return false;
    if (std::string_view(";&|(){}").find(c) != std::string_view::npos) return false;
  }
  return true;
}

std::string exec_form(const std::string& command) {
  if (!is_simple_command(command)) return command;
  const std::size_t i = command_word_start(command);
  if (i == std::string::npos) return command;  // an unbalanced quote: sh reports it
  // exec runs programs: a builtin or reserved word as the command word
  // (`eval ssh …`, `command ssh …`) would fail as "exec: eval: not found".
  const std::size_t end = command.find_first_of(" \t\n", i);
  const std::string first = command.substr(i, end == std::string::npos ? end : end - i);
  static const char* const kNotPrograms[] = {"exec",  "eval",  ".",     "source", "command",
                                             "builtin", "cd",  "export", "set",   "trap",
                                             "ulimit", "umask", ":",     "time",  "!"};
  for (const char* word : kNotPrograms) {
    if (first == word) return command;
  }
  return command.substr(0, i) + "exec " + command.substr(i);
}

bool runs_as_exec(const std::string& command) {
  if (exec_form(command) != command) return true;
  const std::size_t i = command_word_start(command);
  return is_simple_command(command) && i != std::string::npos &&
         command.compare(i, 5, "exec ") == 0;
}

Result<std::string> executable_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return make_error(ErrorCode::kIo, "cannot read /proc/self/exe: " + ec.message());
  return exe.parent_path().string();
}

Result<std::string> find_node_exe() {
  if (const char* env = std::getenv("WALLSYNC_NODE"); env && *env) return std::string(env);
  auto dir = executable_dir();
  if (!dir) return dir.error();
  for (const std::string& candidate : {*dir + "/wallsync-node", *dir + "/../node/wallsync-node"}) {
    if (access(candidate.c_str(), X_OK) == 0) {
      return std::filesystem::weakly_canonical(candidate).string();
    }
  }
  return make_error(ErrorCode::kIo, "cannot find the wallsync-node executable next to " + *dir +
                                        " (set WALLSYNC_NODE to its path)");
}

std::string ChildExit::describe() const {
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    return "killed by signal " + std::to_string(sig) + " (" + strsignal(sig) + ")";
  }
  return "ended (wait status " + std::to_string(status) + ")";
}

Launcher::Launcher(const config::Config& config, LaunchOptions options)
    : config_(&config), options_(std::move(options)), pids_(config.nodes.size()) {}

Launcher::~Launcher() { stop_all(std::chrono::milliseconds(500)); }

Status Launcher::ensure_group() {
  if (pgid_ != 0) return {};
  // Orphaned grandchildren (a remote command's ssh) are re-parented to us, so
  // stop_all can reap the whole group.
  prctl(PR_SET_CHILD_SUBREAPER, 1);
  std::error_code ec;
  std::filesystem::create_directories(options_.log_dir, ec);
  if (ec) return make_error(ErrorCode::kIo, "cannot create " + options_.log_dir + ": " + ec.message());
  const pid_t launcher = getpid();
  const pid_t pid = fork();
  if (pid < 0) return io_error("fork");
  if (pid == 0) {
    child_common_setup(0, launcher);
    close_range(3, ~0U, 0);
    guard_group(launcher);
  }
  setpgid(pid, pid);  // also here, so the group exists before the first node forks
  pgid_ = pid;
  return {};
}

Status Launcher::check_logs() const {
  // Nothing is made here: a launch that then cannot listen leaves the folder as it was.
  std::error_code ec;
  const auto dir = std::filesystem::status(options_.log_dir, ec).type();
  if (dir == std::filesystem::file_type::not_found) return {};
  if (dir != std::filesystem::file_type::directory)
    return make_error(ErrorCode::kIo, "cannot create " + options_.log_dir + ": not a folder");
  for (const config::NodeConfig& n : config_->nodes) {
    const std::string log_path = options_.log_dir + "/" + n.name + ".log";
    const int fd = open(log_path.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
    if (fd < 0 && errno == ENOENT) continue;
    if (fd < 0) return io_error("cannot open " + log_path);
    close(fd);
  }
  return {};
}

std::vector<std::string> Launcher::local_argv(config::NodeId node) const {
  std::vector<std::string> args = {options_.node_exe, options_.config_path, "--node",
                                   config_->node(node).name};
  args.insert(args.end(), options_.extra_node_args.begin(), options_.extra_node_args.end());
  return args;
}

std::vector<std::string> Launcher::node_argv(config::NodeId node) const {
  if (is_local_host(config_->node(node).host)) return local_argv(node);
  return {"/bin/sh", "-c", exec_form(remote_command(node))};
}

std::string Launcher::remote_command(config::NodeId node) const {
  const config::NodeConfig& nc = config_->node(node);
  std::string command;
  for (const auto& a : local_argv(node)) {
    if (!command.empty()) command += ' ';
    command += shell_quote(a);
  }
  return expand_launch_command(config_->cluster.launch_command, nc.host, command, nc.name);
}

void Launcher::note_shell_template(config::NodeId node) {
  if (shell_template_noted_ || is_local_host(config_->node(node).host)) return;
  if (runs_as_exec(remote_command(node))) return;
  shell_template_noted_ = true;
  if (options_.notice_out == nullptr) return;
  std::fprintf(options_.notice_out,
               "launch: cluster.launch_command is not one simple command (or its command word is "
               "a shell builtin), so it runs under /bin/sh -c without exec: a node's .pid file "
               "names that shell, not the template's program\n");
  std::fflush(options_.notice_out);
}

Status Launcher::start_all() {
  for (std::uint32_t i = 0; i < config_->nodes.size(); ++i) {
    if (Status s = start_node(config::NodeId{i}); !s) return s;
  }
  return {};
}

Status Launcher::start_node(config::NodeId node) {
  if (running(node)) {
    return make_error(ErrorCode::kInvalidInput,
                      "node '" + config_->node(node).name + "' is already running");
  }
  if (Status s = ensure_group(); !s) return s;
  note_shell_template(node);
  const std::string& name = config_->node(node).name;
  const std::string log_path = options_.log_dir + "/" + name + ".log";
  // A reused --out folder starts this run's log afresh; a restart in the run appends.
  if (log_opened_.size() <= node.value) log_opened_.resize(config_->nodes.size(), false);
  const int fresh = log_opened_[node.value] ? 0 : O_TRUNC;
  const int log_fd = open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | fresh | O_CLOEXEC, 0644);
  if (log_fd < 0) return io_error("cannot open " + log_path);
  log_opened_[node.value] = true;
  const int null_fd = open("/dev/null", O_RDONLY | O_CLOEXEC);

  // Everything the child needs is prepared before fork: no allocation after it.
  const std::vector<std::string> args = node_argv(node);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);

  const pid_t launcher = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    close(log_fd);
    if (null_fd >= 0) close(null_fd);
    return io_error("fork");
  }
  if (pid == 0) {
    child_common_setup(pgid_, launcher);
    if (null_fd >= 0) dup2(null_fd, STDIN_FILENO);
    dup2(log_fd, STDOUT_FILENO);
    dup2(log_fd, STDERR_FILENO);
    // Not even the master's listening socket may leak into a node (asio does
    // not open it close-on-exec): a node must not keep the port bound.
    close_range(3, ~0U, 0);
    execv(argv[0], argv.data());
    const char* why = std::strerror(errno);
    (void)!write(STDERR_FILENO, "launch: cannot run ", 19);
    (void)!write(STDERR_FILENO, argv[0], std::strlen(argv[0]));
    (void)!write(STDERR_FILENO, ": ", 2);
    (void)!write(STDERR_FILENO, why, std::strlen(why));
    (void)!write(STDERR_FILENO, "\n", 1);
    _exit(127);
  }
  setpgid(pid, pgid_);  // both sides call it: whichever runs first wins the race
  close(log_fd);
  if (null_fd >= 0) close(null_fd);
  pids_[node.value] = pid;

  const std::string pid_path = options_.log_dir + "/" + name + ".pid";
  if (FILE* f = std::fopen(pid_path.c_str(), "w")) {
    std::fprintf(f, "%d\n", static_cast<int>(pid));
    std::fclose(f);
  }
  return {};
}

std::vector<ChildExit> Launcher::reap() {
  std::vector<ChildExit> out;
  for (std::uint32_t i = 0; i < pids_.size(); ++i) {
    if (!pids_[i]) continue;
    int status = 0;
    const pid_t r = waitpid(*pids_[i], &status, WNOHANG);
    if (r == *pids_[i]) {
      out.push_back(ChildExit{config::NodeId{i}, r, status});
      pids_[i].reset();
    }
  }
  return out;
}

std::optional<pid_t> Launcher::pid_of(config::NodeId node) const { return pids_.at(node.value); }

std::size_t Launcher::running_count() const {
  std::size_t n = 0;
  for (const auto& p : pids_) n += p.has_value() ? 1 : 0;
  return n;
}

void Launcher::stop_all(sync::Duration grace) {
  if (pgid_ == 0) return;
  kill(-pgid_, SIGTERM);
  // A stopped node (SIGSTOP) would hold its SIGTERM pending through the whole grace.
  kill(-pgid_, SIGCONT);
  const auto deadline = std::chrono::steady_clock::now() + grace;
  while (running_count() > 0 && std::chrono::steady_clock::now() < deadline) {
    reap();
    if (running_count() > 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  kill(-pgid_, SIGKILL);
  // Reap every member of the group: nodes, the anchor, re-parented grandchildren.
  for (;;) {
    int status = 0;
    const pid_t r = waitpid(-pgid_, &status, 0);
    if (r > 0) continue;
    if (r < 0 && errno == EINTR) continue;
    break;  // ECHILD: nothing of the group is left
  }
  for (auto& p : pids_) p.reset();
  pgid_ = 0;
}

}  // namespace wallsync::master
