#include "node/gl_tile_renderer.h"

#include <filesystem>
#include <system_error>
#include <utility>

#include <spdlog/spdlog.h>

#include "render/image.h"
#include "render/scene.h"

namespace wallsync::node {

Result<std::unique_ptr<GlTileRenderer>> GlTileRenderer::create(const config::Config& config, config::NodeId node,
                                                               const GlTileRendererOptions& options) {
  Result<render::Scene> scene = render::build_scene(config);
  if (!scene) return scene.error();
  const config::NodeConfig& n = config.node(node);
  if (n.tiles.empty())
    return make_error(ErrorCode::kInvalidInput, "node " + n.name + " drives no tiles", n.where);
  render::WallRendererOptions ro;
  ro.context = config.render.context;
  // Software rasterisers (llvmpipe) bin commands and rasterise them later, so
  // unserialised timestamps there measure binning; glFinish per pass makes
  // ms_gpu and the per-pass records mean GPU work on every driver.
  ro.serialize_passes = true;
  ro.stencil_passes = true;  // shadow volumes, shadow-map fallback, mirrors, pass culling
  Result<std::unique_ptr<render::WallRenderer>> wall =
      render::WallRenderer::create(config, std::move(scene).value(), n.tiles, ro);
  if (!wall) return wall.error();
  std::unique_ptr<GlTileRenderer> out(new GlTileRenderer());
  out->renderer_ = std::move(wall).value();
  out->save_every_frames_ = config.render.save_every_frames;
  out->save_dir_ = options.save_dir.empty() ? config.report.out_dir + "/tiles" : options.save_dir;
  if (!options.passes_csv.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(options.passes_csv).parent_path(), ec);
    out->passes_.open(options.passes_csv, std::ios::trunc);
    if (!out->passes_)
      return make_error(ErrorCode::kIo, "cannot write per-pass records to " + options.passes_csv);
    out->passes_ << "frame,tile,pass,ms_gpu\n";
  }
  return Result<std::unique_ptr<GlTileRenderer>>(std::move(out));
}

Result<RenderTiming> GlTileRenderer::render(const FrameInput& in) {
  Result<render::FrameTiming> t = renderer_->render(in.scene_time_s, in.head_offset_m);
  if (!t) return t.error();
  RenderTiming out;
  out.ms_render = t->ms_render;
  out.ms_gpu = t->ms_gpu;
  for (const render::GpuTime& p : t->passes)
    out.passes.push_back({p.eye == 1 ? p.pass + ".right" : p.pass, p.view, p.ms_gpu});
  back_frame_ = in.frame;
  if (passes_.is_open()) {
    for (const PassTiming& p : out.passes)
      passes_ << in.frame << ',' << p.tile << ',' << p.name << ',' << p.ms_gpu << '\n';
    if (in.frame % 60 == 0) passes_.flush();
  }
  return out;
}

void GlTileRenderer::swap() {
  renderer_->exchange();
  front_frame_ = back_frame_;
}

void GlTileRenderer::display() {
  renderer_->present_windows();
  const std::int64_t frame = front_frame_;
  if (save_every_frames_ <= 0 || frame < 0 || frame % save_every_frames_ != 0) return;
  std::error_code ec;
  std::filesystem::create_directories(save_dir_, ec);
  for (std::size_t i = 0; i < renderer_->tile_count(); ++i) {
    for (int eye = 0; eye < renderer_->eye_count(); ++eye) {
      const std::string path = save_dir_ + "/" + renderer_->tile_name(i) + (eye == 1 ? ".right" : "") + ".png";
      // A failed save must not stop the wall: it is reported and the run goes on.
      if (Status s = render::write_png(renderer_->read_front(i, eye), path); !s)
        spdlog::warn("frame {}: {}", frame, s.error().to_string());
    }
  }
}

Result<std::unique_ptr<TileRenderer>> make_gl_tile_renderer(const config::Config& config, config::NodeId node,
                                                            const GlTileRendererOptions& options) {
  Result<std::unique_ptr<GlTileRenderer>> r = GlTileRenderer::create(config, node, options);
  if (!r) return r.error();
  return Result<std::unique_ptr<TileRenderer>>(std::unique_ptr<TileRenderer>(std::move(r).value()));
}

}  // namespace wallsync::node
