// MasterCore's state and steps (private to sync/: master_core.cpp holds the
// API, master_free_run.cpp the swaplock-off steps declared here).
#pragma once

#include <algorithm>
#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "sync/frame_rows.h"
#include "sync/genlock_state.h"
#include "sync/latency_estimate.h"
#include "sync/master_core.h"
#include "sync/swap_barrier.h"

namespace wallsync::sync {

namespace master_core_detail {

// Frames without a Swap yet whose late Swap would still count (a dropped node
// presents at most the frame it is late for, so a few in practice).
constexpr std::size_t kMaxUncounted = 64;

struct NodeSlot {
  MasterNodeState state = MasterNodeState::kAbsent;
  bool ever_active = false;
  bool ever_joined = false;
  std::optional<std::int64_t> offset_estimate_ns;  // master − local, from its reports
  LatencyEstimate latency_estimate;
  Duration latency = MasterCore::kDefaultLatency;
  std::int64_t next_frame = 0;              // swaplock off: the frame it renders next
  std::optional<std::int64_t> drain_frame;  // its last FrameStart (swaplock on: a stop's drain)
  std::optional<TimePoint> drain_by;        // swaplock off: its drain's answer is due by then
  bool done = false;                        // swaplock off: drained
  bool told_late = false;                   // swaplock off: "late" at the end, once
  bool process_gone = false;                // its launched process exited: the start does not wait
  // This connection's latest FrameStart and Ready: a Ready comes once per
  // FrameStart, in order, so one for a frame it was not given, or again for
  // an answered one, is malformed (it hung the node, or the wall under wait).
  std::optional<std::int64_t> latest_start;
  std::optional<std::int64_t> latest_ready;
};

}  // namespace master_core_detail

struct MasterCore::Impl {
  using NodeSlot = master_core_detail::NodeSlot;
  static constexpr std::size_t kMaxUncounted = master_core_detail::kMaxUncounted;

  Impl(const config::Config& cfg, MasterOptions opts)
      : config(cfg),
        options(std::move(opts)),
        house(HouseSync::from_refresh(cfg.display.refresh_hz, options.run_start)),
        barrier(cfg.sync.late_policy,
                std::chrono::milliseconds(std::max<std::int64_t>(1, cfg.sync.barrier_timeout_ms))),
        slots(cfg.nodes.size()),
        rows(FrameRowsOptions{
            cfg.nodes.size(), cfg.sync.swaplock, kDroppedRecordWait, kSilentRecordWait,
            std::max<Duration>(kSilentRecordWait,
                               std::chrono::milliseconds(cfg.sync.barrier_timeout_ms))}) {}

  const config::Config config;  // a copy: the core outlives no one's config
  MasterOptions options;
  HouseSync house;
  SwapBarrier barrier;
  std::vector<NodeSlot> slots;
  FrameRows rows;
  bool started = false;
  bool finished = false;
  bool time_up = false;
  bool idle = false;  // swaplock on, started: no node in the wall, no frame open
  std::optional<TimePoint> first_join;
  std::optional<TimePoint> first_frame_at;
  // Swaplock on: house retraces the releases aimed at (first, latest) and the
  // last two steps between them.
  std::optional<std::int64_t> first_target, last_target, last_step, step_before;
  std::int64_t next_frame = 0;  // swaplock on: the next frame to open
  std::int64_t frames_released = 0;
  std::set<std::int64_t> uncounted;         // frames every node was late for, no Swap yet
  std::optional<std::int64_t> drain_frame;  // its Ready ends the run
  std::string end_reason = "run complete";  // the Quit of a drained end
  std::optional<TimePoint> stop_deadline;   // stop(): finish() if the drain is not done by then
  // The drain released, but a node the late policy dropped (or back from its
  // late Swap) owes the record of a frame it presented: its Ready's deadline.
  std::optional<TimePoint> last_records_deadline;
  std::vector<config::NodeId> waited_for;  // kWait: late in the open frame

  const std::string& name(config::NodeId n) const { return config.nodes[n.value].name; }
  bool connected(config::NodeId n) const {
    return slots[n.value].state != MasterNodeState::kAbsent;
  }

