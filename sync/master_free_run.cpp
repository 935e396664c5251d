// MasterCore's swaplock-off steps: each node runs free, the run's end drains
// every node (sync/master_core.h, "End").
#include <algorithm>

#include "sync/master_core_impl.h"

namespace wallsync::sync {

void MasterCore::Impl::start_free(config::NodeId n, TimePoint now, MasterOutput& out) {
  auto& s = slots[n.value];
  if (s.done || s.drain_frame) return;
  if (!first_frame_at) first_frame_at = now;
  const std::int64_t f = s.next_frame;
  if (end_reached(f, now)) {
    // One more FrameStart whose Ready brings this node's last records.
    s.drain_frame = f;
    rows.done(n);
  } else {
    rows.release_one(f, n);
    frames_released = std::max(frames_released, f + 1);
  }
  out.send.push_back({n, frame_start(f, s.drain_frame.has_value())});
  rows.given_frame(n, now);
  next_frame = std::max(next_frame, f + 1);
}

void MasterCore::Impl::activate_free(TimePoint now, MasterOutput& out) {
  const std::int64_t first = next_frame;  // nodes admitted together start on one frame
  for (std::uint32_t i = 0; i < slots.size(); ++i) {
    auto& s = slots[i];
    if (s.state != MasterNodeState::kAdmitted) continue;
    s.state = MasterNodeState::kActive;
    if (s.ever_active)
      out.events.push_back(event(config::NodeId{i}, "rejoined", "presenting again"));
    out.status.emplace_back(config::NodeId{i}, "ok");
    s.ever_active = true;
    s.next_frame = std::max(s.next_frame, first);
    start_free(config::NodeId{i}, now, out);
  }
}

void MasterCore::Impl::drain_now(config::NodeId n, TimePoint now, TimePoint answer_by,
                                 MasterOutput& out) {
  auto& s = slots[n.value];
  if (s.state != MasterNodeState::kActive || s.done || s.drain_frame) return;
  rows.done(n);
  s.drain_frame = s.next_frame + 1;
  s.drain_by = answer_by;
  out.send.push_back({n, frame_start(*s.drain_frame, true)});
  rows.given_frame(n, now);
  next_frame = std::max(next_frame, *s.drain_frame + 1);
}

bool MasterCore::Impl::free_run_over(std::optional<TimePoint> now) const {
  for (std::uint32_t i = 0; i < slots.size(); ++i) {
    const auto& s = slots[i];
    if (s.state != MasterNodeState::kActive || s.done) continue;
    const auto silent = rows.silent_at(config::NodeId{i});
    if (!now || !((silent && *now >= *silent) || (s.drain_by && *now >= *s.drain_by))) return false;
  }
  return true;
}

bool MasterCore::Impl::ended_free_run(TimePoint now, MasterOutput& out) {
  const bool ending = free_end_has_come(now);
  for (std::uint32_t i = 0; ending && i < slots.size(); ++i) {
    auto& s = slots[i];
    const auto quiet = rows.quiet_at(config::NodeId{i}), silent = rows.silent_at(config::NodeId{i});
    if (s.state != MasterNodeState::kActive || s.done || s.drain_by || !quiet || now < *quiet ||
        now >= *silent)
      continue;
    s.told_late = true;
    late(config::NodeId{i},
         s.drain_frame ? "no answer in time to its drain at the end of the run"
                       : "no Ready in time at the end of the run: drained in its frame",
         out, s.next_frame);
    if (s.drain_frame)
      s.drain_by = now + kStopDrainWait;  // its drain is out: a last chance to answer
    drain_now(config::NodeId{i}, now, now + kStopDrainWait, out);
  }
  if (!free_run_over() && !(ending && free_run_over(now))) return false;
  late_undrained("silent, or no answer to its drain, at the end of the run: not waited for", out);
  emit_complete(out, false, now);
  end_run(now, end_reason, out);
  return true;
}

void MasterCore::Impl::late_undrained(const char* why, MasterOutput& out) {
  for (std::uint32_t i = 0; i < slots.size(); ++i) {
    auto& s = slots[i];
    if (s.state != MasterNodeState::kActive || s.done || s.told_late) continue;
    s.told_late = true;
    late(config::NodeId{i}, why, out, s.next_frame);
  }
}

bool MasterCore::Impl::free_end_has_come(TimePoint now) const {
  if (time_up || (options.frame_limit && next_frame >= *options.frame_limit)) return true;
  if (const auto end = timed_end(); end && now >= *end) return true;
  for (const auto& s : slots)
    if (s.drain_frame) return true;
  return false;
}

}  // namespace wallsync::sync
