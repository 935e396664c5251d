// `wallsync`: validate configs, run the master, launch or simulate a cluster, write reports.
#include <exception>
#include <iostream>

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
    // --help and --version are "successful" parse errors: print and exit 0.
    if (e.get_exit_code() == 0) return app.exit(e);
    // Bad usage is one line on stderr and exit status 2 (DESIGN.md, command-line contract).
    std::cerr << "wallsync: error: " << e.what() << " (see wallsync --help)\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "wallsync: error: " << e.what() << "\n";
    return 1;
  }
  return exit_code;
}
