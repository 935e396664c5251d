// `wallsync-node check CONFIG`: loads the scene this config's nodes draw (the
// model file and its materials, or the built-in scene, with the config's
// lights and mirrors), without a GL context. `wallsync check` runs it, since
// the master does not link the renderer.
#include <cstddef>
#include <iostream>
#include <memory>
#include <string>

#include "config/config_loader.h"
#include "node/commands.h"
#include "render/scene.h"

namespace wallsync::node {
namespace {

std::string count(std::size_t n, const char* one, const char* many) {
  return std::to_string(n) + " " + (n == 1 ? one : many);
}

int run_check(const std::string& config_path) {
  Result<config::Config> loaded = config::load_config(config_path);
  if (!loaded) {
    std::cerr << loaded.error().to_string() << '\n';
    return exit_status_for(loaded.error());
  }
  Result<render::Scene> scene = render::build_scene(*loaded);
  if (!scene) {
    const Error& e = scene.error();
    if (e.where.file.empty()) std::cerr << "wallsync-node check: ";  // say who, where no file does
    std::cerr << e.to_string() << '\n';
    return exit_status_for(e);
  }
  std::size_t triangles = 0;
  for (const render::MeshInstance& inst : scene->instances)
    triangles += scene->meshes.at(inst.mesh).indices.size() / 3;
  const std::string source = loaded->scene.model_path.empty()
                                 ? "built-in scene " + loaded->scene.builtin
                                 : loaded->scene.model_path;
  std::cout << "scene     " << source << ": " << count(scene->instances.size(), "object", "objects")
            << ", " << count(triangles, "triangle", "triangles") << ", "
            << count(scene->lights.size(), "light", "lights") << ", "
            << count(scene->mirrors.size(), "mirror", "mirrors") << '\n';
  return 0;
}

}  // namespace

void add_check_command(CLI::App& app, int& exit_code) {
  CLI::App* cmd = app.add_subcommand("check", "Load the scene the config's nodes draw, without GL");
  auto path = std::make_shared<std::string>();
  cmd->add_option("CONFIG", *path, "cluster config file (TOML)")->required();
  cmd->callback([path, &exit_code] { exit_code = run_check(*path); });
}

}  // namespace wallsync::node
