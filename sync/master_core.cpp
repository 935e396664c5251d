#include "sync/master_core.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include "sync/hello_rules.h"
#include "sync/master_core_impl.h"

namespace wallsync::sync {
namespace {

void require(bool cond, const char* what) {
  if (!cond) {
    std::fprintf(stderr, "wallsync: bug: MasterCore: %s\n", what);
    std::abort();
  }
}

}  // namespace

MasterCore::MasterCore(const config::Config& config, MasterOptions options)
    : impl_(std::make_unique<Impl>(config, std::move(options))) {}
MasterCore::~MasterCore() = default;
MasterCore::MasterCore(MasterCore&&) noexcept = default;
MasterCore& MasterCore::operator=(MasterCore&&) noexcept = default;

Result<config::NodeId> MasterCore::check_hello(const msg::Hello& hello) const {
  return check_hello_rules(impl_->config, hello,
                           [this](config::NodeId n) { return impl_->connected(n); });
}

Result<config::NodeId> MasterCore::check_hello_ignoring_connected(const config::Config& config,
                                                                  const msg::Hello& hello) {
  return check_hello_rules(config, hello, [](config::NodeId) { return false; });
}

MasterOutput MasterCore::on_joined(config::NodeId node, TimePoint now) {
  Impl& s = *impl_;
  require(node.value < s.slots.size() && !s.connected(node),
          "on_joined() for a connected or unknown node");
  MasterOutput out;
  if (s.finished) return out;
  s.slots[node.value].state = MasterNodeState::kJoining;
  s.slots[node.value].ever_joined = true;
  if (!s.first_join) s.first_join = now;
  s.rows.heard(node, now, false);
  // The earliest frame it can be in: the next boundary (frame 0 before the start).
  const msg::Welcome w{
      node, s.house.epoch_ns, s.house.period_fs,
      FrameNumber{s.started && s.barrier.is_open() ? s.next_frame + 1 : s.next_frame}};
  out.send.push_back({node, w});
  s.set_wake(out, now);
  return out;
}

MasterOutput MasterCore::on_message(config::NodeId from, const Message& message, TimePoint now) {
  Impl& s = *impl_;
  MasterOutput out;
  if (s.finished || from.value >= s.slots.size() || !s.connected(from)) return out;
  s.rows.heard(from, now, std::holds_alternative<msg::Ready>(message));
  const auto* ready = std::get_if<msg::Ready>(&message);
  const auto* quit = std::get_if<msg::Quit>(&message);
  std::string wrong = ready  ? s.implausible(ready->records)
                      : quit ? s.implausible(quit->records)
                             : "";
  if (wrong.empty() && ready) wrong = s.ready_out_of_order(from, ready->frame.value);
  if (!wrong.empty()) {
    // Well-formed bytes, impossible content: the node is told why, and may rejoin.
    const std::string why = "malformed input: " + wrong;
    out.send.push_back({from, msg::Quit{why, true}});
    s.remove(from, now, why, out);
    out.disconnect.push_back(from);
    s.set_wake(out, now);
    return out;
  }
  if (const auto* r = ready) {
    s.slots[from.value].latest_ready = r->frame.value;
    s.on_ready(from, *r, now, out);
  } else if (const auto* t = std::get_if<msg::TimeRequest>(&message)) {
    s.on_time_request(from, *t, now, out);
  } else if (const auto* g = std::get_if<msg::GenlockReport>(&message)) {
    s.on_report(from, *g, now, out);
  } else if (const auto* q = std::get_if<msg::Quit>(&message)) {
    s.rows.take(q->records, from, out.frames, out.events);  // its last present's, as a rule
    s.remove(from, now, "left: " + q->reason, out);
    out.disconnect.push_back(from);
  }
  s.set_wake(out, now);
  return out;
}

MasterOutput MasterCore::on_disconnected(config::NodeId node, TimePoint now,
                                         const std::string& why) {
  MasterOutput out;
  if (impl_->finished || node.value >= impl_->slots.size()) return out;
  impl_->remove(node, now, why, out);
  impl_->start_when_all_admitted(now, out);  // a gone process's connection closing
  impl_->set_wake(out, now);
  return out;
}

MasterOutput MasterCore::on_process_gone(config::NodeId node, TimePoint now) {
  MasterOutput out;
  Impl& s = *impl_;
  if (s.finished || node.value >= s.slots.size()) return out;
  s.slots[node.value].process_gone = true;
  s.start_when_all_admitted(now, out);
  s.set_wake(out, now);
  return out;
}

MasterOutput MasterCore::on_tick(TimePoint now) {
  Impl& s = *impl_;
  MasterOutput out;
  if (s.finished) return out;
  if (!s.started && s.first_join && now >= *s.first_join + s.options.start_timeout) {
    bool any = false;
    for (const auto& slot : s.slots) any = any || slot.state == MasterNodeState::kAdmitted;
    if (any) {
      for (std::uint32_t i = 0; i < s.slots.size(); ++i) {
        const config::NodeId n{i};
        if (s.slots[i].state == MasterNodeState::kJoining)
          out.events.push_back(s.event(n, "not_ready",
                                       "clock sync or genlock had not converged at the "
                                       "start timeout; it joins once it has"));
        if (s.slots[i].state == MasterNodeState::kAbsent)
          out.events.push_back(s.event(
              n, "absent", "not connected at the start timeout; it joins once it connects"));
      }
      s.start(now, out);
    }
  }
  if (s.stop_deadline && now >= *s.stop_deadline) {
    if (!s.config.sync.swaplock) s.late_undrained("no answer in time to the stop's drain", out);
    s.end_run(now, s.end_reason, out);
  }
  if (!s.finished) s.ended_by_last_records(now, out);
  // Nobody in the wall at a timed run's end: no frame is there to drain.
  if (!s.finished && s.idle && s.timed_end() && now >= *s.timed_end())
    s.end_run(now, "run complete: the run time is over with no node in the wall", out);
  // end_reached() notes a timed run's end (time_up), so the wake for it is not asked again.
  if (!s.finished && !s.config.sync.swaplock && s.started) s.end_reached(s.next_frame, now);
  if (!s.finished && !s.config.sync.swaplock && s.started) s.ended_free_run(now, out);
  if (!s.finished && s.config.sync.swaplock && s.barrier.is_open())
    s.on_step(s.barrier.poll(now), now, out);
  if (!s.finished) s.emit_complete(out, false, now);
  s.set_wake(out, now);
  return out;
}

MasterOutput MasterCore::finish(TimePoint now, const std::string& reason) {
  MasterOutput out;
  impl_->end_run(now, reason, out);
  return out;
}

MasterOutput MasterCore::stop(TimePoint now, const std::string& reason) {
  Impl& s = *impl_;
  MasterOutput out;
  if (s.finished) return out;
  if (!s.started || s.stop_deadline) return finish(now, reason);
  s.end_reason = reason;
  s.stop_deadline = now + kStopDrainWait;
  if (!s.config.sync.swaplock) {
    s.time_up = true;  // a node that joins now is drained at once
    for (std::uint32_t i = 0; i < s.slots.size(); ++i)
      s.drain_now(config::NodeId{i}, now, *s.stop_deadline, out);
    if (s.free_run_over()) s.end_run(now, reason, out);
  } else if (s.barrier.is_open()) {
    // The open frame's Ready brings the last records and gets Quit, not Swap.
    s.drain_frame = std::min(s.drain_frame.value_or(s.next_frame), s.next_frame);
  } else if (s.last_records_deadline) {
    // The drain was released: the last records may take the stop's wait, no longer.
    s.last_records_deadline = std::min(*s.last_records_deadline, *s.stop_deadline);
  } else {
    s.end_run(now, reason, out);  // nobody in the wall: nothing in flight
  }
  // Swaplock on: a member still rendering the open frame, or a dropped node still rendering a
  // late one, is drained in it: a member's answer counts as its Ready, a dropped one's brings
  // the records it owes.
  for (std::uint32_t i = 0; s.config.sync.swaplock && !s.finished && i < s.slots.size(); ++i) {
    const config::NodeId n{i};
    const bool member = s.barrier.is_open() && s.barrier.is_member(n) && !s.barrier.has_arrived(n);
    if (!member && !(s.slots[i].state == MasterNodeState::kDropped && s.rows.owes_any(n))) continue;
    s.slots[i].drain_frame = s.next_frame + 1;
    out.send.push_back({n, s.frame_start(s.next_frame + 1, true)});
  }
  s.set_wake(out, now);
  return out;
}

const HouseSync& MasterCore::house() const {
  return impl_->house;
}
MasterNodeState MasterCore::node_state(config::NodeId node) const {
  return impl_->slots.at(node.value).state;
}
bool MasterCore::started() const {
  return impl_->started;
}
bool MasterCore::finished() const {
  return impl_->finished;
}
std::int64_t MasterCore::frames_released() const {
  return impl_->frames_released;
}
FrameNumber MasterCore::open_frame() const {
  return FrameNumber{impl_->next_frame};
}
std::size_t MasterCore::node_count() const {
  return impl_->slots.size();
}
Duration MasterCore::latency_estimate(config::NodeId node) const {
  return impl_->slots.at(node.value).latency;
}

}  // namespace wallsync::sync
