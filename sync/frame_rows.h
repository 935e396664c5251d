// FrameRows: the master's record bookkeeping, part of MasterCore.
//
// A node's record of frame f rides in its Ready f+1. FrameRows keeps, per
// node, the frames released to it whose record has not come (only those
// count: one record per frame released, so a buggy or hostile peer can neither
// count a frame twice nor invent one), and, per frame, the records a cluster
// row waits for. A row is complete when every node it was released to has
// sent its record, or no longer owes it (it left or reconnected), or is one
// the row stops waiting for (with swaplock off, a node that runs free and has
// not reached the frame yet is waited for as if it owed it):
// - a node the late policy dropped (it often presents the frame late, so the
//   split shows): waited for up to `dropped_wait` after it was dropped;
// - swaplock off, where no barrier drops anyone: a node silent (no message at
//   all) for `silent_wait`, or with no Ready for `stall_wait` (a hung
//   renderer beside a live network thread); a hung node must not hold every
//   later row.
// - swaplock off, a node drained in a frame it may not have presented, once
//   it has answered its drain (abandoned());
// - any node, once kMaxPendingRows rows wait (swaplock off, a node that
//   keeps talking but runs slower falls ever further behind): memory and
//   cluster.csv's delay stay bounded.
// Its record still goes to frames.csv when it comes. Rows come out in frame order.
// Thread safety: none; one owner. Deterministic.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <vector>

#include "config/config.h"
#include "sync/frame_record.h"
#include "sync/protocol.h"
#include "sync/time.h"

namespace wallsync::sync {

struct FrameRowsOptions {
  std::size_t nodes = 0;
  bool swaplock = true;
  Duration dropped_wait{};
  Duration silent_wait{};
  Duration stall_wait{};
};

class FrameRows {
 public:
  // Frames a node may owe its record of at once: one or two in practice; a
  // node that never reports cannot grow it.
  static constexpr std::size_t kMaxOwed = 64;
  // Rows that may wait at once: 17 s at 60 Hz.
  static constexpr std::size_t kMaxPendingRows = 1024;

  explicit FrameRows(FrameRowsOptions options);

  // A frame released to `nodes` (swaplock on); `also` are in its row without
  // owing it (dropped from it). Each of `nodes` owes its record.
  void release(std::int64_t frame, const std::vector<config::NodeId>& nodes,
               const std::vector<config::NodeId>& also, BarrierFacts facts);
  // Swaplock off: `node` was given `frame`, and owes its record.
  void release_one(std::int64_t frame, config::NodeId node);
  // A frame released to one node outside the barrier (a dropped node's late
  // Swap): it owes the record; the frame's row already counts it.
  void owe(config::NodeId node, std::int64_t frame);

  // Any message from it; `progress`: a Ready (stall_wait runs from the
  // later of the last Ready and the last FrameStart given).
  void heard(config::NodeId node, TimePoint now, bool progress);
  void dropped(config::NodeId node, TimePoint now);   // by the late policy
  void readmitted(config::NodeId node);               // after being dropped
  // Swaplock off: sent a FrameStart; its Ready is due from now (a node
  // admitted long before the start must not count as stalled at once).
  void given_frame(config::NodeId node, TimePoint now);
  void left(config::NodeId node);                     // disconnected: owes nothing now
  void done(config::NodeId node);                     // swaplock off: given its last frame
  bool owes_any(config::NodeId node) const { return !nodes_[node.value].owed.empty(); }
  // Swaplock off: the node answered a drain sent while `frame` was in flight,
  // without that frame's record: no row waits for it or later ones (a record
  // of one that still comes counts).
  void abandoned(config::NodeId node, std::int64_t frame);
  // Swaplock off: when the node counts as silent (no message for
  // silent_wait), and when as quiet (silent, or no Ready for stall_wait:
  // rows stop waiting for it); empty: never heard from.
  std::optional<TimePoint> silent_at(config::NodeId node) const;
  std::optional<TimePoint> quiet_at(config::NodeId node) const;

  // Keeps the records `from` owes (into `frames`); the first other one gives
  // one "bad_record" event per connection.
  void take(const std::vector<NodeFrameRecord>& records, config::NodeId from,
            std::vector<NodeFrameRecord>& frames, std::vector<Event>& events);
  // Complete rows, in frame order (every pending row when `all`); a frame no
  // node reported on has none. Swaplock off, the first split row gives the
  // event "frames_diverged", and a row's late_nodes are the nodes running
  // free since before its frame that did not present it (they ran behind
  // when the run ended, or hung): its skew is of the others only.
  void emit(TimePoint now, bool all, std::vector<ClusterFrameRecord>& rows, std::vector<Event>& events);
  // The next time a pending row stops waiting for a node (empty: none).
  std::optional<TimePoint> wait_ends(TimePoint now) const;

 private:
  struct NodeRows {
    std::deque<std::int64_t> owed;  // ascending
    bool bad_record_reported = false;
    std::optional<TimePoint> dropped_at;
    std::optional<TimePoint> last_heard;
    std::optional<TimePoint> last_progress;
    std::optional<std::int64_t> abandoned_from;
    // Swaplock off: it runs free (frames after released_through come to it).
    bool running = false;
    std::optional<std::int64_t> released_from, released_through;
  };
  struct Pending {
    std::vector<config::NodeId> expected;  // ascending
    std::vector<NodeFrameRecord> records;
    std::vector<bool> got;                 // by NodeId: its record is in `records`
    BarrierFacts facts;
  };

  bool owes(const NodeRows& n, std::int64_t frame) const;
  bool will_present(const NodeRows& n, std::int64_t frame) const;
  bool waits_for(config::NodeId n, std::int64_t frame, TimePoint now) const;
  bool complete(std::int64_t frame, const Pending& p, TimePoint now) const;

  FrameRowsOptions options_;
  std::vector<NodeRows> nodes_;
  std::map<std::int64_t, Pending> pending_;
  bool diverged_reported_ = false;
  std::optional<std::int64_t> emitted_through_;  // rows of frames up to it are out
};

}  // namespace wallsync::sync
