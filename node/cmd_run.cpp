// `wallsync-node CONFIG --node NAME`: one render node of a cluster (what
// `wallsync launch` starts). Connects to the master, joins, and runs frames
// until the master ends the run or goes away.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "config/config_loader.h"
#include "node/gl_tile_renderer.h"
#include "node/node_process.h"
#include "node/null_tile_renderer.h"

namespace wallsync::node {
namespace {

struct RunArgs {
  std::string config_path;
  std::string node_name;
  std::string host;
  int port = 0;
  double connect_timeout_s = 30.0;
  std::string out_dir;  // the run's report folder (GL tile saves go to OUT/tiles)
};

std::string node_names(const config::Config& config) {
  std::string out;
  for (const auto& n : config.nodes) out += (out.empty() ? "'" : ", '") + n.name + "'";
  return out;
}

int run_node(const RunArgs& args) {
  if (args.config_path.empty() || args.node_name.empty()) {
    std::fprintf(
        stderr,
        "wallsync-node: error: CONFIG and --node NAME are required (see wallsync-node --help)\n");
    return 2;
  }
  auto loaded = config::load_config(args.config_path);
  if (!loaded) {
    std::fprintf(stderr, "%s\n", loaded.error().to_string().c_str());
    return 2;
  }
  const config::Config& config = *loaded;
  const auto self = config.find_node(args.node_name);
  if (!self) {
    std::fprintf(stderr, "%s: error: unknown node '%s', expected one of %s\n",
                 args.config_path.c_str(), args.node_name.c_str(), node_names(config).c_str());
    return 2;
  }
  NodeRunOptions options;
  options.host = args.host;
  options.port = static_cast<std::uint16_t>(args.port);
  options.connect_deadline =
      sync::Duration(static_cast<std::int64_t>(args.connect_timeout_s * 1e9));
  // Made on the frame thread: a GL context belongs to the thread that created it.
  GlTileRendererOptions gl;
  if (!args.out_dir.empty()) gl.save_dir = args.out_dir + "/tiles";
  gl.passes_csv = (args.out_dir.empty() ? config.report.out_dir : args.out_dir) + "/passes/" +
                  config.node(*self).name + ".csv";
  options.make_renderer =
      [&config, id = *self,
       gl](const std::atomic<bool>* cancel) -> Result<std::unique_ptr<TileRenderer>> {
    if (config.render.backend == config::RenderBackend::kGl) {
      GlTileRendererOptions with_cancel = gl;
      with_cancel.cancel = cancel;
      return make_gl_tile_renderer(config, id, with_cancel);
    }
    return std::unique_ptr<TileRenderer>(std::make_unique<NullTileRenderer>(config, id, cancel));
  };
  NodeProcess process(config, *self, std::move(options));
  return process.run();
}

}  // namespace

// The run mode lives on the top-level app itself (no subcommand word), beside
// the subcommands; it runs only when no subcommand was given.
void add_run_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<RunArgs>();
  app.add_option("CONFIG", args->config_path, "cluster config file (TOML)");
  app.add_option("--node", args->node_name, "the node of the config to run");
  app.add_option("--host", args->host,
                 "master address (default: the config's cluster.master_host)");
  app.add_option("--port", args->port, "master port (default: the config's cluster.master_port)")
      ->check(CLI::Range(1, 65535));
  app.add_option("--connect-timeout", args->connect_timeout_s,
                 "seconds to keep retrying while the master is not up (default 30)")
      ->check(CLI::Range(0.0, 1e6))
      ->check(CLI::Validator(
          [](std::string& t) {
            // CLI::Range lets NaN through: every comparison with it is false.
            return std::isfinite(std::strtod(t.c_str(), nullptr)) ? std::string()
                                                                  : "Value " + t + " is not a finite number";
          },
          "FINITE"));
  app.add_option("--out", args->out_dir,
                 "the run's report folder; saved GL tiles go to OUT/tiles (default: the config's "
                 "report.out_dir)");
  app.callback([&app, args, &exit_code] {
    if (!app.get_subcommands().empty()) return;
    exit_code = run_node(*args);
  });
}

}  // namespace wallsync::node
