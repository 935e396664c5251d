#include "sync/node_core.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <limits>
#include <utility>

#include "sync/clock_sync.h"
#include "sync/genlock_servo.h"
#include "sync/retrace_clock.h"

namespace wallsync::sync {
namespace {

void require(bool cond, const char* what) {
  if (!cond) {
    std::fprintf(stderr, "wallsync: bug: NodeCore: %s\n", what);
    std::abort();
  }
}

Duration from_ms(double ms) { return Duration(static_cast<std::int64_t>(std::llround(ms * 1e6))); }

// One frame between FrameStart and its present.
struct FrameWork {
  msg::FrameStart start;
  TimePoint t_start_received{};
  TimePoint t_render_start{};
  std::optional<TimePoint> t_render_done;
  double ms_gpu = 0.0;
  std::optional<double> ms_render;  // the renderer's own figure
  TimePoint t_ready_sent{};
  std::optional<TimePoint> t_swap_received;
  std::optional<PresentRequest> present;
  std::int64_t target_local = 0;  // the retrace it was meant for
};

}  // namespace

struct NodeCore::Impl {
  Impl(const config::Config& config, config::NodeId self_id, NodeOptions opts)
      : self(self_id),
        options(std::move(opts)),
        cluster(config.cluster.name),
        swaplock(config.sync.swaplock),
        genlock(config.sync.genlock),
        sync_interval(std::chrono::milliseconds(config.sync.clock_sync_interval_ms)),
        display(RetraceClock::for_display(config.display.refresh_hz,
                                          config.node(self_id).display_drift_ppm,
                                          from_ms(config.node(self_id).display_phase_ms),
                                          config.sync.genlock_max_slew_ppm)),
        max_slew_ppm(config.sync.genlock_max_slew_ppm) {
    const auto& node = config.node(self_id);
    name = node.name;
    for (const auto tile : node.tiles) tiles.push_back(config.tile(tile).name);
    if (sync_interval <= Duration::zero() || sync_interval > kMaxRequestGap)
      sync_interval = kMaxRequestGap;
  }

  config::NodeId self;
  NodeOptions options;
  std::string name;
  std::string cluster;
  std::vector<std::string> tiles;
  bool swaplock;
  bool genlock;
  Duration sync_interval;
  RetraceClock display;
  double max_slew_ppm;
  ClockSync clock;
  GenlockServo servo;
  HouseSync house;
  NodePhase phase = NodePhase::kConnecting;
  bool ready_reported = false;  // the GenlockReport that gets us admitted went out
  TimePoint next_request{};
  TimePoint next_report{};
  std::deque<msg::FrameStart> queued;  // FrameStarts waiting for the back buffer
  std::deque<TimePoint> queued_at;
  std::optional<FrameWork> current;
  // The last present's flip as recorded: the back buffer is busy until then,
  // even where the display moved under the swap after the caller's flip wait.
  std::optional<TimePoint> last_present;
  std::optional<std::int64_t> last_index;  // the display retrace of the last present
  std::vector<NodeFrameRecord> unsent;
  std::int64_t presented = 0;
  bool abandoned = false;  // the frame being rendered was drained: never shown

  TimePoint to_true(TimePoint local) const {
    return options.local_to_true ? options.local_to_true(local) : clock.to_master(local);
  }

  void finish(NodeOutput& out) const {
    if (phase == NodePhase::kSyncing || phase == NodePhase::kRunning) {
      out.wake_at = next_request < next_report ? next_request : next_report;
      // A queued frame with no render under way waits only for the flip.
      if (!current && !queued.empty() && last_present && *last_present < *out.wake_at)
        out.wake_at = *last_present;
    }
  }

  msg::GenlockReport report(TimePoint now) const {
    // The local retrace nearest now, measured against the house sync.
    const TimePoint t_ret = display.retrace_time(display.nearest_index(now));
    msg::GenlockReport r;
    r.t_local_ns = to_ns(t_ret);
    r.phase_error_ns = to_ns(house.phase_of(clock.to_master(t_ret)));
    r.state = static_cast<std::uint8_t>(servo.state());
    r.clock_offset_estimate_ns = to_ns(clock.to_master(t_ret)) - to_ns(t_ret);
    // "Unknown" is the widest the wire carries (it bounds every time to ±2^61).
    const Duration bound = clock.error_bound(t_ret);
    r.clock_error_bound_ns =
        std::min(kMaxWireValue, to_ns(std::min(bound, Duration(kMaxWireValue))));
    return r;
  }

