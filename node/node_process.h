// The render-node process: sync::NodeCore driven on real time over TCP.
//
// NodeProcess owns an io_context (one network thread: the Client, the
// NodeCore, the wake-up timer, SIGINT/SIGTERM) and one frame thread that owns
// the TileRenderer and does the blocking work the core asks for: render a
// frame, and wait precisely (precise_wait.h) until a retrace, swap, and note
// the wake-up time. The frame thread's results are posted back to the network
// thread, so the core has one owner and incoming messages are timestamped at
// once even while a frame renders.
// Time: the node's local clock is a sync::SimulatedPcClock over
// CLOCK_MONOTONIC with base_t0 = 0 (offset and drift from the NodeConfig);
// every core call gets local time, every deadline is mapped back to
// CLOCK_MONOTONIC with to_base(), and records get true time = CLOCK_MONOTONIC
// through NodeOptions::local_to_true.
// Exit status of run(): 0 when the master ended the run (Quit) or a signal
// stopped the node; 1 when the master is gone (connection closed, error, or
// silence past silence_timeout — within a second, with one line naming the
// master), when it could not be reached, or when rendering failed; 2 when the
// master refused the join (the reason is printed). Every outcome is one line
// on the log.
// Thread safety: run() once, from one thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "config/config.h"
#include "config/result.h"
#include "node/tile_renderer.h"
#include "sync/time.h"

namespace wallsync::node {

// Called on the frame thread (GL contexts belong to the thread that made
// them). `cancel` is set when the node stops; a renderer may watch it.
using RendererFactory =
    std::function<Result<std::unique_ptr<TileRenderer>>(const std::atomic<bool>* cancel)>;

struct NodeRunOptions {
  std::string host;        // empty: the config's cluster.master_host
  std::uint16_t port = 0;  // 0: the config's cluster.master_port
  sync::Duration connect_deadline = std::chrono::seconds(30);
  // No message from the master for this long means it is gone. Default:
  // 800 ms (the core sends a TimeRequest at least every 250 ms, and the
  // TimeResponses alone keep it alive).
  std::optional<sync::Duration> silence_timeout;
  RendererFactory make_renderer;  // empty: the null renderer
  std::FILE* log = stderr;
  bool handle_signals = true;  // SIGINT/SIGTERM end the run in order
};

class NodeProcess {
 public:
  // Requires: self indexes config.nodes; config outlives this.
  NodeProcess(const config::Config& config, config::NodeId self, NodeRunOptions options);
  ~NodeProcess();
  NodeProcess(const NodeProcess&) = delete;
  NodeProcess& operator=(const NodeProcess&) = delete;

  int run();
  std::int64_t frames_presented() const;  // after run()

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace wallsync::node
