#include "master/run_command.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "config/config_loader.h"

namespace wallsync::master {

CLI::Validator finite_number() {
  // CLI::Range lets NaN through: every comparison with it is false.
  return CLI::Validator(
      [](std::string& text) {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        return std::isfinite(v) ? std::string() : "Value " + text + " is not a finite number";
      },
      "FINITE");
}

CLI::Validator non_empty_path() {
  return CLI::Validator(
      [](std::string& text) { return text.empty() ? std::string("the path is empty") : std::string(); },
      "PATH");
}

void add_run_options(CLI::App* cmd, RunArgs& args, bool with_port) {
  cmd->add_option("CONFIG", args.config_path, "cluster config file (TOML)")->required();
  auto* frames = cmd->add_option("--frames", args.frames, "stop after N frames")
                     ->check(CLI::Range(std::int64_t{1}, std::int64_t{1} << 40));
  auto* seconds = cmd->add_option("--seconds", args.seconds, "stop after S seconds of frames")
                      ->check(CLI::Range(1e-3, 1e7))
                      ->check(finite_number());
  frames->excludes(seconds);
  cmd->add_option("--out", args.out_dir, "report folder (default: the config's report.out_dir)")
      ->check(non_empty_path());
  if (with_port) {
    cmd->add_option("--port", args.port, "listen port (default: the config's cluster.master_port)")
        ->check(CLI::Range(1, 65535));
  }
  cmd->add_flag("--no-progress", args.no_progress, "no live progress line");
}

std::optional<config::Config> load_run_config(const RunArgs& args) {
  auto loaded = config::load_config(args.config_path);
  if (!loaded) {
    std::fprintf(stderr, "%s\n", loaded.error().to_string().c_str());
    return std::nullopt;
  }
  return std::move(loaded).value();
}

MasterRunOptions make_run_options(const config::Config& config, const RunArgs& args) {
  MasterRunOptions o;
  o.frames = args.frames;
  o.seconds = args.seconds;
  o.out_dir = args.out_dir.empty() ? config.report.out_dir : args.out_dir;
  o.port_override = args.port;
  o.progress = args.no_progress ? nullptr : stderr;
  return o;
}

int report_start_error(const Error& error) {
  std::fprintf(stderr, "wallsync: %s\n", error.to_string().c_str());
  return error.code == ErrorCode::kInvalidInput ? 2 : 1;
}

}  // namespace wallsync::master
