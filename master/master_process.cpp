#include "master/master_process.h"

#include <sched.h>
#include <sys/prctl.h>

#include <asio.hpp>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <deque>
#include <vector>

#include "master/monotonic_clock.h"
#include "master/progress.h"
#include "master/server.h"
#include "sync/master_core.h"
#include "sync/sim_clock.h"

namespace wallsync::master {

namespace {

constexpr int kRealtimePriority = 12;  // of 1..99
constexpr auto kPollInterval = std::chrono::milliseconds(100);
// After the run ends, how long queued Quit messages get to reach the nodes.
constexpr auto kDrainTimeout = std::chrono::milliseconds(500);

std::string event_line(const sync::Event& e, const std::vector<std::string>& names) {
  std::string line = "frame " + std::to_string(e.frame.value) + ": ";
  if (e.node) line += "node '" + names.at(e.node->value) + "' ";
  line += e.kind;
  if (!e.detail.empty()) line += " (" + e.detail + ")";
  return line;
}

}  // namespace

struct MasterProcess::Impl final : ServerListener {
  Impl(const config::Config& cfg, MasterRunOptions opts)
      : config(cfg),
        options(std::move(opts)),
        server(io, cfg, *this, ServerOptions{options.port_override, false,
                                             [this](const std::string& l) { log(l); }}),
        wake_timer(io),
        flush_timer(io),
        poll_timer(io),
        drain_timer(io),
        signals(io),
        progress(options.progress ? options.progress : stderr,
                 options.progress && options.progress_tty.value_or(
                                         ProgressLine::stream_is_tty(options.progress))),
        ever_active(cfg.nodes.size(), false) {
    for (const auto& n : cfg.nodes) {
      names.push_back(n.name);
      node_clocks.emplace_back(clock, sync::Duration(std::llround(n.clock_offset_ms * 1e6)),
                               n.clock_drift_ppm, sync::TimePoint{});
    }
  }

  // --- ServerListener ---
  Result<config::NodeId> check_hello(const sync::msg::Hello& hello) override {
    return core->check_hello(hello);
  }
  void on_joined(config::NodeId node) override {
    log("node '" + names[node.value] + "' joined");
    apply(core->on_joined(node, clock.now()));
  }
  void on_message(config::NodeId node, const sync::Message& message) override {
    // Yielding after a release is for the master's own bookkeeping: a node's
    // message (the next Ready) is taken real-time again.
    if (realtime_allowed && !realtime) set_realtime(true);
    apply(core->on_message(node, message, clock.now()));
  }
  void on_disconnected(config::NodeId node, const std::string& reason) override {
    // Its dropped/left event line names the frame and the reason.
    apply(core->on_disconnected(node, clock.now(), "disconnected: " + reason));
  }

  void log(const std::string& line) {
    progress.clear();
    std::fprintf(stderr, "master: %s\n", line.c_str());
  }

  Status start() {
    prctl(PR_SET_TIMERSLACK, 1UL);  // timers are the barrier's clock: no 50 us slack
    sync::MasterOptions mo;
    mo.run_start = clock.now();
    mo.frame_limit = options.frames;
    if (options.seconds) {
      mo.run_duration = sync::Duration(std::llround(*options.seconds * 1e9));
    }
    mo.local_to_true = [this](config::NodeId node, sync::TimePoint t_local) {
      return node_clocks.at(node.value).to_base(t_local);
    };
    core.emplace(config, std::move(mo));
    // A wrong --out first (bad input, whatever the port), then listening: a
    // master that cannot start leaves an earlier run's reports as they were.
    if (Status s = ReportWriter::check_folder(options.out_dir); !s) return s;
    if (Status s = server.start(); !s) return s;
    auto w = ReportWriter::open(options.out_dir, names);
    if (!w) return w.error();
    writer.emplace(std::move(w).value());
    writer->set_true_time_source(true_time_source(config));
    return {};
  }

  int run() {
    realtime_allowed = raise_to_realtime();
    signals.add(SIGINT);
    signals.add(SIGTERM);
    signals.add(SIGHUP);  // the terminal closed: an orderly stop, as SIGTERM
    wait_signal();
    schedule_flush();
    schedule_poll();
    apply(core->on_tick(clock.now()));
    while (!io.stopped()) {
      if (realtime_allowed && !realtime) {
        // After a release: finish what is ready at normal priority, then
        // sleep real-time again so the next Ready is taken at once.
        io.poll();
        if (!realtime) set_realtime(true);
        continue;
      }
      if (io.run_one() == 0) break;
    }
    if (realtime_allowed) {
      // What follows the loop (a launcher's stop and stitch) needs no priority.
      sched_param p{};
      sched_setscheduler(0, SCHED_OTHER, &p);
    }
    progress.finish();
    return exit_code;
  }

  // The loop is the barrier: a Swap sent late by a busy machine costs every
  // node its margin. Above the nodes' network (9) and frame (10) threads, so a
  // node woken by the first Swap does not delay the rest on a shared core.
  // Reset on fork: launched nodes and helper threads get the normal policy.
  bool raise_to_realtime() {
    if (!set_realtime(true)) {
      log("real-time priority refused by the system; the master loop runs at normal priority");
      return false;
    }
    return true;
  }

