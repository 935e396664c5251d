// Swap barrier (swaplock), master side: who must be ready before a frame swaps.
//
// Per frame the barrier is opened, collects one Ready per member, and releases
// when every member is in. A member that has not arrived when the timeout
// (counted from open) expires is handled by the late-node policy: kDrop
// releases without it and removes it from the membership; kWait reports it
// late once and keeps waiting; kStop ends the run. A member that disconnects
// is removed at once, which may release the open frame. Admissions take effect
// at the next open (a frame boundary), never in the middle of a frame.
// The barrier knows nothing about retraces or messages: MasterCore turns a
// release into Swap messages with a target retrace.
// BarrierTree is the hierarchical variant's shape: members are the vertices of
// a k-ary tree rooted at the master; a vertex forwards its subtree's readiness
// upward once the whole subtree is in (or its relay timeout passes), and the
// release travels down the same edges. The simulator routes Ready/Swap along it.
// Invariants: a node is a member at most once; arrived ⊆ members; lists are in
// ascending NodeId order (deterministic output).
// Thread safety: none; one owner (the master's event loop or the simulator).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "config/config.h"
#include "sync/time.h"

namespace wallsync::sync {

struct BarrierStep {
  enum class Kind {
    kPending,   // nothing to do yet
    kReleased,  // swap now: `arrived` are the nodes to send Swap to
    kLate,      // kWait policy: `late` missed the timeout; still waiting
    kStopped,   // kStop policy: `late` missed the timeout; the run ends
  };
  Kind kind = Kind::kPending;
  FrameNumber frame;
  std::vector<config::NodeId> arrived;  // ascending
  std::vector<config::NodeId> late;     // ascending; under kDrop these were removed
  std::optional<TimePoint> last_arrival;  // time of the last counted Ready
  bool timed_out = false;
  // Released by the Ready it last waited for (not by a timeout or a member
  // leaving): only such a release has a barrier latency.
  bool by_ready = false;
  std::uint32_t nodes_in_barrier = 0;   // members when the frame opened (or when it released)
};

class SwapBarrier {
 public:
  // Requires: timeout > 0.
  SwapBarrier(config::LatePolicy policy, Duration timeout);

  // The node joins at the next open(); no effect if already a member.
  void admit(config::NodeId node);
  // Leaves at once (disconnect, or dropped by the owner). Releases the open
  // frame when it was the last one missing.
  BarrierStep remove(config::NodeId node, TimePoint now);

  // Requires: !is_open(). The deadline is now + timeout.
  void open(FrameNumber frame, TimePoint now);
  // A Ready. Ignored (kPending) when no frame is open, the frame is not the
  // open one, the node is not a member, or it already arrived.
  BarrierStep arrive(config::NodeId node, FrameNumber frame, TimePoint now);
  // Applies the timeout when now >= deadline().
  BarrierStep poll(TimePoint now);

  bool is_open() const { return open_; }
  FrameNumber frame() const { return frame_; }
  // Empty when closed, or under kWait/kStop after the late report.
  std::optional<TimePoint> deadline() const;
  bool is_member(config::NodeId node) const;
  bool has_arrived(config::NodeId node) const;
  std::vector<config::NodeId> members() const;  // current, ascending
  std::size_t member_count() const;
  std::size_t arrived_count() const { return arrived_count_; }
  config::LatePolicy policy() const { return policy_; }
  Duration timeout() const { return timeout_; }

 private:
  enum class Slot : std::uint8_t { kNone, kPendingAdmit, kMember };
  void ensure(config::NodeId node);
  BarrierStep release(TimePoint now, bool timed_out, std::vector<config::NodeId> late);
  BarrierStep maybe_release(TimePoint now);

  config::LatePolicy policy_;
  Duration timeout_;
  std::vector<Slot> slots_;       // indexed by NodeId
  std::vector<bool> arrived_;     // indexed by NodeId; valid while open
  std::size_t members_ = 0;
  std::size_t arrived_count_ = 0;
  bool open_ = false;
  bool late_reported_ = false;
  FrameNumber frame_;
  TimePoint opened_at_{};
  std::optional<TimePoint> last_arrival_;
  std::uint32_t opened_with_ = 0;
};

// Shape of the hierarchical barrier over `count` members in a fixed order
// (index 0 .. count-1, e.g. ascending NodeId). Index i's parent is (i-1)/fanout
// for i > 0; index 0's parent is the master. Pure arithmetic, no state.
class BarrierTree {
 public:
  // Requires: fanout >= 2.
  BarrierTree(std::size_t count, std::size_t fanout);

  std::size_t count() const { return count_; }
  std::size_t fanout() const { return fanout_; }
  // Empty for the root (its parent is the master).
  std::optional<std::size_t> parent(std::size_t index) const;
  std::vector<std::size_t> children(std::size_t index) const;
  // Members in the subtree rooted at index, itself included.
  std::size_t subtree_size(std::size_t index) const;
  // Edges from index up to the master (root: 1).
  std::size_t depth(std::size_t index) const;
  std::size_t height() const;  // max depth over members (0 when empty)

 private:
  std::size_t count_;
  std::size_t fanout_;
};

}  // namespace wallsync::sync
