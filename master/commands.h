// The subcommands of the `wallsync` executable, one file each (cmd_<name>.cpp).
//
// Each add_*_command registers a CLI11 subcommand on `app`; when that
// subcommand is chosen its callback runs it and stores the process exit
// status in `exit_code` (0 success, 1 runtime failure, 2 bad usage or input).
#pragma once

#include <CLI/CLI.hpp>

namespace wallsync::master {

void add_check_command(CLI::App& app, int& exit_code);

}  // namespace wallsync::master
