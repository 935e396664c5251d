// Runs a helper program (wallsync-node check, the report's python script)
// and keeps the tail of what it says, so its failure can end in one line.
// Thread safety: call from one thread (it waits for the child).
#pragma once

#include <spawn.h>
#include <sys/types.h>

#include <cstddef>
#include <string>
#include <vector>

#include "config/result.h"

namespace wallsync::master {

struct Captured {
  int status = 0;    // as from waitpid
  std::string tail;  // the last bytes it wrote to the captured streams
};

// Starts argv[0] (no shell) with `actions` (may be null), with SIGPIPE back
// to its default (wallsync ignores it, and an ignored signal stays ignored
// across exec). Returns posix_spawn's error number, 0 on success.
int spawn_program(pid_t& pid, const std::vector<std::string>& argv,
                  const posix_spawn_file_actions_t* actions);

// Starts argv[0] (no shell) with stderr, and stdout too when `with_stdout`,
// into a pipe read to its end, keeping the last `keep` bytes; waits for it.
// An error (kIo) when it cannot be started or waited for.
Result<Captured> run_capturing(const std::vector<std::string>& argv, bool with_stdout,
                               std::size_t keep = 64 * 1024);

// The last line of `text` that is not empty, without its line end.
std::string last_line(std::string text);

}  // namespace wallsync::master
