// The subcommands of the `wallsync-node` executable, one file each (cmd_<name>.cpp).
//
// Each add_*_command registers a CLI11 subcommand on `app`; when it is chosen
// its callback runs it and stores the exit status in `exit_code` (0 success,
// 1 runtime failure such as no GL context, 2 bad usage or invalid
// config/input). Errors go to stderr as one line. The run mode
// `wallsync-node CONFIG --node NAME` (no subcommand) registers itself on the
// top-level app from its own file, cmd_run.cpp.
// Thread safety: called from main() only.
#pragma once

#include <CLI/CLI.hpp>

#include "config/result.h"

namespace wallsync::node {

// `render CONFIG --tile NAME [--frame F] [--eye left|right|center] --out FILE.png`, or `--full`.
void add_render_command(CLI::App& app, int& exit_code);
// `check CONFIG`: load the scene (model, materials) as a node would, without GL.
void add_check_command(CLI::App& app, int& exit_code);
// `stitch CONFIG [--in PATTERN] --out FILE.png`: tile PNGs into the wall canvas.
void add_stitch_command(CLI::App& app, int& exit_code);

// Exit status for an error: 2 for bad input, 1 for everything else.
inline int exit_status_for(const Error& e) { return e.code == ErrorCode::kInvalidInput ? 2 : 1; }

}  // namespace wallsync::node
