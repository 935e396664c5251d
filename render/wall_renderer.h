// Renders the tiles one node drives (or the whole wall canvas) with the pass
// graph, into double-buffered (or quad-buffered stereo) framebuffers.
//
// A WallRenderer owns its GL context (headless EGL, or GLFW windows, one per
// tile), the scene's GPU copy, a PassGraph (clear → surface →
// mirror_surface by default; later passes insert themselves) and one
// SwapChain per tile. render() draws every tile and eye of one frame into the
// back buffers and reports per-pass GPU times; swap() makes them the front
// buffers, which is what read_front() (the simulated scan-out) returns, and
// in window mode blits each front buffer to its window. render_canvas()
// draws the full-wall reference: planar grid walls from the single full-wall
// frustum; explicit-corner (e.g. CAVE) walls, which have no single frustum,
// by drawing each tile's own frustum into that tile's rectangle of one
// canvas-sized framebuffer.
// Every public method makes the renderer's context current first.
// Thread safety: one thread calls all methods (GL and GLFW rules).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "config/config.h"
#include "config/result.h"
#include "render/framebuffer.h"
#include "render/gl_context.h"
#include "render/gpu_timer.h"
#include "render/image.h"
#include "render/pass_graph.h"
#include "render/scene.h"
#include "render/scene_gpu.h"
#include "render/stencil_pipeline.h"
#include "render/window_context.h"

namespace wallsync::render {

struct WallRendererOptions {
  config::ContextKind context = config::ContextKind::kHeadless;
  bool with_ids = false;          // add the primitive-ID attachment to every buffer
  bool capture_windows = false;   // window mode: keep a read-back of each presented window
  bool serialize_passes = false;  // glFinish around each pass: exact per-pass GPU times (gpu_timer.h)
  // Without it, the default graph has no shadows and no reflections: mirrors
  // are plain surfaces whatever mirror_depth says.
  bool stencil_passes = false;    // draw with the stencil pipeline (stencil_pipeline.h) as the pass graph
};

// What one view (tile × eye) did in a frame: the node's per-pass records.
struct ViewRecord {
  std::string view;    // tile name, or "full"
  int eye = 0;         // 0: left (or mono), 1: right
  int instances_drawn = 0;
  std::vector<std::string> passes;  // the passes that ran, in order
};

struct FrameTiming {
  double ms_render = 0.0;  // CPU time of render(), GPU wait included
  double ms_gpu = 0.0;     // sum of the passes' GPU times
  std::vector<GpuTime> passes;
  std::vector<ViewRecord> views;
  // With options.stencil_passes: per view and light, z-pass or z-fail and the
  // volume pass's samples passed next to the pixels the light shaded.
  std::vector<LightPassRecord> lights;
};

// Called after each pass of each view (tests use it to look at buffers mid-frame).
using PassObserver = std::function<void(const ViewRecord& view, const std::string& pass)>;

class WallRenderer {
 public:
  // `tiles`: the tiles to draw (every tile of the wall when empty).
  static Result<std::unique_ptr<WallRenderer>> create(const config::Config& config, Scene scene,
                                                      std::vector<config::TileId> tiles,
                                                      const WallRendererOptions& options = {});
  ~WallRenderer();
  WallRenderer(const WallRenderer&) = delete;
  WallRenderer& operator=(const WallRenderer&) = delete;

  // Draws one frame into the back buffers of every tile and eye.
  Result<FrameTiming> render(double scene_time_s, const glm::dvec3& head_offset_m = glm::dvec3(0.0));
  // Back buffers become front buffers (window mode: presented to the windows).
  void swap() {
    exchange();
    present_windows();
  }
  // The two halves of swap(): the buffer exchange, and showing the fronts in
  // the windows (no-op without windows).
  void exchange();
  void present_windows();

  std::size_t tile_count() const { return tiles_.size(); }
  config::TileId tile_id(std::size_t index) const { return tiles_.at(index).id; }
  const std::string& tile_name(std::size_t index) const { return tiles_.at(index).name; }
  int eye_count() const { return stereo_ ? 2 : 1; }
  // Read-backs; eye 0 is left (or mono), 1 right.
  Image read_front(std::size_t tile, int eye = 0);
  Image read_back(std::size_t tile, int eye = 0);
  std::vector<std::uint32_t> read_front_ids(std::size_t tile, int eye = 0);
  // Window mode with capture_windows: what the last swap() put in the window.
  const Image& window_image(std::size_t tile) const { return window_images_.at(tile); }

  // The full-wall reference image for `eye` (kCenter for mono), not double-buffered.
  Result<Image> render_canvas(double scene_time_s, config::Eye eye = config::Eye::kCenter,
                              FrameTiming* timing = nullptr, std::vector<std::uint32_t>* ids = nullptr);

  void set_pass_observer(PassObserver observer) { observer_ = std::move(observer); }
  // The graph passes come from; add or replace passes before rendering.
  PassGraph& pass_graph() { return graph_; }
  const Scene& scene() const { return scene_; }
  // With options.stencil_passes: the pipeline behind the pass graph (its
  // per-light records and captures); null otherwise.
  StencilPipeline* stencil_pipeline() { return stencil_.get(); }
  GlContext& context() { return *context_; }

 private:
  struct TileTarget {
    config::TileId id;
    std::string name;
    SwapChain chain;
  };
  WallRenderer() = default;
  // Runs the planned passes of one view into `target`.
  void draw_view(const FrameState& frame, const ViewSetup& setup, int eye, const Framebuffer& target,
                 FrameTiming& timing);

  config::Config config_;
  WallRendererOptions options_;
  bool stereo_ = false;
  std::unique_ptr<GlContext> context_;
  WindowContext* windows_ = nullptr;  // context_ when in window mode
  Scene scene_;
  SceneGpu gpu_;
  std::unique_ptr<StencilPipeline> stencil_;  // the graph's passes call into it
  PassGraph graph_;
  GpuTimer timer_;
  std::vector<TileTarget> tiles_;
  std::vector<Image> window_images_;
  PassObserver observer_;
};

}  // namespace wallsync::render
