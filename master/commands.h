// The subcommands of the `wallsync` executable, one file each (cmd_<name>.cpp).
//
// Each add_*_command registers a CLI11 subcommand on `app`; when that
// subcommand is chosen its callback runs it and stores the process exit
// status in `exit_code` (0 success, 1 runtime failure, 2 bad usage or input).
// Errors go to stderr as one line; results go to stdout.
// Thread safety: called from main() only.
#pragma once

#include <iosfwd>
#include <string>

#include <CLI/CLI.hpp>

namespace wallsync::master {

void add_check_command(CLI::App& app, int& exit_code);
void add_master_command(CLI::App& app, int& exit_code);
void add_launch_command(CLI::App& app, int& exit_code);
void add_simulate_command(CLI::App& app, int& exit_code);
void add_report_command(CLI::App& app, int& exit_code);

// `wallsync check CONFIG`: loads and validates the config, prints the wall
// layout to `out` and returns 0, or prints the one-line error to `err` and returns 2.
int run_check(const std::string& config_path, std::ostream& out, std::ostream& err);

}  // namespace wallsync::master