  Event event(std::optional<config::NodeId> node, std::string kind, std::string detail) const {
    return Event{FrameNumber{next_frame}, node, std::move(kind), std::move(detail)};
  }

  // `frame`: the frame it was late in (default: the open one).
  void late(config::NodeId n, std::string detail, MasterOutput& out,
            std::optional<std::int64_t> frame = {}) const {
    out.status.emplace_back(n, "late");
    out.events.push_back(event(n, "late", std::move(detail)));
    if (frame) out.events.back().frame = FrameNumber{*frame};
  }

  Duration max_latency(const std::vector<config::NodeId>& nodes) const {
    Duration m = kMinLatency;
    for (const auto n : nodes) m = std::max(m, slots[n.value].latency);
    return m;
  }

  // drain: the run's last FrameStart, answered with records only.
  msg::FrameStart frame_start(std::int64_t frame, bool drain) const {
    msg::FrameStart fs;
    fs.frame = FrameNumber{frame};
    fs.drain = drain;
    // Scene time advances one nominal refresh per frame: animation stays smooth
    // whatever the presentation rate.
    fs.scene_time_ns = to_ns(house.time_of(frame) - house.time_of(0));
    return fs;
  }

  // Every node that can still come is admitted (at least one is).
  bool all_admitted() const {
    bool any = false;
    for (const auto& s : slots) {
      if (s.state == MasterNodeState::kAbsent && s.process_gone) continue;
      if (s.state != MasterNodeState::kAdmitted && s.state != MasterNodeState::kActive)
        return false;
      any = true;
    }
    return any;
  }

  // Frames start with what is admitted now; the nodes left out say why.
  void start_when_all_admitted(TimePoint now, MasterOutput& out) {
    if (started || !all_admitted()) return;
    for (std::uint32_t i = 0; i < slots.size(); ++i)
      if (slots[i].state == MasterNodeState::kAbsent)
        out.events.push_back(event(config::NodeId{i}, "absent",
                                   "its process exited before frames started; it joins once "
                                   "it connects"));
    start(now, out);
  }

  // A timed run's end by the clock (swaplock off, or a wall with no node):
  // frame k of a free-running node starts about (k − 1) periods after frame 0
  // plus a render, so a period short of run_duration makes S seconds at R Hz
  // S·R frames (for renders shorter than a period).
  std::optional<TimePoint> timed_end() const {
    if (!options.run_duration || !first_frame_at) return std::nullopt;
    return *first_frame_at + *options.run_duration - house.period();
  }

  // Swaplock on, a timed run ends before the first frame that would be shown
  // S or more after frame 0: at R Hz that is S·R frames, at a wall slowed to
  // half rate S·R/2 (open times jitter; the releases' targets do not).
  bool end_reached(std::int64_t frame, TimePoint now) {
    if (options.frame_limit && frame >= *options.frame_limit) return true;
    if (config.sync.swaplock && options.run_duration && first_target && last_target) {
      // The next frame's step: the smaller of the last two (one late frame at the end is not the
      // rate).
      std::int64_t step =
          std::min(last_step.value_or(1), step_before.value_or(last_step.value_or(1)));
      step = std::max<std::int64_t>(1, step);
      const Duration shown = house.time_of(*last_target + step) - house.time_of(*first_target);
      if (shown >= *options.run_duration - house.period() / 2) time_up = true;
    } else if (const auto end = timed_end(); end && now >= *end) {
      time_up = true;
    }
    return time_up;
  }

  // --- swaplock on ---------------------------------------------------------

