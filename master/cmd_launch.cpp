// `wallsync launch CONFIG [--frames N | --seconds S] [--out DIR]`: the master
// plus every node process, local or through the launch command template.
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "master/capture.h"
#include "master/commands.h"
#include "master/launcher.h"
#include "master/master_process.h"
#include "master/run_command.h"

namespace wallsync::master {

namespace {

// GL runs that save front buffers end with the newest frame every tile saved
// stitched into <out>/wall.png (and wall.right.png in stereo). Stitching is
// done by wallsync-node, since the master never links GL.
void stitch_wall(const config::Config& config, const std::string& node_exe,
                 const std::string& config_path, const std::string& out_dir) {
  if (config.render.backend != config::RenderBackend::kGl || config.render.save_every_frames <= 0)
    return;
  std::vector<std::pair<std::string, std::string>> eyes = {{"", "wall.png"}};
  if (config.display.stereo != config::StereoMode::kMono) eyes.emplace_back(".right", "wall.right.png");
  for (const auto& [suffix, file] : eyes) {
    // The newest frame every tile kept: nodes that ran apart end on different frames.
    const std::string pattern = out_dir + "/tiles/frames/{tile}" + suffix + ".{frame}.png";
    const std::string wall = out_dir + "/" + file;
    pid_t pid = 0;
    int status = 0;
    if (spawn_program(pid, {node_exe, "stitch", config_path, "--in", pattern, "--out", wall},
                      nullptr) != 0 ||
        waitpid(pid, &status, 0) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      std::fprintf(stderr, "launch: could not stitch the tiles in %s/tiles into %s\n", out_dir.c_str(),
                   wall.c_str());
      continue;
    }
    std::printf("wall: %s\n", wall.c_str());
  }
}

// The last line a node wrote to its log, without the "wallsync-node: node
// 'NAME': " its lines start with: why it exited, as a rule.
std::string last_log_line(const std::string& path, const std::string& node) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return "";
  std::string tail(4096, '\0');
  const bool big = std::fseek(f, -static_cast<long>(tail.size()), SEEK_END) == 0;
  if (!big) std::rewind(f);
  tail.resize(std::fread(tail.data(), 1, tail.size(), f));
  std::fclose(f);
  std::string line = last_line(tail);
  const std::string prefix = "wallsync-node: node '" + node + "': ";
  if (line.rfind(prefix, 0) == 0) line.erase(0, prefix.size());
  if (line.rfind("error: ", 0) == 0)
    line.erase(0, 7);  // launch's line says it exited with an error
  return line;
}

int run_launch(const RunArgs& args) {
  // Every node reads the config from its path: a pipe is read once, by whoever is first.
  std::error_code ec;
  const auto type = std::filesystem::status(args.config_path, ec).type();
  if (!ec && type != std::filesystem::file_type::regular &&
      type != std::filesystem::file_type::not_found) {
    const Error e = make_error(ErrorCode::kInvalidInput,
                               "not a regular file (a pipe?): every node reads the config from its "
                               "path, expected a config file",
                               {args.config_path, 0, 0});
    std::fprintf(stderr, "%s\n", e.to_string().c_str());
    return 2;
  }
  const auto config = load_run_config(args);
  if (!config) return 2;
  const auto node_exe = find_node_exe();
  if (!node_exe) return report_start_error(node_exe.error());

  MasterRunOptions options = make_run_options(*config, args);
  LaunchOptions lo;
  lo.config_path = std::filesystem::absolute(args.config_path).string();
  lo.node_exe = *node_exe;
  lo.log_dir = options.out_dir + "/logs";
  lo.extra_node_args = {"--out", options.out_dir};  // GL tile saves land in this run's folder
  Launcher launcher(*config, lo);

  MasterProcess* master_ptr = nullptr;
  std::size_t bad_input_exits = 0;  // nodes that exited with status 2
  options.on_poll = [&]() -> std::optional<std::string> {
    for (const ChildExit& e : launcher.reap()) {
      const std::string& name = config->nodes[e.node.value].name;
      const std::string log = lo.log_dir + "/" + name + ".log";
      // A node that exits with an error says why last; a killed one says nothing.
      const bool failed = WIFEXITED(e.status) && WEXITSTATUS(e.status) != 0;
      if (WIFEXITED(e.status) && WEXITSTATUS(e.status) == 2) ++bad_input_exits;
      const std::string why = failed ? last_log_line(log, name) : "";
      std::fprintf(stderr, "launch: node '%s' (pid %d) %s%s%s; log: %s\n", name.c_str(), static_cast<int>(e.pid),
                   e.describe().c_str(), why.empty() ? "" : ": ", why.c_str(), log.c_str());
      if (master_ptr) master_ptr->node_process_gone(e.node);  // the start need not wait for it
    }
    if (launcher.running_count() == 0 && master_ptr && master_ptr->connected_count() == 0) {
      return std::string("every node process has exited");
    }
    return std::nullopt;
  };
  MasterProcess master(*config, options);
  master_ptr = &master;
  if (Status s = ReportWriter::check_folder(options.out_dir); !s)
    return report_start_error(s.error());
  if (Status s = launcher.check_logs(); !s) {
    std::fprintf(stderr, "launch: %s\n", s.error().to_string().c_str());
    return 1;
  }
  if (Status s = master.start(); !s) return report_start_error(s.error());
  // An earlier run's stitched wall would read as this run's if this one saves nothing.
  for (const char* stale : {"wall.png", "wall.right.png"}) {
    std::error_code ignored;
    std::filesystem::remove(std::filesystem::path(options.out_dir) / stale, ignored);
  }
  if (Status s = launcher.start_all(); !s) {
    std::fprintf(stderr, "launch: %s\n", s.error().to_string().c_str());
    launcher.stop_all(std::chrono::milliseconds(500));
    return 1;
  }
  std::fprintf(stderr, "launch: cluster '%s': master on %s:%u, %zu node processes, logs in %s\n",
               config->cluster.name.c_str(), config->cluster.master_host.c_str(),
               static_cast<unsigned>(master.port()), config->nodes.size(), lo.log_dir.c_str());
  const int rc = master.run();
  // The nodes got Quit; give them a moment to exit by themselves.
  launcher.stop_all(std::chrono::seconds(2));
  const RunSummary summary = master.summary();
  std::fputs(format_summary_table(summary).c_str(), stdout);
  // No frame presented, none saved: nothing to stitch, and no error to say so.
  const bool presented = std::any_of(summary.nodes.begin(), summary.nodes.end(),
                                     [](const auto& n) { return n.frames_presented > 0; });
  if (presented) stitch_wall(*config, lo.node_exe, lo.config_path, options.out_dir);
  std::printf("report: %s\n", options.out_dir.c_str());
  std::fflush(stdout);
  // Every node refused its input (a bad model, say): the run's input is bad.
  return bad_input_exits == config->nodes.size() ? 2 : rc;
}

}  // namespace

void add_launch_command(CLI::App& app, int& exit_code) {
  CLI::App* cmd = app.add_subcommand("launch", "Run the master and start every node process");
  auto args = std::make_shared<RunArgs>();
  add_run_options(cmd, *args, /*with_port=*/false);
  cmd->callback([args, &exit_code] { exit_code = run_launch(*args); });
}

}  // namespace wallsync::master
