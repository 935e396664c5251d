#include "node/node_process.h"

#include <pthread.h>
#include <sched.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <variant>

#include <asio.hpp>

#include "node/client.h"
#include "node/keep_cpus_awake.h"
#include "node/null_tile_renderer.h"
#include "node/precise_wait.h"
#include "node/system_clock.h"
#include "sync/house_sync.h"
#include "sync/node_core.h"
#include "sync/sim_clock.h"

namespace wallsync::node {
namespace {

struct RenderJob {
  sync::RenderRequest request;
};
struct PresentJob {
  sync::PresentRequest request;
  sync::TimePoint submit_mono;  // hand the swap over
};
using Job = std::variant<RenderJob, PresentJob>;

// How long the frame thread may take to notice a stop before the process
// leaves without it: at an orderly end (a tile's PNG may still be saving),
// and when the master is gone, which is noticed after kMasterSilence at worst
// and must see the node gone within one second (DESIGN.md, failure semantics).
constexpr auto kFrameThreadGrace = std::chrono::milliseconds(600);
constexpr auto kMasterGoneGrace = std::chrono::milliseconds(150);
constexpr int kRealtimeNetworkPriority = kRealtimeWaitPriority - 1;
constexpr auto kQuitFlushGrace = std::chrono::milliseconds(200);
constexpr sync::Duration kMasterSilence = std::chrono::milliseconds(800);
static_assert(kMasterSilence >= 3 * sync::NodeCore::kMaxRequestGap);
static_assert(kMasterSilence + kMasterGoneGrace < std::chrono::milliseconds(1000));

sync::Duration ms(double v) {
  return sync::Duration(static_cast<std::int64_t>(v * 1e6));
}

}  // namespace

struct NodeProcess::Impl {
  Impl(const config::Config& cfg, config::NodeId id, NodeRunOptions opts)
      : config(cfg),
        self(id),
        options(std::move(opts)),
        name(cfg.node(id).name),
        local(base, ms(cfg.node(id).clock_offset_ms), cfg.node(id).clock_drift_ppm,
              sync::TimePoint{}),
        core(cfg, id, make_core_options()),
        wake_timer(io),
        signals(io) {}

  const config::Config& config;
  config::NodeId self;
  NodeRunOptions options;
  std::string name;
  SystemClock base;
  sync::SimulatedPcClock local;  // read-only after construction: shared with the frame thread
  sync::NodeCore core;
  asio::io_context io;
  asio::steady_timer wake_timer;
  std::optional<sync::TimePoint> pending_wake;  // local time wake_timer is armed for
  asio::signal_set signals;
  std::unique_ptr<Client> client;
  int exit_code = -1;
  std::string end_line;  // why the run ended, logged last
  std::int64_t presented = 0;
  // Wake-up errors of the presents, for the closing line (records carry each one).
  double wake_error_sum_us = 0.0;
  double wake_error_max_us = 0.0;
  // Polling for the Swap instead of sleeping in epoll (sync.swap_poll_us).
  sync::Duration swap_poll{};
  std::optional<sync::TimePoint> poll_until;  // CLOCK_MONOTONIC
  bool network_rt_allowed = false;  // the network thread could be raised
  bool network_rt = false;          // it is raised now
  std::int64_t late_wakes = 0;  // handed the swap over after its retrace: the present slipped
  // Idle-class spinners, one per CPU (sync.keep_cpus_awake).
  std::optional<KeepCpusAwake> awake;

  // The frame thread and its queue.
  std::thread frame_thread;
  std::mutex mutex;
  std::condition_variable cv;
  std::deque<Job> jobs;
  bool stop_jobs = false;
  std::atomic<bool> cancel{false};
  std::atomic<bool> frame_thread_done{false};
  bool master_gone = false;    // the end came from the master's silence or closed connection
  bool said_realtime = false;  // frame thread only

  sync::NodeOptions make_core_options() {
    sync::NodeOptions o;
    o.local_to_true = [this](sync::TimePoint t_local) { return local.to_base(t_local); };
    return o;
  }

  void log(const std::string& line) const {
    if (!options.log) return;
    std::fprintf(options.log, "wallsync-node: node '%s': %s\n", name.c_str(), line.c_str());
    std::fflush(options.log);
  }

  // ---- network thread ----

  void apply(sync::NodeOutput out, int quit_code = 0) {
    if (exit_code >= 0) return;
    for (const sync::Message& m : out.send) {
      client->send(m);
      if (std::holds_alternative<sync::msg::Ready>(m) && swap_poll > sync::Duration::zero())
        poll_until = SystemClock::read() + swap_poll;
    }
    if (out.present) poll_until.reset();
    if (out.render) push(RenderJob{*out.render});
    if (out.present) {
      push(PresentJob{*out.present, local.to_base(out.present->submit_local)});
    }
    if (out.wake_at) arm_wake(*out.wake_at);
    if (out.quit)
      end(out.quit_failed ? 1 : quit_code,
          *out.quit + " (" + std::to_string(presented) + " frames presented)");
  }

