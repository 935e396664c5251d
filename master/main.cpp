// `wallsync`: validate configs, run the master, launch or simulate a cluster, write reports.
#include <csignal>
#include <exception>
#include <iostream>

#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>

#include "config/key_suggest.h"
#include "master/commands.h"

namespace {

// CLI11 would say only "A subcommand is required" for a misspelt command.
bool reject_unknown_command(CLI::App& app, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return false;
  const std::string_view word = argv[1];
  std::vector<std::string_view> names;
  for (const CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    if (sub->get_name() == word) return false;
    names.push_back(sub->get_name());
  }
  std::cerr << "wallsync: error: unknown command '" << word << "'";
  if (auto best = wallsync::config::closest_match(word, names)) {
    std::cerr << " (did you mean '" << *best << "'?)";
  }
  std::cerr << ", expected one of " << wallsync::config::join_names(names) << "\n";
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  // A log or terminal pipe that closes (`| head`, a restarted log shipper)
  // must not kill a run before it writes its records: writes just fail.
  std::signal(SIGPIPE, SIG_IGN);
  CLI::App app{"wallsync: drive a tiled display wall from a cluster of PCs", "wallsync"};
  app.require_subcommand(1);
  int exit_code = 0;
  wallsync::master::add_check_command(app, exit_code);
  wallsync::master::add_master_command(app, exit_code);
  wallsync::master::add_launch_command(app, exit_code);
  wallsync::master::add_simulate_command(app, exit_code);
  wallsync::master::add_report_command(app, exit_code);
  if (reject_unknown_command(app, argc, argv)) return 2;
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
