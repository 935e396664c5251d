// `wallsync simulate CONFIG [--frames N | --seconds S] [--seed K] [--nodes N] [--out DIR]`:
// the whole cluster in one process on virtual time (sync/sim), written
// through the same report writer as a real run.
#include <charconv>
#include <chrono>
#include <cstdint>
#include <limits>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "config/config_loader.h"
#include "master/commands.h"
#include "master/report_writer.h"
#include "master/run_command.h"
#include "sync/sim/simulator.h"

namespace wallsync::master {
namespace {

struct SimulateArgs {
  std::string config_path;
  std::optional<std::int64_t> frames;
  std::optional<double> seconds;
  std::optional<std::string> seed;  // parsed here: CLI11 wraps "-1" and saturates overflow
  std::optional<std::size_t> nodes;
  std::optional<std::string> out_dir;
  std::string topology = "central";
  std::int64_t fanout = 8;
};

// Records go straight to the report files; flushed once a simulated second.
class WriterSink final : public sync::sim::RecordSink {
 public:
  explicit WriterSink(ReportWriter& writer) : writer_(writer) {}
  void on_frame(const sync::NodeFrameRecord& r) override { writer_.append(r); }
  void on_cluster(const sync::ClusterFrameRecord& r) override { writer_.append(r); }
  void on_timing(const sync::TimingRecord& r) override { writer_.append(r); }
  void on_event(const sync::Event& e) override {
    writer_.append(e);
    stopped_ = stopped_ || e.kind == "stopped";
  }
  void on_status(config::NodeId node, const std::string& status) override { writer_.set_status(node, status); }
  void on_flush(sync::TimePoint) override {
    if (!error_) {
      Status s = writer_.flush();
      if (!s.ok()) error_ = s.error();
    }
  }
  const std::optional<Error>& error() const { return error_; }
  // The late policy `stop` ended the run: a failed run, as under master and launch.
  bool stopped() const { return stopped_; }

 private:
  ReportWriter& writer_;
  bool stopped_ = false;
  std::optional<Error> error_;
};

int run_simulate(const SimulateArgs& args) {
  auto loaded = config::load_config(args.config_path);
  if (!loaded) {
    std::cerr << loaded.error().to_string() << "\n";
    return 2;
  }
  const config::Config& cfg = loaded.value();
  sync::sim::SimOptions options;
  options.frames = args.frames;
  options.seconds = args.seconds;
  if (!options.frames && !options.seconds) options.frames = 600;
  if (args.seed) {
    std::uint64_t seed = 0;
    const std::string& text = *args.seed;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), seed);
    // The config's simulation.seed range (TOML integers), so a run's seed can go into its config.
    constexpr auto kMaxSeed = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
    if (ec != std::errc{} || end != text.data() + text.size() || seed > kMaxSeed) {
      std::cerr << "wallsync simulate: error: --seed '" << text << "' is not a whole number in 0.."
                << kMaxSeed << "\n";
      return 2;
    }
    options.seed = seed;
  }
  options.nodes = args.nodes;
  options.tree_fanout = static_cast<std::size_t>(args.fanout);
  if (args.topology == "tree") {
    options.topology = sync::sim::Topology::kTree;
  } else if (args.topology != "central") {
    std::cerr << "wallsync simulate: error: --topology must be central or tree, not '" << args.topology << "'\n";
    return 2;
  }
  if (Status s = sync::sim::check_options(cfg, options); !s.ok()) {
    std::cerr << "wallsync simulate: error: " << s.error().message << "\n";
    return 2;
  }
  sync::sim::Simulator sim(cfg, options);
  const std::string out_dir = args.out_dir ? *args.out_dir : cfg.report.out_dir;
  auto writer = ReportWriter::open(out_dir, sim.node_names());
  if (!writer) {
    std::cerr << "wallsync simulate: " << writer.error().to_string() << "\n";
    return writer.error().code == ErrorCode::kInvalidInput ? 2 : 1;
  }
  WriterSink sink(writer.value());
  const auto wall_start = std::chrono::steady_clock::now();
  const sync::sim::SimResult result = sim.run(sink);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  if (sink.error()) {
    std::cerr << sink.error()->to_string() << "\n";
    return 1;
  }
  if (Status s = writer.value().write_summary(); !s.ok()) {
    std::cerr << s.error().to_string() << "\n";
    return 1;
  }
  std::cout << format_summary_table(writer.value().stats().summary());
  std::cout << "simulated " << static_cast<double>(sync::to_ns(result.end_true)) * 1e-9 << " s, "
            << result.frames_released << " frames, " << result.events_processed << " events in " << wall_s
            << " s; reports in " << out_dir << "\n";
  if (!result.finished) {
    std::cerr << "wallsync simulate: error: the run did not finish within its simulated time limit\n";
    return 1;
  }
  return sink.stopped() ? 1 : 0;
}

}  // namespace

void add_simulate_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* cmd = app.add_subcommand("simulate", "Simulate the whole cluster on virtual time and write its reports");
  cmd->add_option("config", args->config_path, "Cluster config file (TOML)")->required();
  // The same bounds as launch: the simulated time limit must fit int64 nanoseconds.
  auto* frames = cmd->add_option("--frames", args->frames, "Frames to present (default 600)")
                     ->check(CLI::Range(std::int64_t{1}, std::int64_t{1} << 40));
  auto* seconds = cmd->add_option("--seconds", args->seconds, "Or: simulated seconds of frames")
                      ->check(CLI::Range(1e-3, 1e7))
                      ->check(finite_number());
  frames->excludes(seconds);
  cmd->add_option("--seed", args->seed, "Random seed (default: the config's simulation.seed)");
  cmd->add_option("--nodes", args->nodes, "Scale the wall to N generated nodes")
      ->check(CLI::Range(std::size_t{1}, std::size_t{65536}));
  cmd->add_option("--out", args->out_dir, "Output folder (default: the config's report.out_dir)")
      ->check(non_empty_path());
  cmd->add_option("--topology", args->topology, "Barrier messaging: central (default) or tree");
  cmd->add_option("--fanout", args->fanout, "Fan-out of the tree topology (default 8)")
      ->check(CLI::Range(std::int64_t{2}, std::int64_t{1024}));
  cmd->callback([args, &exit_code] { exit_code = run_simulate(*args); });
}

}  // namespace wallsync::master
