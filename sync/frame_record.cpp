#include "sync/frame_record.h"

#include <algorithm>

namespace wallsync::sync {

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
  out.swap_skew_us = static_cast<double>(hi->t_present_true_ns - lo->t_present_true_ns) * 1e-3;
  auto [rlo, rhi] = std::minmax_element(records.begin(), records.end(), [](const auto& a, const auto& b) {
    return a.retrace < b.retrace;
  });
  out.split = rlo->retrace != rhi->retrace;

  if (barrier.last_ready_true_ns) {
    auto last_swap = std::max_element(records.begin(), records.end(), [](const auto& a, const auto& b) {
      return a.t_swap_received_true_ns < b.t_swap_received_true_ns;
    });
    out.barrier_latency_us =
        static_cast<double>(last_swap->t_swap_received_true_ns - *barrier.last_ready_true_ns) * 1e-3;
  }
  return out;
}

}  // namespace wallsync::sync