  // Keeps the earliest requested wake-up (on_wake early is harmless): the
  // core asks again after every message, and each re-arm costs a
  // timerfd_settime and a cancelled handler.
  void arm_wake(sync::TimePoint at_local) {
    if (pending_wake && *pending_wake <= at_local) return;
    pending_wake = at_local;
    wake_timer.expires_at(SystemClock::to_steady(local.to_base(at_local)));
    wake_timer.async_wait([this](const asio::error_code& e) {
      if (e) return;
      pending_wake.reset();
      if (exit_code < 0) apply(core.on_wake(local.now()));
    });
  }

  void on_join(Result<sync::msg::Welcome> joined) {
    if (!joined) {
      const Error& e = joined.error();
      if (e.code == ErrorCode::kRefused) {
        end(2, "refused by the master: " + e.message);
      } else {
        end(1, e.message);
      }
      return;
    }
    // A copy of the config with another refresh rate joins and never locks:
    // neither side would say why.
    const std::int64_t own_period_fs =
        sync::HouseSync::from_refresh(config.display.refresh_hz, {}).period_fs;
    if (joined->house_period_fs != own_period_fs) {
      char why[200];
      std::snprintf(why, sizeof why,
                    "the master's house sync runs at %.6g Hz, this node's config says "
                    "display.refresh_hz = %.6g: start every node from the master's config",
                    1e15 / static_cast<double>(joined->house_period_fs), config.display.refresh_hz);
      client->send(sync::msg::Quit{std::string("node '") + name + "': " + why});
      end(2, why);
      return;
    }
    log("joined cluster '" + config.cluster.name + "' at master " + client->peer() + " (node id " +
        std::to_string(joined->node_id.value) + ", first frame " +
        std::to_string(joined->join_frame.value) + " at the earliest)");
    apply(core.on_message(*joined, local.now()));
  }

  void on_message(const sync::Message& m) {
    const sync::TimePoint now = local.now();
    const int code = std::holds_alternative<sync::msg::Refuse>(m) ? 2 : 0;
    apply(core.on_message(m, now), code);
    // The Swap is handed to the frame thread (at real-time priority: on a
    // busy machine a normal-priority hand-over can wait past the retrace);
    // the rest (the next FrameStart, records) yields to the nodes on this
    // core still waiting for theirs. run_loop raises the thread again before it sleeps.
    if (std::holds_alternative<sync::msg::Swap>(m)) set_network_realtime(false);
  }

  void on_rendered(sync::FrameNumber frame, sync::TimePoint done_local, double ms_gpu,
                   double ms_render) {
    if (exit_code >= 0) return;
    apply(core.on_rendered(frame, done_local, ms_gpu, ms_render));
  }

  void on_presented(sync::FrameNumber frame, sync::TimePoint submitted_local,
                    sync::TimePoint flipped_local, sync::Duration wake_error, bool slipped) {
    if (exit_code >= 0) return;
    if (++presented == 1) log("presenting from frame " + std::to_string(frame.value));
    const double error_us = sync::to_us(wake_error);
    wake_error_sum_us += error_us;
    wake_error_max_us = std::max(wake_error_max_us, error_us);
    late_wakes += slipped;
    apply(core.on_presented(frame, submitted_local, flipped_local));
  }

  // Ends the run once: the loop stops (after a short flush); `line` is the
  // log's last, after the run's statistics, since launch shows a node's last line.
  void end(int code, const std::string& line) {
    if (exit_code >= 0) return;
    exit_code = code;
    cancel = true;
    end_line = code == 0 ? line : "error: " + line;
    asio::error_code ignored;
    wake_timer.cancel();
    signals.cancel(ignored);
    client->close_after_flush(kQuitFlushGrace, [this] { io.stop(); });
  }

  void on_signal(int signo) {
    if (exit_code >= 0) return;
    const std::string what = signo == SIGINT ? "SIGINT" : signo == SIGHUP ? "SIGHUP" : "SIGTERM";
    if (client->joined())
      client->send(
          sync::msg::Quit{"node '" + name + "' stopped by " + what, false, core.take_unsent()});
    end(0, "stopped by " + what + " after " + std::to_string(presented) + " frames");
  }

