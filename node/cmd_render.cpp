// `wallsync-node render CONFIG --tile NAME [--frame F] [--eye E] --out FILE.png`
// and `wallsync-node render CONFIG --full [--frame F] [--eye E] --out FILE.png`:
// one frame without a master, headless. Frame F is drawn at scene time
// F / refresh_hz, as the master would send it.
#include <cstdint>
#include <iostream>
#include <memory>
#include <string>

#include "config/config_loader.h"
#include "config/wall_geometry.h"
#include "node/commands.h"
#include "render/image.h"
#include "render/scene.h"
#include "render/wall_renderer.h"

namespace wallsync::node {
namespace {

struct RenderArgs {
  std::string config_path;
  std::string tile;
  bool full = false;
  std::int64_t frame = 0;
  std::string eye;  // empty: centre for mono, left for stereo
  std::string out;
};

int fail(const Error& e) {
  if (e.where.file.empty()) std::cerr << "wallsync-node render: ";  // say who, where no file does
  std::cerr << e.to_string() << '\n';
  return exit_status_for(e);
}

int run_render(const RenderArgs& a) {
  Result<config::Config> loaded = config::load_config(a.config_path);
  if (!loaded) return fail(loaded.error());
  const SourceLocation where{a.config_path, 0, 0};
  if (a.full == !a.tile.empty())
    return fail(make_error(ErrorCode::kInvalidInput, "render needs exactly one of --tile NAME and --full"));
  std::vector<config::TileId> tiles{config::TileId{0}};
  if (!a.full) {
    const std::optional<config::TileId> id = loaded->find_tile(a.tile);
    if (!id) {
      std::string known;
      for (const config::TileConfig& t : loaded->wall.tiles) known += (known.empty() ? "" : ", ") + t.name;
      return fail(make_error(ErrorCode::kInvalidInput,
                             "no tile named '" + a.tile + "' in the wall, expected one of: " + known, where));
    }
    tiles = {*id};
  }
  if (a.frame < 0) return fail(make_error(ErrorCode::kInvalidInput, "--frame must be 0 or more"));
  // The eye picks the buffer set: a mono wall drawn for --eye left/right is
  // drawn as a stereo one, a stereo wall drawn for --eye center as a mono one.
  config::Config c = *loaded;
  config::Eye eye = c.display.stereo == config::StereoMode::kQuad ? config::Eye::kLeft : config::Eye::kCenter;
  if (a.eye == "left") eye = config::Eye::kLeft;
  else if (a.eye == "right") eye = config::Eye::kRight;
  else if (a.eye == "center") eye = config::Eye::kCenter;
  c.display.stereo = eye == config::Eye::kCenter ? config::StereoMode::kMono : config::StereoMode::kQuad;
  if (Status s = config::validate_views(c); !s) return fail(s.error());  // the other eyes too

  Result<render::Scene> scene = render::build_scene(c);
  if (!scene) return fail(scene.error());
  render::WallRendererOptions options;
  options.stencil_passes = true;  // the same passes the nodes run (shadows, mirrors)
  Result<std::unique_ptr<render::WallRenderer>> made =
      render::WallRenderer::create(c, std::move(scene).value(), tiles, options);
  if (!made) return fail(made.error());
  render::WallRenderer& r = **made;
  const double scene_time_s = static_cast<double>(a.frame) / c.display.refresh_hz;
  render::Image image;
  if (a.full) {
    Result<render::Image> canvas = r.render_canvas(scene_time_s, eye);
    if (!canvas) return fail(canvas.error());
    image = std::move(canvas).value();
  } else {
    Result<render::FrameTiming> t = r.render(scene_time_s);
    if (!t) return fail(t.error());
    r.swap();
    image = r.read_front(0, eye == config::Eye::kRight ? 1 : 0);
  }
  if (Status s = render::write_png(image, a.out); !s) return fail(s.error());
  std::cout << "wrote " << a.out << " (" << image.width << "x" << image.height << ")\n";
  return 0;
}

}  // namespace

void add_render_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand("render", "render one tile (or the whole wall) for one frame into a PNG");
  cmd->add_option("config", args->config_path, "cluster config file (TOML)")->required();
  cmd->add_option("--tile", args->tile, "tile name, e.g. r0c1");
  cmd->add_flag("--full", args->full, "render the whole wall canvas from the full-wall frustum");
  cmd->add_option("--frame", args->frame, "frame number (scene time = frame / refresh rate)")
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{1} << 40));
  cmd->add_option("--eye", args->eye, "left, right or center")->check(CLI::IsMember({"left", "right", "center"}));
  cmd->add_option("--out", args->out, "output PNG file")->required()->check(CLI::Validator(
      [](std::string& s) { return s.empty() ? std::string("the file name is empty") : std::string(); }, "FILE"));
  cmd->callback([args, &exit_code] { exit_code = run_render(*args); });
}

}  // namespace wallsync::node
