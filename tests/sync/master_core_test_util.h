// Shared pieces of the MasterCore tests: times, sent-message filters, a
// started two-node wall.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <utility>
#include <variant>
#include <vector>

#include "sync/genlock_state.h"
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

}  // namespace wallsync::sync::master_core_testing