  void open_next(TimePoint now, MasterOutput& out) {
    // After the drain's release nothing opens: an admission then waits for the end.
    if (finished || barrier.is_open() || last_records_deadline) return;
    // Admissions become members at this boundary; at the drain (nothing is
    // shown) one only answers with its records: no "rejoined".
    const bool at_drain =
        drain_frame ? next_frame >= *drain_frame : first_frame_at && end_reached(next_frame, now);
    bool any = false;
    for (std::uint32_t i = 0; i < slots.size(); ++i) {
      auto& s = slots[i];
      if (s.state == MasterNodeState::kAdmitted) {
        s.state = MasterNodeState::kActive;
        if (s.ever_active && !at_drain)
          out.events.push_back(event(config::NodeId{i}, "rejoined", "back in the barrier"));
        out.status.emplace_back(config::NodeId{i}, "ok");
        s.ever_active = true;
      }
      any = any || s.state == MasterNodeState::kActive;
    }
    if (!any) {
      // Idle until someone is admitted; a timed run still ends on time (on_tick).
      if (started && !idle)
        out.events.push_back(
            event(std::nullopt, "idle", "no node in the wall: frames wait for one to join"));
      idle = started;
      return;
    }
    idle = false;
    if (!first_frame_at) first_frame_at = now;
    if (!drain_frame && end_reached(next_frame, now)) drain_frame = next_frame;
    barrier.open(FrameNumber{next_frame}, now);
    waited_for.clear();
    const msg::FrameStart fs = frame_start(next_frame, drain_frame && next_frame >= *drain_frame);
    for (const auto n : barrier.members()) out.send.push_back({n, fs});
  }

  void on_step(const BarrierStep& step, TimePoint now, MasterOutput& out) {
    switch (step.kind) {
      case BarrierStep::Kind::kPending:
        return;
      case BarrierStep::Kind::kLate:
        waited_for = step.late;
        for (const auto n : step.late)
          late(n, "missed the barrier timeout; waiting (late policy wait)", out);
        return;
      case BarrierStep::Kind::kStopped: {
        std::string names;
        for (const auto n : step.late) names += (names.empty() ? "" : ", ") + name(n);
        for (const auto n : step.late) late(n, "missed the barrier timeout", out);
        const auto who = step.late.size() == 1 ? std::optional(step.late[0]) : std::nullopt;
        out.events.push_back(
            event(who, "stopped", "late policy stop: " + names + " missed the barrier timeout"));
        end_run(now, "stopped: a node missed the barrier timeout", out);
        return;
      }
      case BarrierStep::Kind::kReleased:
        break;
    }
    for (const auto n : step.late) {
      slots[n.value].state = MasterNodeState::kDropped;
      rows.dropped(n, now);
      out.events.push_back(event(n, "late", "missed the barrier timeout"));
      out.events.push_back(event(n, "dropped", "late policy drop"));
      out.status.emplace_back(n, "dropped");
    }
    for (const auto n : waited_for)  // kWait: late, yet here for the release (the drain's too)
      if (std::binary_search(step.arrived.begin(), step.arrived.end(), n))
        out.status.emplace_back(n, "ok");
    const std::int64_t frame = step.frame.value;
    if (drain_frame && frame >= *drain_frame) {
      if (!nodes_owe_records()) {
        end_run(now, end_reason, out);
        return;
      }
      last_records_deadline = now + kDroppedRecordWait;
      if (stop_deadline) last_records_deadline = std::min(*last_records_deadline, *stop_deadline);
      // A node back from a late Swap waits for a FrameStart: the drain's
      // brings its last records, and its Ready is answered with Quit.
      for (std::uint32_t i = 0; i < slots.size(); ++i)
        if (slots[i].state == MasterNodeState::kAdmitted && rows.owes_any(config::NodeId{i}))
          out.send.push_back({config::NodeId{i}, frame_start(frame, true)});
      return;
    }
    if (!step.arrived.empty() || !step.late.empty()) {
      const Duration margin = std::chrono::microseconds(config.sync.swap_margin_us);
      const msg::Swap swap{step.frame,
                           house.index_at_or_after(now + max_latency(step.arrived) + margin),
                           to_ns(now)};
      if (!first_target) first_target = swap.target_retrace;
      if (last_target) {
        step_before = last_step;
        last_step = swap.target_retrace - *last_target;
      }
      last_target = swap.target_retrace;
      for (const auto n : step.arrived) out.send.push_back({n, swap});
      BarrierFacts facts;
      // A release at the timeout or at a departure waited for what never came.
      if (step.last_arrival && step.by_ready) facts.last_ready_true_ns = to_ns(*step.last_arrival);
      facts.nodes_in_barrier = step.nodes_in_barrier;
      facts.late_nodes = step.late;
      for (const auto n : waited_for)
        if (!std::binary_search(step.late.begin(), step.late.end(), n))
          facts.late_nodes.push_back(n);
      std::sort(facts.late_nodes.begin(), facts.late_nodes.end());
      // A node dropped from this frame often presents it late (its late Ready
      // gets a Swap): the row waits for it as for any dropped node, so the split shows.
      rows.release(frame, step.arrived, step.late, std::move(facts));
      if (!step.arrived.empty()) {
        ++frames_released;
      } else {
        // Every node was late: the frame counts once one presents it late.
        uncounted.insert(frame);
        while (uncounted.size() > kMaxUncounted) uncounted.erase(uncounted.begin());
      }
    }
    ++next_frame;
    open_next(now, out);
  }