  // Runs the io_context; while a Ready waits for its Swap (up to swap_poll),
  // polls instead of sleeping, which saves the wake-up of an idle core.
  // Polling runs at normal priority, so it never holds a core against the
  // renderer or the kernel's threads; sleeping in epoll runs real-time.
  void run_loop() {
    while (!io.stopped()) {
      if (poll_until && SystemClock::read() < *poll_until) {
        set_network_realtime(false);
        if (io.poll_one() == 0) sched_yield();
        continue;
      }
      poll_until.reset();
      if (network_rt_allowed && !network_rt) {
        io.poll();  // what is ready (after a Swap, or polling), at normal priority
        set_network_realtime(true);
        continue;  // it may have sent a Ready to poll for
      }
      if (io.run_one() == 0) break;
    }
  }

  void set_network_realtime(bool on) {
    if (!network_rt_allowed || on == network_rt) return;
    sched_param p{};
    p.sched_priority = on ? kRealtimeNetworkPriority : 0;
    network_rt = pthread_setschedparam(pthread_self(), on ? SCHED_FIFO : SCHED_OTHER, &p) == 0 && on;
    if (on && !network_rt) network_rt_allowed = false;  // refused now: stays normal
  }

  // ---- frame thread ----

  void push(Job job) {
    {
      std::lock_guard lock(mutex);
      jobs.push_back(std::move(job));
    }
    cv.notify_one();
  }

  void frame_main() {
    Result<std::unique_ptr<TileRenderer>> made =
        options.make_renderer ? options.make_renderer(&cancel)
                              : Result<std::unique_ptr<TileRenderer>>(
                                    std::make_unique<NullTileRenderer>(config, self, &cancel));
    if (!made) {
      // Bad scene input (an OBJ line) is the user's to fix: exit 2, naming where.
      asio::post(io, [this, e = made.error()] {
        end(e.code == ErrorCode::kInvalidInput ? 2 : 1,
            "cannot start the renderer: " + (e.where.file.empty() ? e.message : e.to_string()));
      });
    } else {
      std::unique_ptr<TileRenderer> renderer = std::move(made).value();
      run_jobs(*renderer);
    }
    frame_thread_done = true;
  }

  void run_jobs(TileRenderer& renderer) {
    for (;;) {
      Job job;
      {
        // Waiting for a job is the sync's time: a Swap handed over by the
        // network thread must not queue behind the machine's other work.
        RealtimeScope rt(kRealtimeWaitPriority);
        std::unique_lock lock(mutex);
        cv.wait(lock, [this] { return stop_jobs || !jobs.empty(); });
        if (stop_jobs) return;
        job = std::move(jobs.front());
        jobs.pop_front();
      }
      if (const auto* r = std::get_if<RenderJob>(&job)) {
        render(renderer, r->request);
      } else {
        present(renderer, std::get<PresentJob>(job));
      }
    }
  }

  void render(TileRenderer& renderer, const sync::RenderRequest& req) {
    FrameInput in;
    in.frame = req.frame.value;
    in.scene_time_s = static_cast<double>(req.scene_time_ns) * 1e-9;
    in.head_offset_m = glm::dvec3(req.head_offset_m[0], req.head_offset_m[1], req.head_offset_m[2]);
    Result<RenderTiming> timing = renderer.render(in);
    const sync::TimePoint done_local = local.now();
    if (!timing) {
      asio::post(io, [this, frame = req.frame, e = timing.error()] {
        end(1, "rendering frame " + std::to_string(frame.value) + " failed: " + e.message);
      });
      return;
    }
    asio::post(io, [this, frame = req.frame, done_local, gpu = timing->ms_gpu,
                    cpu = timing->ms_render] { on_rendered(frame, done_local, gpu, cpu); });
  }

  // Hands the swap over at its submit time (the display flips on the next
  // retrace, as a vsynced SwapBuffers does), then waits for that flip: the back
  // buffer is busy until then. Only the hand-over's lateness can slip a frame.
  // One real-time scope covers the wait, the hand-over and its time stamp;
  // display() (windows, PNG saves) runs after it at normal priority.
  void present(TileRenderer& renderer, const PresentJob& job) {
    {
      const RealtimeScope rt(kRealtimeWaitPriority);
      PreciseWaitOptions wait;
      wait.cancel = &cancel;
      const WaitResult due = wait_until(job.submit_mono, wait);
      if (due.cancelled) return;
      if (!said_realtime) {
        said_realtime = true;
        asio::post(io, [this, raised = rt.raised()] {
          log(raised ? "retrace waits run at real-time priority (SCHED_FIFO)"
                     : "real-time priority refused by the system; retrace waits run at normal "
                       "priority");
        });
      }
      renderer.swap();
      const sync::TimePoint handed = SystemClock::read();  // after the exchange
      const sync::TimePoint handed_local = local.to_local(handed);
      // The display flips on the first retrace at or after the hand-over,
      // counted on the display's own (local) timeline as NodeCore counts it.
      sync::TimePoint flip_local = job.request.at_local;
      const bool slipped = handed_local > flip_local;
      if (slipped && job.request.period > sync::Duration::zero()) {
        const std::int64_t p = sync::to_ns(job.request.period);
        flip_local += sync::Duration((sync::to_ns(handed_local - flip_local) + p - 1) / p * p);
      }
      const WaitResult flipped = wait_until(local.to_base(flip_local), wait);
      if (flipped.cancelled) return;
      const sync::TimePoint flipped_local = local.to_local(flipped.woke);
      const sync::Duration error = handed - job.submit_mono;
      asio::post(io, [this, frame = job.request.frame, handed_local, flipped_local, error,
                      slipped] { on_presented(frame, handed_local, flipped_local, error, slipped); });
    }
    renderer.display();
  }

