// `wallsync check CONFIG`: validate, print the wall layout, and warn (on
// stderr, exit status still 0) about valid settings worth knowing before a run.
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "config/config_loader.h"
#include "config/wall_geometry.h"
#include "master/capture.h"
#include "master/commands.h"
#include "master/launcher.h"

namespace wallsync::master {

namespace {

using config::Config;

template <typename... Args>
std::string format(const char* fmt, Args... args) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, args...);
  return buf;
}

const char* on_off(bool v) {
  return v ? "on" : "off";
}

const char* policy_name(config::LatePolicy p) {
  switch (p) {
    case config::LatePolicy::kDrop:
      return "drop";
    case config::LatePolicy::kWait:
      return "wait";
    case config::LatePolicy::kStop:
      return "stop";
  }
  return "?";
}

// A plain text table: columns padded to their widest cell.
void print_table(std::ostream& out, const std::vector<std::vector<std::string>>& rows) {
  std::vector<std::size_t> width;
  for (const auto& row : rows) {
    width.resize(std::max(width.size(), row.size()), 0);
    for (std::size_t c = 0; c < row.size(); ++c) width[c] = std::max(width[c], row[c].size());
  }
  for (const auto& row : rows) {
    std::string line;
    for (std::size_t c = 0; c < row.size(); ++c) {
      line += row[c];
      if (c + 1 < row.size()) line += std::string(width[c] - row[c].size() + 2, ' ');
    }
    out << line << '\n';
  }
}

// `scene`: wallsync-node check's line about the scene, when it made one.
void print_summary(std::ostream& out, const Config& cfg, const std::string& scene) {
  const auto& c = cfg.cluster;
  const auto& d = cfg.display;
  const auto& w = cfg.wall;
  const auto& s = cfg.sync;
  out << "config " << cfg.source_path << ": ok\n";
  out << format("cluster   %s: %zu node%s, %zu tile%s, master %s:%u, token %s\n", c.name.c_str(),
                cfg.nodes.size(), cfg.nodes.size() == 1 ? "" : "s", w.tiles.size(),
                w.tiles.size() == 1 ? "" : "s", c.master_host.c_str(),
                static_cast<unsigned>(c.master_port), c.token.empty() ? "none" : "set");
  out << format("display   %ux%u px per tile at %g Hz, %s", d.width_px, d.height_px, d.refresh_hz,
                d.stereo == config::StereoMode::kQuad ? "quad-buffered stereo" : "mono");
  if (d.stereo == config::StereoMode::kQuad)
    out << format(", eye separation %g m", d.eye_separation_m);
  out << '\n';
  if (w.is_grid) {
    out << format(
        "wall      grid %d x %d, tiles %g x %g m, bezels %g x %g m, canvas %lld x %lld px\n",
        w.rows, w.columns, w.tile_width_m, w.tile_height_m, w.bezel_x_m, w.bezel_y_m,
        static_cast<long long>(w.canvas_width_px), static_cast<long long>(w.canvas_height_px));
  } else {
    out << format("wall      %zu explicit tiles, canvas %lld x %lld px\n", w.tiles.size(),
                  static_cast<long long>(w.canvas_width_px),
                  static_cast<long long>(w.canvas_height_px));
  }
  const auto& v = cfg.viewer;
  out << format("viewer    eye (%g, %g, %g) m, near %g m, far %g m\n", v.eye_m.x, v.eye_m.y,
                v.eye_m.z, v.near_m, v.far_m);
  out << format(
      "sync      swaplock %s, genlock %s, barrier timeout %lld ms, late policy %s, "
      "swap margin %lld us\n",
      on_off(s.swaplock), on_off(s.genlock), static_cast<long long>(s.barrier_timeout_ms),
      policy_name(s.late_policy), static_cast<long long>(s.swap_margin_us));
  out << scene << '\n';
}

void print_layout(std::ostream& out, const Config& cfg) {
  std::vector<std::vector<std::string>> rows;
  rows.push_back({"node", "host", "tile", "pixels (x, y, w x h)", "size (m)",
                  "frustum at near, centre eye (left, right, bottom, top) m"});
  for (std::uint32_t n = 0; n < cfg.nodes.size(); ++n) {
    const config::NodeConfig& node = cfg.nodes[n];
    for (const config::TileId id : node.tiles) {
      const config::TileConfig& tile = cfg.tile(id);
      const config::PixelRect rect = config::tile_pixel_rect(cfg, id);
      const config::FrustumExtents e = config::tile_view(cfg, id).extents;
      const double width_m = glm::length(tile.pb - tile.pa);
      const double height_m = glm::length(tile.pc - tile.pa);
      rows.push_back({node.name, node.host, tile.name,
                      format("%lld, %lld, %lld x %lld", static_cast<long long>(rect.x),
                             static_cast<long long>(rect.y), static_cast<long long>(rect.width),
                             static_cast<long long>(rect.height)),
                      format("%.4g x %.4g", width_m, height_m),
                      format("%+.5f, %+.5f, %+.5f, %+.5f", e.left, e.right, e.bottom, e.top)});
    }
  }
  print_table(out, rows);
}