  void on_time_response(const msg::TimeResponse& m, TimePoint now, NodeOutput& out) {
    TimeSample s{from_ns(m.t1_ns), from_ns(m.t2_ns), from_ns(m.t3_ns), now};
    // A clock step invalidates the servo's history as well as the clock estimate.
    if (clock.add_sample(s) == SampleVerdict::kStepDetected) servo.reset();
    if (!clock.synchronized()) return;
    if (genlock) {
      const TimePoint t_ret = display.retrace_time(display.nearest_index(now));
      const Duration error = house.phase_of(clock.to_master(t_ret));
      const GenlockCorrection c = servo.update(error, now);
      if (c.phase_step != Duration::zero()) display.step_phase(c.phase_step, now);
      display.set_frequency_adjust_ppm(c.frequency_adjust_ppm, now);
    }
    const bool ready = !genlock || servo.state() == GenlockState::kLocked;
    if (ready && !ready_reported) {
      ready_reported = true;
      phase = NodePhase::kRunning;
      out.send.emplace_back(report(now));
      next_report = now + options.report_interval;
    }
  }

  void try_start_render(TimePoint now, NodeOutput& out) {
    if (current || queued.empty()) return;
    if (queued.front().drain) {
      // The run ends: the last records go now; nothing is drawn or shown.
      out.send.emplace_back(msg::Ready{queued.front().frame, std::move(unsent)});
      unsent.clear();
      queued.pop_front();
      queued_at.pop_front();
      return try_start_render(now, out);
    }
    if (last_present && now < *last_present) return;  // finish() sets the wake
    FrameWork w;
    w.start = queued.front();
    w.t_start_received = queued_at.front();
    queued.pop_front();
    queued_at.pop_front();
    w.t_render_start = now;
    out.render = RenderRequest{w.start.frame, w.start.scene_time_ns, w.start.head_offset_m};
    current = std::move(w);
  }

  void schedule_present(std::int64_t target_local, TimePoint now, NodeOutput& out) {
    std::int64_t index = target_local;
    if (display.retrace_time(index) < now) index = display.index_at_or_after(now);
    current->target_local = target_local;
    // Never onto the retrace the previous frame flipped on.
    if (last_index && index <= *last_index) index = *last_index + 1;
    const Duration period = display.period_rounded();
    const Duration slew(static_cast<std::int64_t>(2.0 * static_cast<double>(period.count()) *
                                                  max_slew_ppm * 1e-6));
    const TimePoint window_opens = display.retrace_time(index - 1) + kHandOverGuard + slew;
    current->present = PresentRequest{current->start.frame, index, display.retrace_time(index),
                                      std::max(now, window_opens), period};
    out.present = current->present;
  }

  void on_swap(const msg::Swap& m, TimePoint now, NodeOutput& out) {
    if (!current || current->start.frame != m.frame || !current->t_render_done ||
        current->t_swap_received || !swaplock)
      return;
    current->t_swap_received = now;
    const TimePoint t_local = clock.to_local(house.time_of(m.target_retrace));
    if (!genlock) {
      // A display that runs free has no retrace for the house's target: it
      // flips on its next one, as a wall without genlock does. Waiting for the
      // first one after the target cost up to a period more, and every other
      // retrace once the Ready it delayed missed the next target. One closer
      // than the hand-over guard it cannot make: it aims at the one after.
      // Misses count from the retrace it aims at, or from the target's when
      // the Swap came late.
      schedule_present(display.index_at_or_after(now + kHandOverGuard), now, out);
      current->target_local = std::min(current->target_local, display.index_at_or_after(t_local));
      return;
    }
    schedule_present(display.nearest_index(t_local), now, out);
  }

  void on_rendered(FrameNumber frame, TimePoint now, double ms_gpu,
                   std::optional<double> ms_render, NodeOutput& out) {
    require(current && current->start.frame == frame && !current->t_render_done,
            "on_rendered() for a frame that is not being rendered");
    if (abandoned) {
      abandoned = false;
      current.reset();
      try_start_render(now, out);
      return;
    }
    current->t_render_done = now;
    current->ms_gpu = ms_gpu;
    current->ms_render = ms_render;
    current->t_ready_sent = now;
    msg::Ready ready{frame, std::move(unsent)};
    unsent.clear();
    out.send.emplace_back(std::move(ready));
    if (!swaplock) schedule_present(display.index_at_or_after(now), now, out);
  }

