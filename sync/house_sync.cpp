#include "sync/house_sync.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace wallsync::sync {
namespace {

__extension__ typedef __int128 Wide;
constexpr Wide kFsPerNs = 1'000'000;

// Floor division for a positive divisor.
Wide floor_div(Wide a, Wide b) {
  Wide q = a / b;
  if ((a % b != 0) && (a < 0)) --q;
  return q;
}

}  // namespace

HouseSync HouseSync::from_refresh(double refresh_hz, TimePoint epoch) {
  if (!(refresh_hz > 0.0) || !std::isfinite(refresh_hz)) {
    std::fprintf(stderr, "wallsync: bug: HouseSync refresh %g\n", refresh_hz);
    std::abort();
  }
  HouseSync h;
  h.epoch_ns = to_ns(epoch);
  h.period_fs = static_cast<std::int64_t>(std::llround(1e15 / refresh_hz));
  if (h.period_fs <= 0) h.period_fs = 1;
  return h;
}

Duration HouseSync::period() const {
  return Duration(static_cast<std::int64_t>((period_fs + kFsPerNs / 2) / kFsPerNs));
}

TimePoint HouseSync::time_of(std::int64_t index) const {
  // The floor of the exact femtosecond time, as RetraceClock does.
  const Wide fs = static_cast<Wide>(index) * period_fs;
  const Wide ns = floor_div(fs, kFsPerNs);
  return from_ns(epoch_ns + static_cast<std::int64_t>(ns));
}

std::int64_t HouseSync::index_at_or_after(TimePoint t) const {
  const Wide rel_fs = (static_cast<Wide>(to_ns(t)) - epoch_ns) * kFsPerNs;
  // First guess from the exact fs arithmetic, then settle on the rounded ns times.
  auto k = static_cast<std::int64_t>(floor_div(rel_fs, period_fs));
  while (time_of(k) < t) ++k;
  while (time_of(k - 1) >= t) --k;
  return k;
}

std::int64_t HouseSync::nearest_index(TimePoint t) const {
  const std::int64_t after = index_at_or_after(t);
  const Duration to_after = time_of(after) - t;
  const Duration to_before = t - time_of(after - 1);
  return to_before < to_after ? after - 1 : after;
}

Duration HouseSync::phase_of(TimePoint t) const { return t - time_of(nearest_index(t)); }

}  // namespace wallsync::sync