  // --- swaplock off (master_free_run.cpp) -----------------------------
  void start_free(config::NodeId n, TimePoint now, MasterOutput& out);
  void activate_free(TimePoint now, MasterOutput& out);
  // Its frame in flight is not waited for: a drain FrameStart for the one after it has the node
  // send its last records at once, presenting no more (a present under way brings its record).
  void drain_now(config::NodeId n, TimePoint now, TimePoint answer_by, MasterOutput& out);
  // Every node in the run has drained; past the end (`now` given), one silent for kSilentRecordWait
  // (stopped, hung) or past its drain_by no longer counts: there is no late policy to drop it.
  bool free_run_over(std::optional<TimePoint> now = std::nullopt) const;
  // Swaplock off: ends the run once every node has drained, or once the end has come and the rest
  // are silent or gave no answer to a drain ("late"). One that talks but is stuck in its frame is
  // drained now.
  bool ended_free_run(TimePoint now, MasterOutput& out);
  // Swaplock off: "late" for each node not drained at the end, unless it was told so.
  void late_undrained(const char* why, MasterOutput& out);
  // Swaplock off: the run's end has come (a node was given its draining
  // FrameStart, the frame limit was started, or a timed run's time is up).
  bool free_end_has_come(TimePoint now) const;

  // --- both ----------------------------------------------------------------

  void start(TimePoint now, MasterOutput& out) {
    started = true;
    if (config.sync.swaplock) return open_next(now, out);
    out.events.push_back(event(std::nullopt, "swaplock_off",
                               "no swap barrier: each node presents as soon as it has rendered, "
                               "so nodes show different frames on one retrace"));
    activate_free(now, out);
  }

  void admit(config::NodeId n, TimePoint now, MasterOutput& out) {
    slots[n.value].state = MasterNodeState::kAdmitted;
    rows.readmitted(n);
    barrier.admit(n);
    if (!started) {
      start_when_all_admitted(now, out);
      return;
    }
    if (!config.sync.swaplock)
      activate_free(now, out);
    else if (!barrier.is_open())
      open_next(now, out);
  }

  void emit_complete(MasterOutput& out, bool all, TimePoint now) {
    rows.emit(now, all, out.cluster, out.events);
  }

  // Nodes outside the wall at the drain: dropped, or back from a late Swap (one in the
  // wall sent its last records in the drain's Ready; one that left owes nothing).
  bool nodes_owe_records() const {
    for (std::uint32_t i = 0; i < slots.size(); ++i) {
      const auto st = slots[i].state;
      if ((st == MasterNodeState::kDropped || st == MasterNodeState::kAdmitted) &&
          rows.owes_any(config::NodeId{i}))
        return true;
    }
    return false;
  }

  // After the drain: the run ends once no node owes a record.
  bool ended_by_last_records(TimePoint now, MasterOutput& out) {
    if (!last_records_deadline) return false;
    if (!nodes_owe_records() || now >= *last_records_deadline) end_run(now, end_reason, out);
    return true;
  }

