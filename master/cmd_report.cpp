// `wallsync report DIR`: turns a run folder into DIR/report.html with plots.
//
// The plotting lives in scripts/plot_report.py (matplotlib); this command
// checks DIR, finds the script, runs `/usr/bin/python3 plot_report.py DIR`
// directly (posix_spawn, no shell, so no quoting of DIR can go wrong) and
// forwards its exit status: 0 done, 2 bad input, 1 anything else. The script
// prints its own one-line errors; its stderr comes through a pipe, so that a
// failure that printed nothing (or an interpreter's traceback) still ends in
// one line. The script (with report_records.py beside
// it) is looked for next to the executable first, then in share/wallsync
// beside the executable's bin folder (an installed copy matches the binary),
// then in the source tree the binary was built from (WALLSYNC_SOURCE_DIR).
// WALLSYNC_PYTHON, when set, names another interpreter (a system whose
// python3 with matplotlib lives elsewhere).
// Thread safety: called from main() only (it waits for the child process).
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "master/capture.h"
#include "master/commands.h"

#ifndef WALLSYNC_SOURCE_DIR
#error "WALLSYNC_SOURCE_DIR must name the source tree (set in master/CMakeLists.txt)"
#endif

namespace wallsync::master {
namespace {

namespace fs = std::filesystem;

constexpr const char* kDefaultPython = "/usr/bin/python3";
constexpr const char* kScriptName = "plot_report.py";

std::vector<fs::path> script_candidates() {
  std::vector<fs::path> paths;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    paths.push_back(exe.parent_path() / kScriptName);
    paths.push_back(exe.parent_path().parent_path() / "share" / "wallsync" / kScriptName);
  }
  paths.push_back(fs::path(WALLSYNC_SOURCE_DIR) / "scripts" / kScriptName);
  return paths;
}

int fail(const std::string& message, int status) {
  // Error::to_string escapes control bytes: a newline in DIR stays in its line.
  std::cerr << "wallsync report: " << make_error(ErrorCode::kInvalidInput, message).to_string()
            << "\n";
  return status;
}

const char* file_kind(fs::file_type type) {
  switch (type) {
    case fs::file_type::regular:
      return "a regular file";
    case fs::file_type::fifo:
      return "a FIFO";
    case fs::file_type::character:
      return "a character device";
    case fs::file_type::block:
      return "a block device";
    case fs::file_type::socket:
      return "a socket";
    default:
      return "an unknown kind of file";
  }
}

int run_report(const std::string& dir) {
  std::error_code ec;
  const fs::file_type type = fs::status(dir, ec).type();
  if (type == fs::file_type::not_found) return fail(dir + ": no such folder", 2);
  if (type == fs::file_type::none) return fail(dir + ": cannot read: " + ec.message(), 2);
  if (type != fs::file_type::directory) {
    return fail(dir + ": is not a folder (" + file_kind(type) + "), expected a run folder", 2);
  }

  std::string script;
  std::string looked;
  for (const fs::path& candidate : script_candidates()) {
    if (fs::is_regular_file(candidate, ec)) {
      script = candidate.string();
      break;
    }
    looked += (looked.empty() ? "" : ", ") + candidate.string();
  }
  if (script.empty())
    return fail(std::string("cannot find ") + kScriptName + " (looked at " + looked + ")", 1);

  const char* python_env = std::getenv("WALLSYNC_PYTHON");
  const std::string python = python_env && *python_env ? python_env : kDefaultPython;
  if (::access(python.c_str(), X_OK) != 0) {
    return fail(python + " is missing or not executable (" + std::strerror(errno) +
                    "); the report needs python3 with matplotlib (Debian: python3-matplotlib)",
                1);
  }

  // A folder named "-x" must not read as an option.
  const std::string dir_arg = dir.front() == '-' ? "./" + dir : dir;
  const std::vector<std::string> args = {python, script, dir_arg};

  // Made anew: a report.html after the run is this run's, or there is none.
  const fs::path html = fs::path(dir) / "report.html";
  fs::remove(html, ec);
  const Result<Captured> run = run_capturing(args, /*with_stdout=*/false);
  if (!run) return fail(run.error().message, 1);
  const int status = run->status;
  if (WIFSIGNALED(status)) {
    return fail(
        std::string(kScriptName) + " was killed by signal " + std::to_string(WTERMSIG(status)), 1);
  }
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 1;
  if (code == 0) {
    if (fs::is_regular_file(html, ec)) {
      std::cerr << run->tail;  // warnings, if any
      return 0;
    }
    const std::string said = last_line(run->tail);
    return fail(std::string(kScriptName) + " ended without writing " + html.string() +
                    (said.empty() ? "" : " (" + said + ")"),
                1);
  }
  // A failure says why in its last line (the script's one line, a traceback's exception).
  const std::string last = last_line(run->tail);
  if (last.empty())
    return fail(python + " " + kScriptName + " exited with status " + std::to_string(code) +
                    " and said nothing",
                code == 2 ? 2 : 1);
  if (last.find(": error: ") == std::string::npos)
    return fail(std::string(kScriptName) + " failed: " + last, code == 2 ? 2 : 1);
  std::cerr << last << '\n';
  return code == 2 ? 2 : 1;
}

}  // namespace

void add_report_command(CLI::App& app, int& exit_code) {
  CLI::App* cmd =
      app.add_subcommand("report", "Turn a run's records into DIR/report.html with plots");
  auto dir = std::make_shared<std::string>();
  cmd->add_option("DIR", *dir, "run folder (frames.csv, cluster.csv, timing.csv, summary.json)")
      ->required();
  cmd->callback([dir, &exit_code] { exit_code = run_report(*dir); });
}

}  // namespace wallsync::master
