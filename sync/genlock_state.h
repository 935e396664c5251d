// The genlock servo's lock state, shared by the servo, the wire protocol
// (GenlockReport carries it as its integer value) and the reports.
//
// UNLOCKED: no usable measurement yet, or the servo was reset (sanity limit).
// LOCKING:  phase stepped and/or slewing towards the house sync.
// LOCKED:   |phase error| stayed under the lock threshold for several samples;
//           left again only after several samples over a larger threshold
//           (hysteresis), so noise near the threshold does not flap the state.
// Thread safety: plain values.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace wallsync::sync {

enum class GenlockState : std::uint8_t { kUnlocked = 0, kLocking = 1, kLocked = 2 };

// "UNLOCKED", "LOCKING", "LOCKED" (the timing.csv spelling).
constexpr std::string_view to_string(GenlockState s) {
  switch (s) {
    case GenlockState::kUnlocked:
      return "UNLOCKED";
    case GenlockState::kLocking:
      return "LOCKING";
    case GenlockState::kLocked:
      return "LOCKED";
  }
  return "UNLOCKED";
}

// The wire value back to the enum; nullopt for a value no servo produces.
constexpr std::optional<GenlockState> genlock_state_from_wire(std::uint8_t v) {
  if (v > 2) return std::nullopt;
  return static_cast<GenlockState>(v);
}

}  // namespace wallsync::sync
