#include "node/gl_tile_renderer.h"

#include <cmath>
#include <filesystem>
#include <system_error>
#include <utility>

#include <spdlog/spdlog.h>
#include <unistd.h>

#include "node/null_tile_renderer.h"
#include "node/precise_wait.h"
#include "node/system_clock.h"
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
  out->node_ = n;
  out->cancel_ = options.cancel;
  out->save_dir_ = options.save_dir.empty() ? config.report.out_dir + "/tiles" : options.save_dir;
  if (out->save_every_frames_ > 0) out->forget_old_saves();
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
  // The simulated cost comes on top of the real work (a heavier scene).
  const double cost_ms = NullTileRenderer::cost_ms(node_, in.frame);
  if (cost_ms > 0.0) {
    const sync::TimePoint start = SystemClock::read();
    PreciseWaitOptions wait;
    wait.cancel = cancel_;
    wait.realtime = true;
    const WaitResult woke =
        wait_until(start + sync::Duration(static_cast<std::int64_t>(std::llround(cost_ms * 1e6))), wait);
    out.ms_render += sync::to_ms(woke.woke - start);
  }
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

namespace {

// `latest` becomes another name of `kept` (no second write); where hard links
// fail, a copy is written.
Status publish(const std::string& kept, const std::string& latest, const render::Image& image) {
  const std::string temp = latest + ".link";
  ::unlink(temp.c_str());
  if (::link(kept.c_str(), temp.c_str()) == 0) {
    if (::rename(temp.c_str(), latest.c_str()) == 0) return {};
    ::unlink(temp.c_str());
  }
  return render::write_png(image, latest);
}

}  // namespace

// Saves an earlier process left (an earlier run into the same folder, or
// this node before a restart) must not be stitched as this run's frames.
void GlTileRenderer::forget_old_saves() const {
  std::error_code ec;
  for (std::filesystem::directory_iterator it(save_dir_ + "/frames", ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    for (std::size_t i = 0; i < renderer_->tile_count(); ++i) {
      for (const std::string& prefix : {renderer_->tile_name(i) + ".", renderer_->tile_name(i) + ".right."}) {
        if (name.size() <= prefix.size() + 4 || name.compare(0, prefix.size(), prefix) != 0 ||
            name.compare(name.size() - 4, 4, ".png") != 0)
          continue;
        const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - 4);
        if (digits.find_first_not_of("0123456789") == std::string::npos) {
          std::error_code ignored;
          std::filesystem::remove(it->path(), ignored);
        }
      }
    }
  }
}

void GlTileRenderer::display() {
  renderer_->present_windows();
  const std::int64_t frame = front_frame_;
  if (save_every_frames_ <= 0 || frame < 0 || frame % save_every_frames_ != 0) return;
  const std::string frames_dir = save_dir_ + "/frames";
  std::error_code ec;
  std::filesystem::create_directories(frames_dir, ec);
  auto image_name = [this](std::size_t tile, int eye) {
    return renderer_->tile_name(tile) + (eye == 1 ? ".right" : "");
  };
  for (std::size_t i = 0; i < renderer_->tile_count(); ++i) {
    for (int eye = 0; eye < renderer_->eye_count(); ++eye) {
      const render::Image image = renderer_->read_front(i, eye);
      const std::string kept = frames_dir + "/" + image_name(i, eye) + "." + std::to_string(frame) + ".png";
      // A failed save must not stop the wall: it is reported and the run goes on.
      Status s = render::write_png(image, kept);
      if (s) s = publish(kept, save_dir_ + "/" + image_name(i, eye) + ".png", image);
      if (!s) spdlog::warn("frame {}: {}", frame, s.error().to_string());
    }
  }
  saved_frames_.push_back(frame);
  if (saved_frames_.size() <= kKeptSaves) return;
  const std::string old = std::to_string(saved_frames_.front());
  saved_frames_.pop_front();
  for (std::size_t i = 0; i < renderer_->tile_count(); ++i)
    for (int eye = 0; eye < renderer_->eye_count(); ++eye)
      std::filesystem::remove(frames_dir + "/" + image_name(i, eye) + "." + old + ".png", ec);
}

Result<std::unique_ptr<TileRenderer>> make_gl_tile_renderer(const config::Config& config, config::NodeId node,
                                                            const GlTileRendererOptions& options) {
  Result<std::unique_ptr<GlTileRenderer>> r = GlTileRenderer::create(config, node, options);
  if (!r) return r.error();
  return Result<std::unique_ptr<TileRenderer>>(std::unique_ptr<TileRenderer>(std::move(r).value()));
}

}  // namespace wallsync::node