  void stop_frame_thread() {
    cancel = true;
    {
      std::lock_guard lock(mutex);
      stop_jobs = true;
    }
    cv.notify_one();
    const auto until =
        std::chrono::steady_clock::now() + (master_gone ? kMasterGoneGrace : kFrameThreadGrace);
    while (!frame_thread_done && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (!frame_thread_done) {
      // A renderer stuck inside a driver call must not keep a node alive
      // after its master is gone: leave without it.
      log("the renderer did not stop in time; exiting without it");
      if (!end_line.empty()) log(end_line);
      std::fflush(nullptr);
      std::_Exit(exit_code < 0 ? 1 : exit_code);
    }
    frame_thread.join();
  }

  void keep_cpus_awake() {
    awake.emplace();
    std::string line = "keeping " + std::to_string(awake->spinning()) + " of " +
                       std::to_string(awake->cpus()) + " CPUs out of idle (sync.keep_cpus_awake)";
    if (!awake->shortfall().empty()) line += ": " + awake->shortfall();
    log(line);
  }

  int run() {
    ::signal(SIGPIPE, SIG_IGN);
    ClientOptions co;
    co.host = options.host.empty() ? config.cluster.master_host : options.host;
    co.port = options.port != 0 ? options.port : config.cluster.master_port;
    co.token = config.cluster.token;
    co.hello = core.hello();
    co.connect_deadline = options.connect_deadline;
    co.handshake_timeout =
        std::chrono::milliseconds(config.cluster.handshake_timeout_ms) + std::chrono::seconds(1);
    // The core asks the master for the time at least every kMaxRequestGap, so a
    // live master is never this quiet; a hung one is noticed within a second.
    co.silence_timeout = options.silence_timeout.value_or(kMasterSilence);
    co.log = [this](const std::string& line) { log(line); };
    client = std::make_unique<Client>(io, co);
    if (config.sync.keep_cpus_awake) keep_cpus_awake();

    frame_thread = std::thread([this] { frame_main(); });
    // The network thread stamps Swap arrivals and hands them on; under load an
    // ordinary thread is scheduled milliseconds late. Raised after the frame
    // thread started, so the renderer's threads keep the normal policy.
    const RealtimeScope net_rt(kRealtimeNetworkPriority);
    network_rt_allowed = network_rt = net_rt.raised();
    if (options.handle_signals) {
      signals.add(SIGINT);
      signals.add(SIGTERM);
      signals.add(SIGHUP);  // its terminal closed
      signals.async_wait([this](const asio::error_code& e, int signo) {
        if (!e) on_signal(signo);
      });
    }
    client->start([this](Result<sync::msg::Welcome> w) { on_join(std::move(w)); },
                  [this](const sync::Message& m) { on_message(m); },
                  [this](const Error& e) {
                    master_gone = true;
                    end(1, "master " + client->peer() + " gone (" + e.message + "); exiting");
                  });
    swap_poll = std::chrono::microseconds(config.sync.swap_poll_us);
    run_loop();
    if (awake) awake->stop();  // joined when the process object goes
    stop_frame_thread();
    if (exit_code < 0) exit_code = 1;  // the loop ran dry without an outcome: a bug, not success
    if (presented > 0 && exit_code != 2) {
      char line[160];
      std::snprintf(line, sizeof line,
                    "%lld frames presented; wake-up error mean %.1f us, max %.1f us, %lld swaps "
                    "handed over after their retrace",
                    static_cast<long long>(presented),
                    wake_error_sum_us / static_cast<double>(presented), wake_error_max_us,
                    static_cast<long long>(late_wakes));
      log(line);
    }
    if (!end_line.empty()) log(end_line);
    return exit_code;
  }
};

NodeProcess::NodeProcess(const config::Config& config, config::NodeId self, NodeRunOptions options)
    : impl_(std::make_unique<Impl>(config, self, std::move(options))) {}

NodeProcess::~NodeProcess() {
  if (impl_->frame_thread.joinable()) impl_->stop_frame_thread();
}

int NodeProcess::run() {
  return impl_->run();
}
std::int64_t NodeProcess::frames_presented() const {
  return impl_->presented;
}

}  // namespace wallsync::node