  bool set_realtime(bool on) {
    sched_param p{};
    p.sched_priority = on ? kRealtimePriority : 0;
    const int policy = (on ? SCHED_FIFO : SCHED_OTHER) | SCHED_RESET_ON_FORK;
    const bool ok = sched_setscheduler(0, policy, &p) == 0;
    if (ok) realtime = on;
    if (on && !ok) realtime_allowed = false;  // refused now: the loop stays normal
    return ok;
  }

  void wait_signal() {
    signals.async_wait([this](const std::error_code& ec, int sig) {
      if (ec) return;
      const std::string name = sig == SIGINT ? "SIGINT" : sig == SIGHUP ? "SIGHUP" : "SIGTERM";
      if (finished) {
        log(name + " again: stopping now");
        shutdown_now();
        return;
      }
      const std::string reason = "master stopped by " + name;
      if (stopping) {
        log(name + " again: stopping without the last records");
        apply(core->finish(clock.now(), reason));
      } else {
        // The open frame's Ready still brings the records of the last presented one.
        log(name + ": stopping the run");
        stopping = true;
        apply(core->stop(clock.now(), reason));
      }
      wait_signal();
    });
  }

  // Carries out `out`. A call from within another (a listener callback raised
  // while the outer one sends) is queued and done after it, so records stay in
  // order and the run is finished once, after everything before it is written.
  void apply(sync::MasterOutput out) {
    queued_outputs.push_back(std::move(out));
    if (applying) return;
    applying = true;
    bool finish = false;
    while (!queued_outputs.empty()) {
      sync::MasterOutput next = std::move(queued_outputs.front());
      queued_outputs.pop_front();
      finish = carry_out(std::move(next)) || finish;
    }
    applying = false;
    if (finish) finish_run();
  }

  // True when `out` ends the run.
  bool carry_out(sync::MasterOutput out) {
    bool released = false;
    for (auto& o : out.send) {
      server.send(o.to, o.message);
      released = released || std::holds_alternative<sync::msg::Swap>(o.message);
    }
    // The Swaps are out: the records, the next FrameStarts and the rest must
    // not hold a core the woken nodes are queued for (they are behind a
    // real-time master on a shared core). run() raises the loop again.
    if (released && realtime) set_realtime(false);
    for (const auto n : out.disconnect) server.close_after_flush(n);
    for (const auto& r : out.frames) writer->append(r);
    const auto now = clock.now();
    for (const auto& c : out.cluster) {
      writer->append(c);
      if (options.progress)
        recent_skews.emplace_back(now, c.swap_skew_us);  // only its line reads them
    }
    for (const auto& t : out.timing) writer->append(t);
    for (const auto& e : out.events) {
      writer->append(e);
      log(event_line(e, names));
      if (e.kind == "stopped") exit_code = 1;
    }
    for (auto& [node, status] : out.status) writer->set_status(node, status);
    if (out.finished) return true;
    if (out.wake_at) arm_wake(*out.wake_at);
    return false;
  }

  // Keeps the earliest requested wake-up; on_tick early is harmless.
  void arm_wake(sync::TimePoint at) {
    if (pending_wake && *pending_wake <= at) return;
    pending_wake = at;
    wake_timer.expires_at(MonotonicClock::to_steady(at));
    wake_timer.async_wait([this](const std::error_code& ec) {
      if (ec || finished) return;
      pending_wake.reset();
      apply(core->on_tick(clock.now()));
    });
  }

  void schedule_flush() {
    const auto interval =
        std::chrono::milliseconds(std::clamp<std::int64_t>(config.report.flush_interval_ms, 1, 1000));
    flush_timer.expires_after(interval);
    flush_timer.async_wait([this](const std::error_code& ec) {
      if (ec || finished) return;
      // The summary so far, once a second: a master that dies leaves one.
      const auto now = clock.now();
      const bool summary_due = now - summary_written_at >= std::chrono::seconds(1);
      if (Status s = summary_due ? writer->write_summary(false) : writer->flush(); !s) {
        log(s.error().to_string());
        exit_code = 1;
        apply(core->finish(clock.now(), "master cannot write its reports"));
        return;
      }
      if (summary_due) summary_written_at = now;
      schedule_flush();
    });
  }

  void schedule_poll() {
    poll_timer.expires_after(kPollInterval);
    poll_timer.async_wait([this](const std::error_code& ec) {
      if (ec || finished) return;
      if (options.on_poll) {
        if (auto reason = options.on_poll()) {
          log(*reason + ": stopping the run");
          exit_code = 1;
          apply(core->finish(clock.now(), *reason));
          return;
        }
      }
      // A periodic tick besides the wake timer: cheap insurance that no
      // deadline of the core is missed by more than the poll interval.
      apply(core->on_tick(clock.now()));
      if (finished) return;
      if (options.progress) update_progress();
      schedule_poll();
    });
  }