  void end_run(TimePoint now, const std::string& reason, MasterOutput& out) {
    if (finished) return;
    finished = true;
    for (std::uint32_t i = 0; i < slots.size(); ++i) {
      // Never in the wall: say so, unless it left ("disconnected" stands).
      if (!slots[i].ever_active && connected(config::NodeId{i}))
        out.status.emplace_back(config::NodeId{i}, "joining");
      if (!slots[i].ever_joined) out.status.emplace_back(config::NodeId{i}, "absent");
      if (!connected(config::NodeId{i})) continue;
      out.send.push_back({config::NodeId{i}, msg::Quit{reason}});
      out.disconnect.push_back(config::NodeId{i});
    }
    emit_complete(out, true, now);
    out.finished = true;
  }

  void on_ready(config::NodeId n, const msg::Ready& ready, TimePoint now, MasterOutput& out) {
    rows.take(ready.records, n, out.frames, out.events);
    if (ended_by_last_records(now, out))
      return;  // no more Swaps: its frame would owe another record
    auto& s = slots[n.value];
    if (config.sync.swaplock) {
      if (s.state == MasterNodeState::kActive) {
        // The answer to a stop's drain stands for the open frame's Ready.
        const bool drained = s.drain_frame && ready.frame.value == *s.drain_frame;
        on_step(barrier.arrive(n, drained ? barrier.frame() : ready.frame, now), now, out);
      } else if (s.state == MasterNodeState::kDropped && ready.frame.value < next_frame) {
        // Late but alive: let it present that frame now, then take it back at the next boundary.
        const Duration margin = std::chrono::microseconds(config.sync.swap_margin_us);
        out.send.push_back(
            {n, msg::Swap{ready.frame, house.index_at_or_after(now + s.latency + margin),
                          to_ns(now)}});
        rows.owe(n, ready.frame.value);
        if (uncounted.erase(ready.frame.value) > 0) ++frames_released;
        admit(n, now, out);
      }
    } else if (s.state == MasterNodeState::kActive && !s.done &&
               // Only the frame it was given: a repeated Ready must not start a frame twice.
               ready.frame.value == s.drain_frame.value_or(s.next_frame)) {
      if (s.drain_frame) {
        s.done = true;
        if (s.drain_by)
          rows.abandoned(n, s.next_frame);  // drained in that frame: its record may never come
      } else {
        s.next_frame = ready.frame.value + 1;
        start_free(n, now, out);
      }
      if (ended_free_run(now, out)) return;
    }
    emit_complete(out, false, now);
  }

  void on_report(config::NodeId n, const msg::GenlockReport& r, TimePoint now, MasterOutput& out) {
    auto& s = slots[n.value];
    s.offset_estimate_ns = r.clock_offset_estimate_ns;
    const auto state = genlock_state_from_wire(r.state).value_or(GenlockState::kUnlocked);
    std::optional<TimePoint> t_true;
    if (options.local_to_true) t_true = options.local_to_true(n, from_ns(r.t_local_ns));
    out.timing.push_back(
        timing_record(n, r.t_local_ns, r.clock_offset_estimate_ns, state, t_true, now, house));
    if (s.state == MasterNodeState::kJoining &&
        (!config.sync.genlock || state == GenlockState::kLocked))
      admit(n, now, out);
  }

  void on_time_request(config::NodeId n, const msg::TimeRequest& r, TimePoint now,
                       MasterOutput& out) {
    auto& s = slots[n.value];
    out.send.push_back({n, msg::TimeResponse{r.t1_ns, to_ns(now), to_ns(now)}});
    if (!s.offset_estimate_ns) return;
    // One-way delay node → master as seen through the node's offset estimate.
    const Duration sample(to_ns(now) - (r.t1_ns + *s.offset_estimate_ns));
    s.latency = s.latency_estimate.add(sample, kMinLatency, kMaxLatency);
  }

