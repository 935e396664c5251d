#include "node/null_tile_renderer.h"

#include <algorithm>
#include <cmath>

#include "node/precise_wait.h"
#include "node/system_clock.h"

namespace wallsync::node {
namespace {

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const char c : s) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ull;
  }
  return h;
}

// splitmix64's finaliser: a well-mixed 64-bit value from any input.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

}  // namespace

NullTileRenderer::NullTileRenderer(const config::Config& config, config::NodeId self,
                                   const std::atomic<bool>* cancel)
    : node_(config.node(self)), cancel_(cancel) {
  for (const config::TileId t : node_.tiles) tiles_.push_back(config.tile(t).name);
}

double NullTileRenderer::cost_ms(const config::NodeConfig& node, std::int64_t frame) {
  const std::uint64_t h = mix(fnv1a(node.name) ^ mix(static_cast<std::uint64_t>(frame)));
  // 53 random bits -> [0, 1) -> [-1, 1).
  const double u = static_cast<double>(h >> 11) * 0x1.0p-53 * 2.0 - 1.0;
  return std::max(0.0, node.render_ms + node.render_jitter_ms * u);
}

Result<RenderTiming> NullTileRenderer::render(const FrameInput& in) {
  const sync::TimePoint start = SystemClock::read();
  const auto cost =
      sync::Duration(static_cast<std::int64_t>(std::llround(cost_ms(node_, in.frame) * 1e6)));
  // The cost stands in for GPU work, which a busy CPU does not delay.
  PreciseWaitOptions wait;
  wait.cancel = cancel_;
  wait.realtime = true;
  const WaitResult woke = wait_until(start + cost, wait);
  RenderTiming timing;
  timing.ms_render = sync::to_ms(woke.woke - start);
  for (const std::string& tile : tiles_)
    timing.passes.push_back(PassTiming{"simulated", tile, 0.0});
  back_ = in.frame;
  return timing;
}

// The old front becomes the new back buffer; its contents are stale until the next render.
void NullTileRenderer::swap() {
  front_ = back_;
  back_.reset();
}

}  // namespace wallsync::node
