#include "sync/frame_rows.h"

#include <algorithm>
#include <string>
#include <utility>

namespace wallsync::sync {

FrameRows::FrameRows(FrameRowsOptions options) : options_(options), nodes_(options.nodes) {}

void FrameRows::release(std::int64_t frame, const std::vector<config::NodeId>& nodes,
                        const std::vector<config::NodeId>& also, BarrierFacts facts) {
  Pending p;
  p.expected = nodes;
  p.expected.insert(p.expected.end(), also.begin(), also.end());
  std::sort(p.expected.begin(), p.expected.end());
  p.facts = std::move(facts);
  pending_.emplace(frame, std::move(p));
  for (const auto n : nodes) owe(n, frame);
}

void FrameRows::release_one(std::int64_t frame, config::NodeId node) {
  // A node that fell behind gets frames whose rows are out: its record is
  // still owed (frames.csv), but a row comes once.
  NodeRows& n = nodes_[node.value];
  n.running = true;
  n.released_from = std::min(n.released_from.value_or(frame), frame);
  n.released_through = std::max(n.released_through.value_or(frame), frame);
  if (emitted_through_ && frame <= *emitted_through_) {
    owe(node, frame);
    return;
  }
  auto& e = pending_[frame].expected;
  e.insert(std::lower_bound(e.begin(), e.end(), node), node);
  owe(node, frame);
}

void FrameRows::owe(config::NodeId node, std::int64_t frame) {
  auto& owed = nodes_[node.value].owed;
  owed.insert(std::upper_bound(owed.begin(), owed.end(), frame), frame);
  if (owed.size() > kMaxOwed) owed.pop_front();
}

void FrameRows::heard(config::NodeId node, TimePoint now, bool progress) {
  nodes_[node.value].last_heard = now;
  if (progress) nodes_[node.value].last_progress = now;
}

std::optional<TimePoint> FrameRows::silent_at(config::NodeId node) const {
  const auto& heard = nodes_[node.value].last_heard;
  return heard ? std::optional(*heard + options_.silent_wait) : std::nullopt;
}

std::optional<TimePoint> FrameRows::quiet_at(config::NodeId node) const {
  const auto silent = silent_at(node);
  const auto& progress = nodes_[node.value].last_progress;
  return silent && progress ? std::min(*silent, *progress + options_.stall_wait) : silent;
}

void FrameRows::abandoned(config::NodeId node, std::int64_t frame) { nodes_[node.value].abandoned_from = frame; }
void FrameRows::dropped(config::NodeId node, TimePoint now) { nodes_[node.value].dropped_at = now; }
void FrameRows::readmitted(config::NodeId node) { nodes_[node.value].dropped_at.reset(); }
void FrameRows::given_frame(config::NodeId node, TimePoint now) { nodes_[node.value].last_progress = now; }
void FrameRows::left(config::NodeId node) {
  NodeRows& n = nodes_[node.value];
  // Swaplock off: the waiting rows of its frames lack it, as they would a node that hung.
  for (auto& [frame, p] : pending_) {
    if (options_.swaplock || !n.released_from || frame < *n.released_from) continue;
    if (node.value < p.got.size() && p.got[node.value]) continue;
    auto& late = p.facts.late_nodes;
    if (std::find(late.begin(), late.end(), node) == late.end()) late.push_back(node);
  }
  n = NodeRows{};
}
void FrameRows::done(config::NodeId node) { nodes_[node.value].running = false; }

void FrameRows::take(const std::vector<NodeFrameRecord>& records, config::NodeId from,
                     std::vector<NodeFrameRecord>& frames, std::vector<Event>& events) {
  NodeRows& node = nodes_[from.value];
  for (auto r : records) {
    const auto o = std::find(node.owed.begin(), node.owed.end(), r.frame.value);
    if (o == node.owed.end()) {
      if (!node.bad_record_reported) {
        node.bad_record_reported = true;
        events.push_back(Event{r.frame, from, "bad_record",
                               "a record of frame " + std::to_string(r.frame.value) +
                                   ", which was not released to it or came twice, was ignored "
                                   "(and any more like it)"});
      }
      continue;
    }
    node.owed.erase(o);
    r.node = from;  // a node speaks only for itself
    frames.push_back(r);
    auto it = pending_.find(r.frame.value);
    if (it == pending_.end()) continue;
    auto& p = it->second;
    if (!std::binary_search(p.expected.begin(), p.expected.end(), from)) continue;
    if (p.got.size() <= from.value) p.got.resize(nodes_.size(), false);
    if (!p.got[from.value]) {
      p.got[from.value] = true;
      p.records.push_back(r);
    }
  }
}

bool FrameRows::owes(const NodeRows& n, std::int64_t frame) const {
  return std::binary_search(n.owed.begin(), n.owed.end(), frame);
}

bool FrameRows::will_present(const NodeRows& n, std::int64_t frame) const {
  return !options_.swaplock && n.running && n.released_through && *n.released_through < frame;
}

bool FrameRows::waits_for(config::NodeId id, std::int64_t frame, TimePoint now) const {
  const NodeRows& n = nodes_[id.value];
  // Dropped, owing or not: its late Ready still gets the frame's Swap.
  if (n.dropped_at) return now < *n.dropped_at + options_.dropped_wait;
  // A reconnected process owes nothing.
  if (!owes(n, frame) && !will_present(n, frame)) return false;
  if (n.abandoned_from && frame >= *n.abandoned_from) return false;
  if (const auto quiet = quiet_at(id); !options_.swaplock && quiet && now >= *quiet) return false;
  return true;
}

bool FrameRows::complete(std::int64_t frame, const Pending& p, TimePoint now) const {
  if (options_.swaplock && p.records.size() == p.expected.size()) return true;
  for (std::uint32_t i = 0; i < nodes_.size(); ++i) {
    if (i < p.got.size() && p.got[i]) continue;
    const config::NodeId n{i};
    // Swaplock off, a slower node gets to this frame later: the row waits for it too.
    const bool in_row = std::binary_search(p.expected.begin(), p.expected.end(), n) ||
                        will_present(nodes_[i], frame);
    if (in_row && waits_for(n, frame, now)) return false;
  }
  return true;
}

std::optional<TimePoint> FrameRows::wait_ends(TimePoint now) const {
  if (pending_.empty()) return std::nullopt;
  std::optional<TimePoint> at;
  auto consider = [&](TimePoint t) {
    if (t > now && (!at || t < *at)) at = t;
  };
  for (std::uint32_t i = 0; i < nodes_.size(); ++i) {
    const NodeRows& n = nodes_[i];
    if (n.dropped_at) {
      consider(*n.dropped_at + options_.dropped_wait);
    } else if (!options_.swaplock && (!n.owed.empty() || n.running) && n.last_heard) {
      consider(*quiet_at(config::NodeId{i}));
    }
  }
  return at;
}

void FrameRows::emit(TimePoint now, bool all, std::vector<ClusterFrameRecord>& rows, std::vector<Event>& events) {
  while (!pending_.empty()) {
    auto it = pending_.begin();
    auto& [frame, p] = *it;
    if (!all && pending_.size() <= kMaxPendingRows && !complete(frame, p, now)) break;
    // A frame no node reported on (all left, or the run ended first) has no row.
    if (!p.records.empty()) {
      if (!options_.swaplock) {
        for (std::uint32_t i = 0; i < nodes_.size(); ++i) {
          const NodeRows& n = nodes_[i];
          const bool presented = i < p.got.size() && p.got[i];
          auto& late = p.facts.late_nodes;
          const config::NodeId id{i};
          if (!presented && n.released_from && *n.released_from <= frame &&
              std::find(late.begin(), late.end(), id) == late.end())
            late.push_back(id);
        }
      }
      std::sort(p.records.begin(), p.records.end(),
                [](const NodeFrameRecord& a, const NodeFrameRecord& b) { return a.node < b.node; });
      rows.push_back(compute_cluster_record(FrameNumber{frame}, p.records, p.facts));
      if (!options_.swaplock && rows.back().split && !diverged_reported_) {
        diverged_reported_ = true;
        events.push_back(Event{FrameNumber{frame}, std::nullopt, "frames_diverged",
                               "frame " + std::to_string(frame) +
                                   " was presented on different retraces by different nodes"});
      }
    }
    emitted_through_ = frame;
    pending_.erase(it);
  }
}

}  // namespace wallsync::sync
