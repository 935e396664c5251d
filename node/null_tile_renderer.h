// The null renderer: no pixels, only the simulated render cost of the config.
//
// render() takes the node's render_ms ± render_jitter_ms (NodeConfig): the
// cost of frame f is render_ms + render_jitter_ms·u with u uniform in [−1, 1]
// drawn from a hash of (node name, f), clamped at 0, so the same node and
// frame cost the same in every run and in every process. The cost is spent
// sleeping until an absolute deadline (precise_wait.h), not spinning, so many
// node processes can share a small machine. swap() moves the rendered frame to
// the front; front_frame() says which frame a display would scan out.
// Thread safety: one thread calls all methods (TileRenderer's rule); the
// cancel flag may be set from another thread and ends a render early.
#pragma once

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "config/config.h"
#include "node/tile_renderer.h"

namespace wallsync::node {

class NullTileRenderer final : public TileRenderer {
 public:
  // Requires: self indexes config.nodes. `cancel` (optional) outlives this.
  NullTileRenderer(const config::Config& config, config::NodeId self,
                   const std::atomic<bool>* cancel = nullptr);

  // The simulated cost of `frame` on `node`, in ms (pure, deterministic).
  static double cost_ms(const config::NodeConfig& node, std::int64_t frame);

  Result<RenderTiming> render(const FrameInput& in) override;
  void swap() override;

  std::optional<std::int64_t> front_frame() const { return front_; }
  std::optional<std::int64_t> back_frame() const { return back_; }

 private:
  config::NodeConfig node_;
  std::vector<std::string> tiles_;
  const std::atomic<bool>* cancel_;
  std::optional<std::int64_t> back_;
  std::optional<std::int64_t> front_;
};

}  // namespace wallsync::node
