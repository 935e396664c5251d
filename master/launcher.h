// Starts and supervises the node processes of one run.
//
// Every child lives in the run's own process group, anchored by a small
// child that does nothing but wait, so the group survives any node exiting and
// restarted nodes can join it again. Every child gets PR_SET_PDEATHSIG: if the
// launcher dies, however it dies, the kernel kills the nodes, and the anchor,
// told the same way, kills the whole group. stop_all() signals the whole group
// and reaps it, so no process of the run outlives the Launcher (the destructor
// calls stop_all).
// Local hosts (127.0.0.1, localhost, ::1) run the node executable directly;
// other hosts run the config's launch_command template through /bin/sh -c
// with {host}, {command} and {node} substituted, as `exec TEMPLATE`: the
// template's program (ssh) replaces the shell, so it is the launcher's direct
// child, keeps PDEATHSIG and stays in the group. A template that is more than
// one simple command (`cd /x && ssh ...`) runs without exec, since exec would
// cut it short; its processes are then grandchildren without PDEATHSIG, killed
// through the group (by stop_all, or by the anchor when the launcher dies), and
// the node's pid is the shell's: the launcher says so once per run on
// LaunchOptions::notice_out. Each node's stdout and
// stderr go to <log_dir>/<node>.log; its pid is also written to
// <log_dir>/<node>.pid so a supervisor or a test can signal it.
// Thread safety: one thread; create children from the thread that lives as
// long as the run (PDEATHSIG follows the creating thread).
#pragma once

#include <sys/types.h>

#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "config/config.h"
#include "config/result.h"
#include "sync/time.h"

namespace wallsync::master {

struct LaunchOptions {
  std::string config_path;                   // absolute; passed to every node
  std::string node_exe;                      // the wallsync-node executable
  std::string log_dir;                       // created if missing
  std::vector<std::string> extra_node_args;  // appended to every node's command line
  std::FILE* notice_out = stderr;            // one-line notices about the run; nullptr: none
};

// True for the hosts that are started as local child processes: no host, or
// a loopback one (config::is_loopback).
bool is_local_host(const std::string& host);

// `sh`-safe single-quoted form of `s`.
std::string shell_quote(const std::string& s);

// The launch_command template with {host}, {command}, {node} replaced, and
// {quoted_command}: `command` quoted once more as one shell word, for a program
// like ssh that joins its arguments into a line for another shell to split.
std::string expand_launch_command(const std::string& tmpl, const std::string& host,
                                  const std::string& command, const std::string& node);

// True when sh would parse `command` as one simple command: no `;`, `&`, `|`,
// `(`, `)`, `{`, `}`, newline, backquote or `$(` outside quotes (the `&` of
// `2>&1` and `|` of `>|` are redirections, `${...}` an expansion, `# ...` a
// comment, trailing newlines nothing) and no leading `!`.
bool is_simple_command(const std::string& command);

// `command` with `exec ` before its first word that is not a NAME=value
// assignment (unchanged when it already starts with exec), so that /bin/sh -c
// replaces itself with the command instead of forking it. Unchanged when it is
// not one simple command: `exec cd /x && ssh h` would run only the `exec cd`.
std::string exec_form(const std::string& command);

// True when /bin/sh -c runs `command`'s program in its own place (exec_form
// adds exec, or the command already starts with it); false for shell syntax
// and for a builtin as the command word (`eval ssh …`).
bool runs_as_exec(const std::string& command);

// The folder of the running executable (/proc/self/exe), for finding wallsync-node.
Result<std::string> executable_dir();

// wallsync-node next to wallsync; in a CMake build tree it sits in ../node/.
// WALLSYNC_NODE overrides both.
Result<std::string> find_node_exe();

struct ChildExit {
  config::NodeId node;
  pid_t pid = 0;
  int status = 0;                // as from waitpid
  std::string describe() const;  // "exited with status 2", "killed by signal 9"
};

class Launcher {
 public:
  Launcher(const config::Config& config, LaunchOptions options);
  ~Launcher();
  Launcher(const Launcher&) = delete;
  Launcher& operator=(const Launcher&) = delete;

  // Whether every node's existing log file can be written (nothing is made
  // or cut): checked before the master touches the folder, so a launch that
  // cannot start leaves an earlier run's logs and records as they were.
  Status check_logs() const;
  // Starts every node of the config. Stops at the first failure to start one.
  Status start_all();
  // Starts (or restarts, once the previous one has exited) one node.
  Status start_node(config::NodeId node);

  // Children that have exited since the last call (non-blocking).
  std::vector<ChildExit> reap();

  std::optional<pid_t> pid_of(config::NodeId node) const;
  bool running(config::NodeId node) const { return pid_of(node).has_value(); }
  std::size_t running_count() const;
  pid_t process_group() const { return pgid_; }

  // SIGTERM to the group, up to `grace` for the nodes to exit, then SIGKILL to
  // the group; reaps every child. Idempotent.
  void stop_all(sync::Duration grace);

 private:
  Status ensure_group();
  std::vector<std::string> local_argv(config::NodeId node) const;  // the node command
  std::vector<std::string> node_argv(config::NodeId node) const;   // what is exec'd
  std::string remote_command(config::NodeId node) const;           // the expanded template
  void note_shell_template(config::NodeId node);

  const config::Config* config_;
  LaunchOptions options_;
  pid_t pgid_ = 0;                          // the anchor's pid; 0 until the first start
  std::vector<std::optional<pid_t>> pids_;  // per NodeId
  std::vector<bool> log_opened_;            // per NodeId: a restart appends to this run's log
  bool shell_template_noted_ = false;
};

}  // namespace wallsync::master
