// The master process: MasterCore driven on the real clock by one Asio loop.
//
// MasterProcess owns the io_context, the TCP Server, the MasterCore and the
// ReportWriter. Every network event and timer is turned into a MasterCore
// call with the current CLOCK_MONOTONIC time, and every MasterOutput is
// carried out: messages queued to the sessions, connections closed, records
// appended to the report files, the wake-up timer re-armed. The report files
// are flushed at least once a second (report.flush_interval_ms, capped at
// 1000 ms), so a crash loses at most the last second of rows. SIGINT and
// SIGTERM end the run in order: MasterCore::finish sends Quit to every node,
// the Quit messages are written out, the records flushed and summary.json
// written. Node clocks: each node runs a SimulatedPcClock over
// CLOCK_MONOTONIC with base_t0 = 0 (local = offset + (1 + drift)·mono), which
// the master inverts to report the real clock-sync error.
// Outputs are carried out one at a time, in order: one raised while another
// is being carried out waits for it, and the run ends after both.
// Thread safety: one thread calls start() then run(); request_stop() is safe
// only from that thread (signals arrive through the loop).
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "config/config.h"
#include "config/result.h"
#include "master/report_writer.h"
#include "sync/time.h"

namespace wallsync::master {

struct MasterRunOptions {
  std::optional<std::int64_t> frames;   // frames to present
  std::optional<double> seconds;        // or run time after the first frame
  std::string out_dir;                  // report folder
  std::uint16_t port_override = 0;      // 0: the config's port
  std::FILE* progress = stderr;         // the live line; nullptr: none
  std::optional<bool> progress_tty;     // default: isatty(progress)
  bool print_summary = true;            // the table on stdout at the end
  // Called about every 100 ms on the loop (the launcher reaps children here).
  // Returning a reason ends the run (e.g. "every node process exited").
  std::function<std::optional<std::string>()> on_poll;
};

class MasterProcess {
 public:
  MasterProcess(const config::Config& config, MasterRunOptions options);
  ~MasterProcess();
  MasterProcess(const MasterProcess&) = delete;
  MasterProcess& operator=(const MasterProcess&) = delete;

  // Opens the report files and binds the server. Errors: kIo (files, socket),
  // kInvalidInput (address, token rule).
  Status start();
  // Runs until the run is over. Returns the exit status: 0 when the run
  // completed or was stopped by a signal, 1 when it ended on a failure (late
  // policy "stop", every node gone, report files unwritable).
  int run();
  std::uint16_t port() const;
  std::size_t connected_count() const;  // joined node connections
  // From the loop (MasterOptions::on_poll): the node's process has exited.
  void node_process_gone(config::NodeId node);
  RunSummary summary() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace wallsync::master
