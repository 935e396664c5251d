// Deterministic discrete-event simulator of a whole cluster on virtual time.
//
// One MasterCore and one NodeCore per node, driven exactly as the real
// processes drive them, over simulated links. Virtual true time is the
// master's clock (the run's reference); each node sees its own
// SimulatedPcClock (offset, drift from its NodeConfig). Events are processed
// in (time, sequence) order, so a run is a pure function of the config and
// the options: same seed, same records, byte for byte.
// Models (all from the config's [simulation] and node entries):
// - links: one FIFO link per direction per node; delay = link_latency_us +
//   uniform(0, link_jitter_us) + spike_ms with probability spike_probability;
//   a message never overtakes an earlier one on the same link (TCP).
// - the master's network interface serialises what it sends and receives:
//   master_message_cost per message (this is what makes a central barrier's
//   latency grow with the node count).
// - render cost: render_ms + uniform(−render_jitter_ms, +render_jitter_ms), >= 0.
// - wake-ups: the node process hands its swap over uniform(0, wake_jitter) late.
// - faults: kCrash (the node process dies; the master sees the connection
//   drop), kRestart (dies, and a new process starts duration_s later and
//   rejoins), kStall (the process is frozen for duration_s: nothing it would
//   do happens, messages queue), kClockStep (its PC clock steps by step_ms).
// - topology kTree: Ready and Swap travel along a BarrierTree of the nodes
//   (fan-out tree_fanout) instead of directly: each vertex forwards its
//   subtree's Readys in one batch once all have arrived (or after the relay
//   timeout), and forwards Swap to its children, paying master_message_cost per
//   message at each vertex.
// All randomness comes from one std::mt19937_64 seeded with options.seed
// through distributions implemented here (sim/rng.h), never std's.
// Thread safety: none; a Simulator is used by one thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "config/config.h"
#include "config/result.h"
#include "sync/frame_record.h"
#include "sync/time.h"

namespace wallsync::sync::sim {

enum class Topology { kCentral, kTree };

struct SimOptions {
  std::optional<std::int64_t> frames;     // stop after this many frames
  std::optional<double> seconds;          // or after this much run time of frames
  std::optional<std::uint64_t> seed;      // default: the config's simulation.seed
  std::optional<std::size_t> nodes;       // scale the wall to N nodes (scale_config)
  Topology topology = Topology::kCentral;
  std::size_t tree_fanout = 8;
  Duration master_message_cost = std::chrono::nanoseconds(1500);
  Duration wake_jitter = std::chrono::microseconds(50);
  // Safety net: the run ends here even if the wall never started or stalled.
  std::optional<Duration> max_true_time;
};

// Where a run's records go (the simulate command writes them with ReportWriter;
// tests collect them). Called in the order they happen.
class RecordSink {
 public:
  virtual ~RecordSink() = default;
  virtual void on_frame(const NodeFrameRecord& record) = 0;
  virtual void on_cluster(const ClusterFrameRecord& record) = 0;
  virtual void on_timing(const TimingRecord& record) = 0;
  virtual void on_event(const Event& event) = 0;
  virtual void on_status(config::NodeId node, const std::string& status) = 0;
  // About once a simulated second (the master's flush cadence).
  virtual void on_flush(TimePoint t_true) { (void)t_true; }
};

// Keeps everything in memory.
class RecordCollector final : public RecordSink {
 public:
  void on_frame(const NodeFrameRecord& record) override { frames.push_back(record); }
  void on_cluster(const ClusterFrameRecord& record) override { cluster.push_back(record); }
  void on_timing(const TimingRecord& record) override { timing.push_back(record); }
  void on_event(const Event& event) override { events.push_back(event); }
  void on_status(config::NodeId node, const std::string& status) override {
    statuses.push_back({node, status});
  }
  struct Status {
    config::NodeId node;
    std::string status;
    friend bool operator==(const Status&, const Status&) = default;
  };
  std::vector<NodeFrameRecord> frames;
  std::vector<ClusterFrameRecord> cluster;
  std::vector<TimingRecord> timing;
  std::vector<Event> events;
  std::vector<Status> statuses;
};

struct SimResult {
  std::uint64_t events_processed = 0;
  TimePoint end_true{};             // virtual time when the run ended
  std::int64_t frames_released = 0;
  bool finished = false;            // the master ended the run (false: max_true_time hit)
  std::vector<std::string> node_names;
};

// The config's wall scaled to `nodes` nodes named "node000".., one grid tile
// each (1 row × nodes columns), clock/display parameters and render load drawn
// uniformly from the ranges spanned by the config's nodes, with the seed.
// Faults naming a node index past the new count are dropped.
// Requires: nodes >= 1.
config::Config scale_config(const config::Config& config, std::size_t nodes, std::uint64_t seed);

// Checks options against the config; kInvalidInput errors name the option.
Status check_options(const config::Config& config, const SimOptions& options);

class Simulator {
 public:
  // Requires: check_options(config, options).ok().
  Simulator(const config::Config& config, SimOptions options);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  // The config actually simulated (after scaling).
  const config::Config& config() const;
  std::vector<std::string> node_names() const;
  // Runs to the end. Call once.
  SimResult run(RecordSink& sink);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace wallsync::sync::sim