  void on_presented(FrameNumber frame, TimePoint submitted, TimePoint now, NodeOutput& out) {
    require(current && current->present && current->present->frame == frame,
            "on_presented() for a frame that was not asked to present");
    const FrameWork& w = *current;
    // The display flips on the first retrace at or after the hand-over.
    const std::int64_t index = display.index_at_or_after(submitted);
    const TimePoint t_present = display.retrace_time(index);
    const TimePoint t_true = to_true(t_present);
    NodeFrameRecord r;
    r.node = self;
    r.frame = frame;
    r.retrace = house.nearest_index(t_true);
    r.t_present_ns = to_ns(t_present);
    r.t_present_true_ns = to_ns(t_true);
    r.ms_render = w.ms_render ? *w.ms_render : to_ms(*w.t_render_done - w.t_render_start);
    r.ms_gpu = w.ms_gpu;
    const TimePoint t_swap = w.t_swap_received ? *w.t_swap_received : *w.t_render_done;
    r.ms_barrier_wait = w.t_swap_received ? to_ms(*w.t_swap_received - w.t_ready_sent) : 0.0;
    r.ms_vsync_wait = to_ms(t_present - t_swap);
    r.ms_between_presents = last_present ? to_ms(t_present - *last_present)
                                         : std::numeric_limits<double>::quiet_NaN();
    r.ms_until_displayed = to_ms(t_present - w.t_start_received);
    r.missed_retraces = std::max<std::int64_t>(0, index - w.target_local);
    r.wake_error_us = to_us(submitted - w.present->submit_local);
    r.t_swap_received_true_ns = w.t_swap_received ? to_ns(to_true(*w.t_swap_received)) : 0;
    // Records wait for the next Ready; keep them within one message.
    if (unsent.size() >= kMaxRecordsPerReady) unsent.erase(unsent.begin());
    unsent.push_back(r);
    last_present = t_present;
    last_index = index;
    ++presented;
    current.reset();
    try_start_render(std::max(now, submitted), out);
  }
};

NodeCore::NodeCore(const config::Config& config, config::NodeId self, NodeOptions options) {
  require(self.value < config.nodes.size(), "node id out of range");
  impl_ = std::make_unique<Impl>(config, self, std::move(options));
  GenlockServoParams params;
  params.max_slew_ppm = config.sync.genlock_max_slew_ppm;
  impl_->servo = GenlockServo(params);
}

NodeCore::~NodeCore() = default;
NodeCore::NodeCore(NodeCore&&) noexcept = default;
NodeCore& NodeCore::operator=(NodeCore&&) noexcept = default;

msg::Hello NodeCore::hello() const {
  msg::Hello h;
  h.cluster = impl_->cluster;
  h.node_name = impl_->name;
  h.tiles = impl_->tiles;
  return h;
}

NodeOutput NodeCore::on_message(const Message& message, TimePoint now_local) {
  Impl& s = *impl_;
  NodeOutput out;
  if (s.phase == NodePhase::kQuit) return out;
  if (const auto* w = std::get_if<msg::Welcome>(&message)) {
    if (s.phase == NodePhase::kConnecting) {
      s.house = HouseSync{w->house_epoch_ns, w->house_period_fs};
      GenlockServoParams params = s.servo.params();
      params.period_fs = w->house_period_fs;
      s.servo = GenlockServo(params);
      s.phase = NodePhase::kSyncing;
      out.send.emplace_back(msg::TimeRequest{to_ns(now_local)});
      s.next_request = now_local + s.sync_interval;
      s.next_report = now_local + s.options.report_interval;
    }
  } else if (const auto* r = std::get_if<msg::Refuse>(&message)) {
    s.phase = NodePhase::kQuit;
    out.quit = "refused by the master: " + r->reason;
    return out;
  } else if (const auto* q = std::get_if<msg::Quit>(&message)) {
    s.phase = NodePhase::kQuit;
    out.quit = "the master ended the run: " + q->reason;
    out.quit_failed = q->failed;
    return out;
  } else if (const auto* fs = std::get_if<msg::FrameStart>(&message)) {
    if (s.phase == NodePhase::kRunning && fs->drain) {
      // Frames given before the drain are not shown: queued ones are dropped, one being
      // rendered is dropped by on_rendered; one presenting brings its record, as does a
      // rendered one whose Swap the drain overtook (a relay tree), once it comes.
      s.queued.clear();
      s.queued_at.clear();
      s.abandoned = s.current && !s.current->t_render_done;
      if (s.abandoned) {
        out.send.emplace_back(msg::Ready{fs->frame, std::move(s.unsent)});
        s.unsent.clear();
      } else {
        s.queued.push_back(*fs);
        s.queued_at.push_back(now_local);
        s.try_start_render(now_local, out);
      }
    } else if (s.phase == NodePhase::kRunning) {
      s.queued.push_back(*fs);
      s.queued_at.push_back(now_local);
      s.try_start_render(now_local, out);
    }
  } else if (const auto* sw = std::get_if<msg::Swap>(&message)) {
    s.on_swap(*sw, now_local, out);
  } else if (const auto* tr = std::get_if<msg::TimeResponse>(&message)) {
    if (s.phase == NodePhase::kSyncing || s.phase == NodePhase::kRunning)
      s.on_time_response(*tr, now_local, out);
  }
  s.finish(out);
  return out;
}

NodeOutput NodeCore::on_wake(TimePoint now_local) {
  Impl& s = *impl_;
  NodeOutput out;
  if (s.phase != NodePhase::kSyncing && s.phase != NodePhase::kRunning) return out;
  if (now_local >= s.next_request) {
    out.send.emplace_back(msg::TimeRequest{to_ns(now_local)});
    // Keep the cadence from drifting with late wake-ups, but never queue a burst.
    s.next_request += s.sync_interval;
    if (s.next_request <= now_local) s.next_request = now_local + s.sync_interval;
  }
  if (now_local >= s.next_report) {
    if (s.ready_reported) out.send.emplace_back(s.report(now_local));
    s.next_report += s.options.report_interval;
    if (s.next_report <= now_local) s.next_report = now_local + s.options.report_interval;
  }
  if (s.phase == NodePhase::kRunning) s.try_start_render(now_local, out);
  s.finish(out);
  return out;
}

NodeOutput NodeCore::on_rendered(FrameNumber frame, TimePoint now_local, double ms_gpu,
                                 std::optional<double> ms_render) {
  NodeOutput out;
  if (impl_->phase == NodePhase::kQuit) return out;
  impl_->on_rendered(frame, now_local, ms_gpu, ms_render, out);
  impl_->finish(out);
  return out;
}

NodeOutput NodeCore::on_presented(FrameNumber frame, TimePoint submitted_local,
                                  std::optional<TimePoint> now_local) {
  NodeOutput out;
  if (impl_->phase == NodePhase::kQuit) return out;
  impl_->on_presented(frame, submitted_local, now_local.value_or(submitted_local), out);
  impl_->finish(out);
  return out;
}

std::vector<NodeFrameRecord> NodeCore::take_unsent() {
  std::vector<NodeFrameRecord> out = std::move(impl_->unsent);
  impl_->unsent.clear();
  if (out.size() > kMaxRecordsPerQuit)
    out.erase(out.begin(), out.end() - static_cast<std::ptrdiff_t>(kMaxRecordsPerQuit));
  return out;
}

NodePhase NodeCore::phase() const { return impl_->phase; }
config::NodeId NodeCore::id() const { return impl_->self; }
const std::string& NodeCore::name() const { return impl_->name; }
std::uint8_t NodeCore::genlock_state() const { return static_cast<std::uint8_t>(impl_->servo.state()); }
const RetraceClock& NodeCore::display() const { return impl_->display; }
const ClockSync& NodeCore::clock_sync() const { return impl_->clock; }
const HouseSync& NodeCore::house() const { return impl_->house; }
std::int64_t NodeCore::frames_presented() const { return impl_->presented; }
TimePoint NodeCore::nearest_retrace(TimePoint t_local) const {
  return impl_->display.retrace_time(impl_->display.nearest_index(t_local));
}

}  // namespace wallsync::sync
