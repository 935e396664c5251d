#include "sync/frame_record.h"

#include <algorithm>
#include <limits>

namespace wallsync::sync {
namespace {

// b - a in µs; exact for any int64 pair, so a record with wild times cannot overflow it.
double difference_us(std::int64_t a, std::int64_t b) {
  const bool negative = b < a;
  const std::uint64_t magnitude = negative ? static_cast<std::uint64_t>(a) - static_cast<std::uint64_t>(b)
                                           : static_cast<std::uint64_t>(b) - static_cast<std::uint64_t>(a);
  const double us = static_cast<double>(magnitude) * 1e-3;
  return negative ? -us : us;
}

}  // namespace

TimingRecord timing_record(config::NodeId node, std::int64_t t_local_ns, std::int64_t offset_estimate_ns,
                           GenlockState state, std::optional<TimePoint> t_true, TimePoint received,
                           const HouseSync& house) {
  TimingRecord t;
  t.node = node;
  t.genlock_state = state;
  const TimePoint run_start = house.time_of(0);  // house retrace 0 is run time 0
  if (t_true) {
    t.t_s = static_cast<double>(to_ns(*t_true - run_start)) * 1e-9;
    t.clock_offset_error_us = static_cast<double>(t_local_ns + offset_estimate_ns - to_ns(*t_true)) * 1e-3;
    t.genlock_phase_error_us = to_us(house.phase_of(*t_true));
  } else {
    t.t_s = static_cast<double>(to_ns(received - run_start)) * 1e-9;
    t.clock_offset_error_us = std::numeric_limits<double>::quiet_NaN();
    t.genlock_phase_error_us = std::numeric_limits<double>::quiet_NaN();
  }
  return t;
}

ClusterFrameRecord compute_cluster_record(FrameNumber frame,
                                          std::span<const NodeFrameRecord> records,
                                          const BarrierFacts& barrier) {
  ClusterFrameRecord out;
  out.frame = frame;
  out.nodes_in_barrier = barrier.nodes_in_barrier;
  out.late_nodes = barrier.late_nodes;
  std::sort(out.late_nodes.begin(), out.late_nodes.end());
  out.nodes_presented = static_cast<std::uint32_t>(records.size());
  if (records.empty()) return out;

  auto [lo, hi] = std::minmax_element(records.begin(), records.end(), [](const auto& a, const auto& b) {
    return a.t_present_true_ns < b.t_present_true_ns;
  });
  out.swap_skew_us = difference_us(lo->t_present_true_ns, hi->t_present_true_ns);
  auto [rlo, rhi] = std::minmax_element(records.begin(), records.end(), [](const auto& a, const auto& b) {
    return a.retrace < b.retrace;
  });
  out.split = rlo->retrace != rhi->retrace;

  if (barrier.last_ready_true_ns) {
    // Released by the last Ready: every node whose record the row holds got that Swap.
    auto last_swap =
        std::max_element(records.begin(), records.end(), [](const auto& a, const auto& b) {
          return a.t_swap_received_true_ns < b.t_swap_received_true_ns;
        });
    out.barrier_latency_us =
        difference_us(*barrier.last_ready_true_ns, last_swap->t_swap_received_true_ns);
  }
  return out;
}

}  // namespace wallsync::sync
