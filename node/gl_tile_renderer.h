// The GL TileRenderer: render/'s WallRenderer behind the node's narrow
// rendering interface (tile_renderer.h), for `render = "gl"` configs.
//
// It draws every tile (and eye) the node drives, then waits out the node's
// simulated render cost (render_ms ± render_jitter_ms, as the null renderer
// does, added to the real work), reports CPU time plus that wait as
// ms_render, the sum of the passes' GPU times as ms_gpu (passes serialised,
// see render/gpu_timer.h), and each pass that ran (per tile; right-eye
// passes carry a ".right" suffix). When
// the config's render.save_every_frames is N > 0, display() saves the front
// buffers of every Nth frame as PNGs: <save_dir>/frames/<tile>.<frame>.png
// for the last kKeptSaves saves (<tile>.right.<frame>.png for the right eye
// in stereo), and the newest again as <save_dir>/<tile>.png (a hard link).
// Nodes that ran apart (one dropped) end on different frames: the launcher
// stitches the newest frame every tile kept into wall.png. create() removes
// the node's saves in frames/ that an earlier process left. With a passes_csv path it
// appends the node's per-pass records there, one row per pass that ran:
// `frame,tile,pass,ms_gpu` (flushed every 60 frames and at destruction).
// Thread safety: create it on the thread that will call render(), swap() and display()
// (GL contexts belong to that thread); one thread only.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <fstream>
#include <memory>
#include <string>

#include "config/config.h"
#include "config/result.h"
#include "node/tile_renderer.h"
#include "render/wall_renderer.h"

namespace wallsync::node {

struct GlTileRendererOptions {
  std::string save_dir;    // empty: <config.report.out_dir>/tiles
  std::string passes_csv;  // empty: no per-pass records file
  const std::atomic<bool>* cancel = nullptr;  // ends the simulated render cost's wait early
};

class GlTileRenderer final : public TileRenderer {
 public:
  static constexpr std::size_t kKeptSaves = 4;

  // Builds the config's scene and a GL context (headless or windows, from
  // render.context). Errors: bad scene input (kInvalidInput), no GL (kUnavailable).
  static Result<std::unique_ptr<GlTileRenderer>> create(const config::Config& config, config::NodeId node,
                                                        const GlTileRendererOptions& options = {});

  Result<RenderTiming> render(const FrameInput& in) override;
  void swap() override;
  void display() override;

  render::WallRenderer& wall_renderer() { return *renderer_; }
  const std::string& save_dir() const { return save_dir_; }

 private:
  GlTileRenderer() = default;
  void forget_old_saves() const;
  std::unique_ptr<render::WallRenderer> renderer_;
  std::string save_dir_;
  int save_every_frames_ = 0;
  config::NodeConfig node_;                    // its simulated render cost
  const std::atomic<bool>* cancel_ = nullptr;
  std::int64_t back_frame_ = -1;   // frame number drawn into the back buffers
  std::int64_t front_frame_ = -1;  // the one handed over last
  std::deque<std::int64_t> saved_frames_;  // in frames/, oldest first
  std::ofstream passes_;          // per-pass records, when asked for
};

// The factory the node process takes (node_process.h), as a plain function.
Result<std::unique_ptr<TileRenderer>> make_gl_tile_renderer(const config::Config& config, config::NodeId node,
                                                            const GlTileRendererOptions& options = {});

}  // namespace wallsync::node
