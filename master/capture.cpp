#include "master/capture.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>

namespace wallsync::master {

int spawn_program(pid_t& pid, const std::vector<std::string>& argv,
                  const posix_spawn_file_actions_t* actions) {
  if (argv.empty()) return EINVAL;
  std::vector<std::string> words = argv;
  std::vector<char*> args;
  for (std::string& w : words) args.push_back(w.data());
  args.push_back(nullptr);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t defaults;
  sigemptyset(&defaults);
  sigaddset(&defaults, SIGPIPE);
  posix_spawnattr_setsigdefault(&attr, &defaults);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGDEF);
  const int error = posix_spawn(&pid, words[0].c_str(), actions, &attr, args.data(), environ);
  posix_spawnattr_destroy(&attr);
  return error;
}

Result<Captured> run_capturing(const std::vector<std::string>& argv, bool with_stdout,
                               std::size_t keep) {
  if (argv.empty()) return make_error(ErrorCode::kIo, "no program to run");
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0)
    return make_error(ErrorCode::kIo, std::string("no pipe: ") + std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (with_stdout) posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDERR_FILENO);
  pid_t pid = 0;
  const int spawn_error = spawn_program(pid, argv, &actions);
  posix_spawn_file_actions_destroy(&actions);
  close(fds[1]);
  Captured c;
  char buf[4096];
  for (ssize_t n; spawn_error == 0 && (n = read(fds[0], buf, sizeof buf)) != 0;) {
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) break;
    c.tail.append(buf, static_cast<std::size_t>(n));
    if (c.tail.size() > 2 * keep) c.tail.erase(0, c.tail.size() - keep);  // the end says why
  }
  close(fds[0]);
  if (c.tail.size() > keep) c.tail.erase(0, c.tail.size() - keep);
  if (spawn_error != 0)
    return make_error(ErrorCode::kIo, "cannot run " + argv[0] + ": " + std::strerror(spawn_error));
  while (waitpid(pid, &c.status, 0) < 0) {
    if (errno != EINTR)
      return make_error(ErrorCode::kIo, "waiting for " + argv[0] + ": " + std::strerror(errno));
  }
  return c;
}

std::string last_line(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  const std::size_t at = text.rfind('\n');
  return at == std::string::npos ? text : text.substr(at + 1);
}

}  // namespace wallsync::master
