// `wallsync-node stitch CONFIG [--in PATTERN] --out FILE.png`: assembles tile
// PNGs ("{tile}" in PATTERN is replaced by each tile's name) into the wall
// canvas with the bezel gaps.
#include <iostream>
#include <memory>
#include <string>

#include "config/config_loader.h"
#include "node/commands.h"
#include "render/image.h"
#include "render/stitch.h"

namespace wallsync::node {
namespace {

struct StitchArgs {
  std::string config_path;
  std::string pattern = "{tile}.png";
  std::string out;
};

int run_stitch(const StitchArgs& a) {
  Result<config::Config> c = config::load_config(a.config_path);
  if (!c) {
    std::cerr << c.error().to_string() << '\n';
    return 2;
  }
  Result<render::Image> wall = render::stitch_tile_files(*c, a.pattern);
  if (!wall) {
    std::cerr << wall.error().to_string() << '\n';
    return exit_status_for(wall.error());
  }
  if (Status s = render::write_png(*wall, a.out); !s) {
    std::cerr << s.error().to_string() << '\n';
    return exit_status_for(s.error());
  }
  std::cout << "wrote " << a.out << " (" << wall->width << "x" << wall->height << ")\n";
  return 0;
}

}  // namespace

void add_stitch_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<StitchArgs>();
  CLI::App* cmd = app.add_subcommand("stitch", "assemble tile PNGs into the wall canvas, bezel gaps included");
  cmd->add_option("config", args->config_path, "cluster config file (TOML)")->required();
  cmd->add_option("--in", args->pattern, "tile PNG path with {tile} for the tile name")->capture_default_str();
  cmd->add_option("--out", args->out, "output PNG file")->required();
  cmd->callback([args, &exit_code] { exit_code = run_stitch(*args); });
}

}  // namespace wallsync::node