  void remove(config::NodeId n, TimePoint now, const std::string& why, MasterOutput& out) {
    auto& s = slots[n.value];
    if (s.state == MasterNodeState::kAbsent) return;
    const bool was_in = s.state == MasterNodeState::kActive;
    NodeSlot fresh;
    fresh.ever_active = s.ever_active;
    fresh.ever_joined = s.ever_joined;
    fresh.next_frame = s.next_frame;
    fresh.process_gone = s.process_gone;
    s = fresh;
    rows.left(n);
    // "dropped" only from the wall: a node joining again, or dropped already
    // by the late policy, that goes is "left".
    out.events.push_back(event(n, was_in ? "dropped" : "left", why));
    out.status.emplace_back(n, "disconnected");
    if (ended_by_last_records(now, out)) return;
    if (config.sync.swaplock) {
      const BarrierStep step = barrier.remove(n, now);
      if (was_in) on_step(step, now, out);
    }
    if (!config.sync.swaplock && started && ended_free_run(now, out)) return;
    emit_complete(out, false, now);
  }

  // Why a record is impossible, or empty: a node names the house retrace
  // nearest its present with the house sync of its Welcome, so this one's
  // retrace must be it (a wild one made a split swap of a frame that had none).
  std::string implausible(const std::vector<NodeFrameRecord>& records) const {
    for (const NodeFrameRecord& r : records) {
      const std::int64_t house_retrace = house.nearest_index(from_ns(r.t_present_true_ns));
      if (r.retrace != house_retrace)
        return "record of frame " + std::to_string(r.frame.value) + " names retrace " +
               std::to_string(r.retrace) + ", but its present time is at house retrace " +
               std::to_string(house_retrace);
    }
    return "";
  }

  // Why a Ready for `frame` from n breaks the order, or empty.
  std::string ready_out_of_order(config::NodeId n, std::int64_t frame) const {
    const NodeSlot& s = slots[n.value];
    if (!s.latest_start || frame > *s.latest_start)
      return "Ready for frame " + std::to_string(frame) + ", which it was not given (latest FrameStart " +
             (s.latest_start ? std::to_string(*s.latest_start) : std::string("none")) + ")";
    if (s.latest_ready && frame <= *s.latest_ready)
      return "Ready for frame " + std::to_string(frame) + " after its Ready for frame " +
             std::to_string(*s.latest_ready);
    return "";
  }

  // Notes each node's latest FrameStart in `out`, then asks for the next wake-up.
  void set_wake(MasterOutput& out, TimePoint now) {
    for (const auto& o : out.send)
      if (const auto* fs = std::get_if<msg::FrameStart>(&o.message);
          fs && o.to.value < slots.size())
        slots[o.to.value].latest_start =
            std::max(slots[o.to.value].latest_start.value_or(fs->frame.value), fs->frame.value);
    if (finished) return;
    std::optional<TimePoint> wake;
    if (const auto d = barrier.deadline()) wake = *d;
    if (const auto t = rows.wait_ends(now); t && (!wake || *t < *wake)) wake = *t;
    if (stop_deadline && (!wake || *stop_deadline < *wake)) wake = *stop_deadline;
    if (last_records_deadline && (!wake || *last_records_deadline < *wake))
      wake = *last_records_deadline;
    if (idle && timed_end() && (!wake || *timed_end() < *wake)) wake = *timed_end();
    if (!config.sync.swaplock && started) {
      // The end of a timed run, then the moment each node still running counts as silent.
      std::optional<TimePoint> end;
      if (!time_up && timed_end() && *timed_end() > now) end = *timed_end();
      const bool ending = free_end_has_come(now);
      for (std::uint32_t i = 0; i < slots.size() && ending; ++i) {
        if (slots[i].state != MasterNodeState::kActive || slots[i].done) continue;
        const auto t = slots[i].drain_by ? slots[i].drain_by : rows.quiet_at(config::NodeId{i});
        if (t && *t > now && (!end || *t < *end)) end = *t;
      }
      if (end && (!wake || *end < *wake)) wake = *end;
    }
    if (!started && first_join) {
      const TimePoint t = *first_join + options.start_timeout;
      if (!wake || t < *wake) wake = t;
    }
    out.wake_at = wake;
  }
};

}  // namespace wallsync::sync