  void update_progress() {
    const auto now = clock.now();
    const std::int64_t released = core->frames_released();
    released_history.emplace_back(now, released);
    while (released_history.size() > 1 &&
           now - released_history.front().first > std::chrono::seconds(1)) {
      released_history.pop_front();
    }
    while (!recent_skews.empty() && now - recent_skews.front().first > std::chrono::seconds(1)) {
      recent_skews.pop_front();
    }
    ProgressSnapshot s;
    s.frame = released;
    s.total = options.frames;
    s.total_s = options.seconds;
    if (!first_frame_at && released > 0) first_frame_at = now;
    s.elapsed_s = first_frame_at ? sync::to_ms(now - *first_frame_at) * 1e-3 : 0.0;
    const auto& [t0, f0] = released_history.front();
    const double window_s = sync::to_ms(now - t0) * 1e-3;
    s.achieved_hz = window_s > 0.05 ? static_cast<double>(released - f0) / window_s : 0.0;
    for (const auto& [t, skew] : recent_skews) {
      if (std::isfinite(skew)) s.worst_skew_us = std::max(s.worst_skew_us.value_or(skew), skew);
    }
    s.nodes_total = static_cast<std::uint32_t>(config.nodes.size());
    for (std::uint32_t i = 0; i < config.nodes.size(); ++i) {
      const auto state = core->node_state(config::NodeId{i});
      // Each node counts once: up, else joining (a rejoin too), else dropped if it was ever up, else absent.
      if (state == sync::MasterNodeState::kActive) {
        ever_active[i] = true;
        ++s.nodes_up;
      } else if (state == sync::MasterNodeState::kJoining || state == sync::MasterNodeState::kAdmitted) {
        ++s.nodes_joining;
      } else if (ever_active[i]) {
        ++s.nodes_dropped;
      } else if (state == sync::MasterNodeState::kAbsent) {
        ++s.nodes_absent;
      }
    }
    progress.update(s, now);
  }

  void finish_run() {
    if (finished) return;
    finished = true;
    wake_timer.cancel();
    flush_timer.cancel();
    poll_timer.cancel();
    if (Status s = writer->write_summary(); !s) {
      log(s.error().to_string());
      exit_code = 1;
    }
    // Let queued Quit messages reach the nodes, then end the loop.
    drain_timer.expires_after(std::chrono::milliseconds(10));
    drain_until = clock.now() + kDrainTimeout;
    drain();
  }

  void drain() {
    drain_timer.async_wait([this](const std::error_code& ec) {
      if (ec) return;
      if (server.session_count() == 0 || clock.now() >= drain_until) {
        shutdown_now();
        return;
      }
      drain_timer.expires_after(std::chrono::milliseconds(10));
      drain();
    });
  }

  void shutdown_now() {
    server.stop();
    signals.cancel();
    io.stop();
  }

  const config::Config& config;
  MasterRunOptions options;
  MonotonicClock clock;
  asio::io_context io;
  Server server;
  asio::steady_timer wake_timer, flush_timer, poll_timer, drain_timer;
  asio::signal_set signals;
  ProgressLine progress;
  std::vector<std::string> names;
  std::vector<sync::SimulatedPcClock> node_clocks;
  std::optional<sync::MasterCore> core;
  std::optional<ReportWriter> writer;
  sync::TimePoint summary_written_at{};
  std::optional<sync::TimePoint> pending_wake;
  std::deque<sync::MasterOutput> queued_outputs;
  bool applying = false;
  bool realtime_allowed = false;  // the system let the loop run SCHED_FIFO
  bool realtime = false;          // it does now
  std::deque<std::pair<sync::TimePoint, std::int64_t>> released_history;
  std::deque<std::pair<sync::TimePoint, double>> recent_skews;
  std::optional<sync::TimePoint> first_frame_at;
  std::vector<bool> ever_active;
  sync::TimePoint drain_until{};
  bool stopping = false;  // a signal asked for an orderly stop
  bool finished = false;
  int exit_code = 0;
};

MasterProcess::MasterProcess(const config::Config& config, MasterRunOptions options)
    : impl_(std::make_unique<Impl>(config, std::move(options))) {}

MasterProcess::~MasterProcess() = default;

Status MasterProcess::start() { return impl_->start(); }
int MasterProcess::run() { return impl_->run(); }
std::uint16_t MasterProcess::port() const { return impl_->server.port(); }
void MasterProcess::node_process_gone(config::NodeId node) {
  impl_->apply(impl_->core->on_process_gone(node, impl_->clock.now()));
}

std::size_t MasterProcess::connected_count() const {
  std::size_t n = 0;
  for (std::uint32_t i = 0; i < impl_->config.nodes.size(); ++i) {
    n += impl_->server.is_connected(config::NodeId{i}) ? 1 : 0;
  }
  return n;
}
RunSummary MasterProcess::summary() const { return impl_->writer->stats().summary(); }

}  // namespace wallsync::master
