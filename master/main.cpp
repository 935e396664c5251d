// `wallsync`: validate configs, run the master, launch or simulate a cluster, write reports.
#include <CLI/CLI.hpp>

#include "master/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"wallsync: drive a tiled display wall from a cluster of PCs", "wallsync"};
  app.require_subcommand(1);
  int exit_code = 0;
  wallsync::master::add_check_command(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help is a "successful" parse error; everything else is bad usage (exit 2).
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  return exit_code;
}
