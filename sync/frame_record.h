// Per-frame statistics as plain records (STYLE.md point 9).
//
// Nodes fill one NodeFrameRecord per presented frame and ship it to the master
// inside Ready; the master derives one ClusterFrameRecord per frame with
// compute_cluster_record, a pure function of the nodes' records and the
// barrier's facts. Reports (master/report_writer.h) are pure functions of
// these records. Field names follow DESIGN.md's report contract.
// Units are in the names: `_ns` int64 nanoseconds, `_ms`/`ms_` and `_us`
// doubles. A metric that does not apply to a frame (ms_between_presents of a
// node's first frame) is NaN; writers print an empty cell and statistics skip it.
// Thread safety: plain values.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "config/config.h"
#include "sync/genlock_state.h"
#include "sync/house_sync.h"
#include "sync/time.h"

namespace wallsync::sync {

struct NodeFrameRecord {
  config::NodeId node;
  FrameNumber frame;
  std::int64_t retrace = 0;               // house-sync retrace index it presented on
  std::int64_t t_present_ns = 0;          // on the node's local (simulated PC) clock
  std::int64_t t_present_true_ns = 0;     // on true/run time (known simulated clock)
  double ms_render = 0.0;                 // CPU side of drawing the frame
  double ms_gpu = 0.0;                    // GPU side (0 with the null renderer)
  double ms_barrier_wait = 0.0;           // Ready sent -> Swap received
  double ms_vsync_wait = 0.0;             // Swap received -> presented on the retrace
  double ms_between_presents = 0.0;       // previous present on this node -> this one
  double ms_until_displayed = 0.0;        // FrameStart received -> presented
  std::int64_t missed_retraces = 0;       // retraces later than the target it presented on
  double wake_error_us = 0.0;             // actual wake-up minus requested (late > 0)
  std::int64_t t_swap_received_true_ns = 0;  // when Swap arrived, true time

  friend bool operator==(const NodeFrameRecord&, const NodeFrameRecord&) = default;
};

// What the master's swap barrier knows about one frame, beside the nodes' records.
struct BarrierFacts {
  // True time the last Ready of the frame arrived at the master; empty when the
  // frame had no barrier (swaplock off) or was released by no Ready (at the
  // barrier timeout, or by a member leaving: then a node dropped from the
  // frame may bring the record of its late Swap, which is no barrier's).
  std::optional<std::int64_t> last_ready_true_ns;
  std::uint32_t nodes_in_barrier = 0;
  // Missed the barrier timeout this frame; swaplock off: ran free since before
  // it but its record is not in the row (FrameRows::emit).
  std::vector<config::NodeId> late_nodes;
};

struct ClusterFrameRecord {
  FrameNumber frame;
  double swap_skew_us = 0.0;  // max - min of t_present_true_ns over the nodes
  bool split = false;         // the nodes presented it on different retraces
  // Last Ready at the master -> last node sent Swap at the release receiving
  // it (true time); empty without a barrier or without such a node's record.
  std::optional<double> barrier_latency_us;
  std::uint32_t nodes_in_barrier = 0;
  std::vector<config::NodeId> late_nodes;
  std::uint32_t nodes_presented = 0;  // records the cluster record was made from

  friend bool operator==(const ClusterFrameRecord&, const ClusterFrameRecord&) = default;
};

// One row of timing.csv: a node's errors against run time, about once a second.
struct TimingRecord {
  config::NodeId node;
  double t_s = 0.0;                    // run time, seconds
  double clock_offset_error_us = 0.0;  // estimated minus true offset to master time
  double genlock_phase_error_us = 0.0; // node retrace minus house retrace, true time
  GenlockState genlock_state = GenlockState::kUnlocked;

  friend bool operator==(const TimingRecord&, const TimingRecord&) = default;
};

// The timing.csv row of a GenlockReport (sync/protocol.h) received at master
// time `received`. With `t_true`, the report's retrace on the node's known
// clock, its errors are the true ones; without, NaN and t_s is the receive time.
TimingRecord timing_record(config::NodeId node, std::int64_t t_local_ns, std::int64_t offset_estimate_ns,
                           GenlockState state, std::optional<TimePoint> t_true, TimePoint received,
                           const HouseSync& house);

// Something that happened to a node or to the run: kind is one of
// "dropped", "rejoined", "late", "stopped", "crashed", "restarted", "clock_step", ...
struct Event {
  FrameNumber frame;
  std::optional<config::NodeId> node;  // empty for events of the whole run
  std::string kind;
  std::string detail;

  friend bool operator==(const Event&, const Event&) = default;
};

// Requires: every record is of `frame` and there is at most one per node.
// swap_skew_us is 0 and split false with fewer than two records.
ClusterFrameRecord compute_cluster_record(FrameNumber frame,
                                          std::span<const NodeFrameRecord> records,
                                          const BarrierFacts& barrier);

}  // namespace wallsync::sync
