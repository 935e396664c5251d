// `wallsync master CONFIG [...]`: the master alone; nodes are started by other means.
#include <cstdio>
#include <memory>

#include "master/commands.h"
#include "master/master_process.h"
#include "master/run_command.h"

namespace wallsync::master {

namespace {

int run_master(const RunArgs& args) {
  const auto config = load_run_config(args);
  if (!config) return 2;
  MasterProcess master(*config, make_run_options(*config, args));
  if (Status s = master.start(); !s) return report_start_error(s.error());
  std::fprintf(stderr, "master: cluster '%s' listening on %s:%u\n", config->cluster.name.c_str(),
               config->cluster.master_host.c_str(), static_cast<unsigned>(master.port()));
  const int rc = master.run();
  std::fputs(format_summary_table(master.summary()).c_str(), stdout);
  std::fflush(stdout);
  return rc;
}

}  // namespace

void add_master_command(CLI::App& app, int& exit_code) {
  CLI::App* cmd = app.add_subcommand("master", "Run the master alone (start the nodes yourself)");
  auto args = std::make_shared<RunArgs>();
  add_run_options(cmd, *args, /*with_port=*/true);
  cmd->callback([args, &exit_code] { exit_code = run_master(*args); });
}

}  // namespace wallsync::master
