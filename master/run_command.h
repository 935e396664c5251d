// What `wallsync master` and `wallsync launch` share: their options, loading
// the config, and turning the options into MasterRunOptions.
// Thread safety: called from main() only.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "config/config.h"
#include "master/master_process.h"

namespace wallsync::master {

struct RunArgs {
  std::string config_path;
  std::optional<std::int64_t> frames;
  std::optional<double> seconds;
  std::string out_dir;      // empty: the config's report.out_dir
  std::uint16_t port = 0;   // 0: the config's master_port
  bool no_progress = false;
};

// Option checks every command shares: a finite number (CLI::Range passes NaN),
// a non-empty path.
CLI::Validator finite_number();
CLI::Validator non_empty_path();

// CONFIG, --frames N | --seconds S, --out DIR, --no-progress, and --port P
// when `with_port` (the master alone: launched nodes read the config's port).
void add_run_options(CLI::App* cmd, RunArgs& args, bool with_port);

// Loads the config; prints the one-line error and returns empty on failure.
std::optional<config::Config> load_run_config(const RunArgs& args);

MasterRunOptions make_run_options(const config::Config& config, const RunArgs& args);

// Exit status for a failed MasterProcess::start (2 for bad input, else 1), after printing it.
int report_start_error(const Error& error);

}  // namespace wallsync::master
