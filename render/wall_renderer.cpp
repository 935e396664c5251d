#include "render/wall_renderer.h"

#include <chrono>
#include <cstdio>
#include <utility>

#include "render/egl_context.h"
#include "render/shading_pass.h"
#include "render/stencil_pipeline.h"
#include "render/view_setup.h"

namespace wallsync::render {
namespace {

config::Eye eye_of(bool stereo, int eye) {
  if (!stereo) return config::Eye::kCenter;
  return eye == 0 ? config::Eye::kLeft : config::Eye::kRight;
}

}  // namespace

Result<std::unique_ptr<WallRenderer>> WallRenderer::create(const config::Config& config, Scene scene,
                                                           std::vector<config::TileId> tiles,
                                                           const WallRendererOptions& options) {
  if (tiles.empty()) {
    for (std::uint32_t i = 0; i < config.wall.tiles.size(); ++i) tiles.push_back(config::TileId{i});
  }
  std::unique_ptr<WallRenderer> r(new WallRenderer());
  r->config_ = config;
  r->options_ = options;
  r->stereo_ = config.display.stereo == config::StereoMode::kQuad;
  const int w = static_cast<int>(config.display.width_px);
  const int h = static_cast<int>(config.display.height_px);
  if (options.context == config::ContextKind::kWindow) {
    Result<std::vector<WindowDesc>> descs = window_descs(config, tiles);
    if (!descs) return descs.error();
    Result<std::unique_ptr<WindowContext>> wc = WindowContext::create(*descs);
    if (!wc) return wc.error();
    r->windows_ = wc->get();
    r->context_ = std::move(wc).value();
  } else {
    Result<std::unique_ptr<EglContext>> ec = EglContext::create();
    if (!ec) return ec.error();
    r->context_ = std::move(ec).value();
  }
  r->scene_ = std::move(scene);
  Result<SceneGpu> gpu = SceneGpu::create(r->scene_);
  if (!gpu) return gpu.error();
  r->gpu_ = std::move(gpu).value();
  r->graph_ = make_default_pass_graph();
  if (options.stencil_passes) {
    Result<std::unique_ptr<StencilPipeline>> stencil = StencilPipeline::create(r->scene_);
    if (!stencil) return stencil.error();
    r->stencil_ = std::move(stencil).value();
    r->graph_ = r->stencil_->graph();
  }
  r->timer_.set_serialize(options.serialize_passes);
  if (const int limit = max_framebuffer_size(); w > limit || h > limit)
    return make_error(ErrorCode::kUnavailable,
                      "tile of " + std::to_string(w) + "x" + std::to_string(h) +
                          " pixels is larger than this GL's framebuffer limit of " +
                          std::to_string(limit));
  for (const config::TileId id : tiles) {
    r->tiles_.push_back({id, config.tile(id).name, SwapChain({w, h, options.with_ids}, r->stereo_)});
  }
  r->window_images_.resize(r->tiles_.size());
  return Result<std::unique_ptr<WallRenderer>>(std::move(r));
}

WallRenderer::~WallRenderer() {
  // GL objects must die while their context is current, before the context.
  if (context_) context_->make_current();
  tiles_.clear();
  graph_ = PassGraph();
  stencil_.reset();
  gpu_ = SceneGpu();
}

void WallRenderer::draw_view(const FrameState& frame, const ViewSetup& setup, int eye,
                             const Framebuffer& target, FrameTiming& timing) {
  const ViewState view = make_view_state(frame, setup);
  const PassContext ctx{frame, view, target, gpu_};
  ViewRecord record{setup.name, eye, view.instances_visible, {}};
  for (const PassDecl* pass : graph_.plan(ctx)) {
    timer_.begin(pass->name, setup.name, eye);
    pass->run(ctx);
    timer_.end();
    record.passes.push_back(pass->name);
    if (observer_) observer_(record, pass->name);
  }
  timing.views.push_back(std::move(record));
}

Result<FrameTiming> WallRenderer::render(double scene_time_s, const glm::dvec3& head_offset_m) {
  const auto t0 = std::chrono::steady_clock::now();
  context_->make_current();
  if (head_offset_m != glm::dvec3(0.0)) {
    if (Status s = config::validate_views(config_, head_offset_m); !s) return s.error();
  }
  FrameTiming timing;
  const FrameState frame = make_frame_state(scene_, scene_time_s);
  for (TileTarget& t : tiles_) {
    for (int e = 0; e < eye_count(); ++e) {
      const ViewSetup setup = tile_view_setup(config_, t.id, eye_of(stereo_, e), head_offset_m);
      draw_view(frame, setup, e, t.chain.back(e), timing);
    }
  }
  timing.passes = timer_.collect();  // waits for the GPU: the frame is complete
  for (const GpuTime& p : timing.passes) timing.ms_gpu += p.ms_gpu;
  if (stencil_) timing.lights = stencil_->take_records();
  if (const GLenum err = glGetError(); err != GL_NO_ERROR) {
    char code[16];
    std::snprintf(code, sizeof code, "0x%04x", err);
    return make_error(ErrorCode::kUnavailable, std::string("OpenGL error ") + code + " while rendering");
  }
  timing.ms_render = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return timing;
}

void WallRenderer::exchange() {
  context_->make_current();
  for (TileTarget& t : tiles_) t.chain.swap();
}

void WallRenderer::present_windows() {
  if (windows_ == nullptr) return;
  context_->make_current();
  // A window shows the left eye: GLFW has no portable quad-buffered window.
  for (std::size_t i = 0; i < tiles_.size(); ++i) {
    const Framebuffer& front = tiles_[i].chain.front(0);
    windows_->present(i, front.color_texture(), front.width(), front.height(),
                      options_.capture_windows ? &window_images_[i] : nullptr);
  }
}

Image WallRenderer::read_front(std::size_t tile, int eye) {
  context_->make_current();
  return tiles_.at(tile).chain.front(eye).read_color();
}

Image WallRenderer::read_back(std::size_t tile, int eye) {
  context_->make_current();
  return tiles_.at(tile).chain.back(eye).read_color();
}

std::vector<std::uint32_t> WallRenderer::read_front_ids(std::size_t tile, int eye) {
  context_->make_current();
  return tiles_.at(tile).chain.front(eye).read_ids();
}

Result<Image> WallRenderer::render_canvas(double scene_time_s, config::Eye eye, FrameTiming* timing,
                                          std::vector<std::uint32_t>* ids) {
  context_->make_current();
  const int cw = static_cast<int>(config_.wall.canvas_width_px);
  const int ch = static_cast<int>(config_.wall.canvas_height_px);
  if (cw <= 0 || ch <= 0) return make_error(ErrorCode::kInvalidInput, "wall canvas has no pixels");
  if (const int limit = max_framebuffer_size(); cw > limit || ch > limit)
    return make_error(ErrorCode::kUnavailable,
                      "wall canvas of " + std::to_string(cw) + "x" + std::to_string(ch) +
                          " pixels is larger than this GL's framebuffer limit of " +
                          std::to_string(limit) + "; render it tile by tile and stitch");
  Framebuffer canvas({cw, ch, ids != nullptr || options_.with_ids});
  // Bezel gaps (explicit walls) stay black.
  canvas.bind();
  glDisable(GL_SCISSOR_TEST);
  const GLfloat black[4] = {0, 0, 0, 1};
  glClearBufferfv(GL_COLOR, 0, black);
  FrameTiming local;
  const FrameState frame = make_frame_state(scene_, scene_time_s);
  const int eye_index = eye == config::Eye::kRight ? 1 : 0;
  if (config_.wall.is_grid) {
    draw_view(frame, full_wall_view_setup(config_, eye), eye_index, canvas, local);
  } else {
    for (std::uint32_t i = 0; i < config_.wall.tiles.size(); ++i) {
      const config::TileConfig& t = config_.wall.tiles[i];
      ViewSetup setup = tile_view_setup(config_, config::TileId{i}, eye);
      setup.viewport = {static_cast<int>(t.canvas_x_px),
                        static_cast<int>(ch - t.canvas_y_px - setup.viewport.w), setup.viewport.z,
                        setup.viewport.w};
      draw_view(frame, setup, eye_index, canvas, local);
    }
  }
  local.passes = timer_.collect();
  for (const GpuTime& p : local.passes) local.ms_gpu += p.ms_gpu;
  if (stencil_) local.lights = stencil_->take_records();
  Image out = canvas.read_color();
  if (ids != nullptr) *ids = canvas.read_ids();
  if (timing != nullptr) *timing = std::move(local);
  return out;
}

}  // namespace wallsync::render
