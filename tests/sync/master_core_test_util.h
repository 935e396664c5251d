// Shared pieces of the MasterCore tests: times, sent-message filters, a
// started two-node wall.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "sync/genlock_state.h"
#include "sim_test_util.h"
#include "sync/master_core.h"

namespace wallsync::sync::master_core_testing {

inline constexpr config::NodeId kA{0}, kB{1};

inline TimePoint at_us(std::int64_t us) { return from_ns(us * 1000); }

template <typename T>
std::vector<std::pair<config::NodeId, T>> sent(const MasterOutput& out) {
  std::vector<std::pair<config::NodeId, T>> v;
  for (const auto& o : out.send)
    if (const auto* m = std::get_if<T>(&o.message)) v.push_back({o.to, *m});
  return v;
}

inline msg::GenlockReport locked_report() {
  msg::GenlockReport r;
  r.state = static_cast<std::uint8_t>(GenlockState::kLocked);
  r.clock_offset_estimate_ns = 0;
  return r;
}

// Two nodes joined and admitted: frame 0 has been started.
inline MasterCore started_pair(const config::Config& c, MasterOptions o = {}) {
  MasterCore m(c, std::move(o));
  m.on_joined(kA, at_us(0));
  m.on_joined(kB, at_us(0));
  m.on_message(kA, locked_report(), at_us(100));
  const auto out = m.on_message(kB, locked_report(), at_us(200));
  EXPECT_EQ(sent<msg::FrameStart>(out).size(), 2u);
  return m;
}

// A record presented at true time t_present_ns, on the house retrace nearest
// it (as a node names it) of a 60 Hz wall started at time 0.
inline NodeFrameRecord record(std::int64_t frame, std::int64_t t_present_ns) {
  NodeFrameRecord r;
  r.frame = FrameNumber{frame};
  r.retrace = HouseSync::from_refresh(60.0, TimePoint{}).nearest_index(from_ns(t_present_ns));
  r.t_present_true_ns = t_present_ns;
  r.t_swap_received_true_ns = t_present_ns - 10'000'000;
  return r;
}

inline bool has_event(const MasterOutput& out, const char* kind, std::optional<config::NodeId> node) {
  return std::any_of(out.events.begin(), out.events.end(),
                     [&](const Event& e) { return e.kind == kind && e.node == node; });
}

inline std::optional<std::string> status_of(const MasterOutput& out, config::NodeId node) {
  std::optional<std::string> s;
  for (const auto& [n, status] : out.status)
    if (n == node) s = status;
  return s;
}

// Frame 0 released to both; frame 1 is open.
inline MasterCore pair_in_frame1(const config::Config& c) {
  auto m = started_pair(c);
  m.on_message(kA, msg::Ready{FrameNumber{0}, {}}, at_us(1000));
  m.on_message(kB, msg::Ready{FrameNumber{0}, {}}, at_us(1100));
  return m;
}

// One node, swaplock off, locked: FrameStart 0 has gone out.
inline MasterCore free_running_node() {
  auto c = sim::testing::make_config(1, 60.0, 1.0);
  c.sync.swaplock = false;
  MasterCore m(c, {});
  m.on_joined(kA, at_us(0));
  m.on_message(kA, locked_report(), at_us(100));
  return m;
}

}  // namespace wallsync::sync::master_core_testing