// Explicit tiles whose canvas rectangles overlap: valid (the loader encloses
// them), but a stitched wall.png paints one over the other, and a typo in
// canvas_px looks just like it.
void print_overlaps(std::ostream& err, const std::string& path, const Config& cfg) {
  if (cfg.wall.is_grid) return;
  const auto& tiles = cfg.wall.tiles;
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    const config::PixelRect a =
        config::tile_pixel_rect(cfg, config::TileId{static_cast<std::uint32_t>(i)});
    for (std::size_t j = i + 1; j < tiles.size(); ++j) {
      const config::PixelRect b =
          config::tile_pixel_rect(cfg, config::TileId{static_cast<std::uint32_t>(j)});
      const std::int64_t w = std::min(a.x + a.width, b.x + b.width) - std::max(a.x, b.x);
      const std::int64_t h = std::min(a.y + a.height, b.y + b.height) - std::max(a.y, b.y);
      if (w <= 0 || h <= 0) continue;
      err << path << ": warning: tiles '" << tiles[i].name << "' and '" << tiles[j].name
          << "' overlap on the canvas (" << w << " x " << h << " px at " << std::max(a.x, b.x)
          << ", " << std::max(a.y, b.y) << "): a stitched wall.png shows one over the other\n";
    }
  }
}

// What `launch` would say at its first remote node, said before the run.
void print_warnings(std::ostream& err, const std::string& path, const Config& cfg) {
  print_overlaps(err, path, cfg);
  for (const config::NodeConfig& node : cfg.nodes) {
    if (is_local_host(node.host)) continue;
    const std::string command =
        expand_launch_command(cfg.cluster.launch_command, node.host, "wallsync-node", node.name);
    if (runs_as_exec(command)) continue;
    err << path
        << ": warning: cluster.launch_command is not one simple command (or its command word "
           "is a shell builtin), so it runs under /bin/sh -c without exec: the remote "
           "command's processes are cleaned up only through the run's process group, not "
           "PDEATHSIG\n";
    return;
  }
}

// What `wallsync-node check` said of the scene (the master does not link the
// renderer): 0, 1 or 2 as the contract's exit status, and its output, one line as a rule.
struct SceneCheck {
  int code = 0;
  std::string text;
};

// Empty when there is nothing to check (the null renderer draws nothing) or it
// cannot be checked (then `warning` says why).
std::optional<SceneCheck> check_scene(const std::string& path, const Config& cfg,
                                      std::string& warning) {
  if (cfg.render.backend != config::RenderBackend::kGl) return std::nullopt;
  // The child reads the config again: a pipe's text is gone by then.
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    warning =
        "the scene is not checked: the config is not a regular file that wallsync-node can read "
        "again";
    return std::nullopt;
  }
  const Result<std::string> node_exe = find_node_exe();
  if (!node_exe) {
    warning = "the scene is not checked: " + node_exe.error().message;
    return std::nullopt;
  }
  const Result<Captured> run = run_capturing({*node_exe, "check", path}, /*with_stdout=*/true);
  if (!run) {
    warning = "the scene is not checked: " + run.error().message;
    return std::nullopt;
  }
  SceneCheck c{0, run->tail};
  if (!WIFEXITED(run->status)) {
    c.code = 1;
    c.text = path + ": error: the scene check (" + *node_exe + " check) ended by signal " +
             std::to_string(WTERMSIG(run->status)) + "\n";
  } else if (const int code = WEXITSTATUS(run->status); code != 0) {
    c.code = code == 2 ? 2 : 1;
    if (last_line(c.text).empty())
      c.text = path + ": error: the scene check (" + *node_exe + " check) exited with status " +
               std::to_string(code) + " and said nothing\n";
  }
  return c;
}

}  // namespace

int run_check(const std::string& config_path, std::ostream& out, std::ostream& err) {
  const Result<Config> cfg = config::load_config(config_path);
  if (!cfg.ok()) {
    err << cfg.error().to_string() << '\n';
    return 2;
  }
  std::string scene_warning;
  const std::optional<SceneCheck> scene = check_scene(config_path, *cfg, scene_warning);
  const bool all_local =
      std::all_of(cfg->nodes.begin(), cfg->nodes.end(),
                  [](const config::NodeConfig& n) { return is_local_host(n.host); });
  if (scene && scene->code != 0 && all_local) {
    err << last_line(scene->text) << '\n';  // the model's error, as a node here would meet it
    return scene->code;
  }
  print_summary(out, *cfg, scene && scene->code == 0 ? last_line(scene->text) + "\n" : "");
  print_layout(out, *cfg);
  print_warnings(err, config_path, *cfg);
  if (scene && scene->code != 0) {
    // The model may be only on the node hosts.
    const std::string why = last_line(scene->text);
    scene_warning =
        "the scene does not load on this machine (" + why + "); it must on every node host";
  }
  if (!scene_warning.empty()) err << config_path << ": warning: " << scene_warning << '\n';
  return 0;
}

void add_check_command(CLI::App& app, int& exit_code) {
  CLI::App* cmd = app.add_subcommand("check", "Validate a config and print the wall layout");
  auto path = std::make_shared<std::string>();
  cmd->add_option("CONFIG", *path, "cluster config file (TOML)")->required();
  cmd->callback([path, &exit_code] { exit_code = run_check(*path, std::cout, std::cerr); });
}

}  // namespace wallsync::master
