// `wallsync-node`: one render node of the wall, or offline tile renders and stitching.
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "node/commands.h"

namespace wallsync::node {
// `wallsync-node CONFIG --node NAME`, on the top-level app (cmd_run.cpp).
void add_run_command(CLI::App& app, int& exit_code);
}  // namespace wallsync::node

int main(int argc, char** argv) {
  CLI::App app{"wallsync-node: render the tiles of one node of a display wall", "wallsync-node"};
  app.require_subcommand(0, 1);  // no subcommand: the run mode
  // Log lines (the GL context, warnings) go to stderr: stdout carries only
  // what a command made, so scripts can read it.
  spdlog::set_default_logger(spdlog::stderr_color_mt("wallsync-node"));
  int exit_code = 0;
  wallsync::node::add_render_command(app, exit_code);
  wallsync::node::add_stitch_command(app, exit_code);
  wallsync::node::add_check_command(app, exit_code);
  wallsync::node::add_run_command(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help is a "successful" parse error: print and exit 0.
    if (e.get_exit_code() == 0) return app.exit(e);
    // Bad usage is one line on stderr and exit status 2 (DESIGN.md, command-line contract).
    std::cerr << "wallsync-node: error: " << e.what() << " (see wallsync-node --help)\n";
    return 2;
  } catch (const std::exception& e) {
    // Out of memory or a library failure inside a command: one line, runtime failure.
    std::cerr << "wallsync-node: error: " << e.what() << "\n";
    return 1;
  }
  return exit_code;
}
