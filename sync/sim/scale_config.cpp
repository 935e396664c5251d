// scale_config and check_options of sim/simulator.h.
#include <algorithm>
#include <cmath>
#include <string>

#include "sync/sim/rng.h"
#include "sync/sim/simulator.h"

namespace wallsync::sync::sim {
namespace {

struct Range {
  double lo = 0.0;
  double hi = 0.0;
};

template <typename Field>
Range range_of(const std::vector<config::NodeConfig>& nodes, Field field) {
  if (nodes.empty()) return {};
  Range r{field(nodes.front()), field(nodes.front())};
  for (const auto& n : nodes) {
    r.lo = std::min(r.lo, field(n));
    r.hi = std::max(r.hi, field(n));
  }
  return r;
}

std::string padded(std::size_t i, std::size_t width) {
  std::string s = std::to_string(i);
  if (s.size() < width) s.insert(0, width - s.size(), '0');
  return s;
}

}  // namespace

config::Config scale_config(const config::Config& config, std::size_t nodes, std::uint64_t seed) {
  config::Config out = config;
  const config::NodeConfig proto = config.nodes.empty() ? config::NodeConfig{} : config.nodes.front();
  const auto& src = config.nodes;
  const Range offset = range_of(src, [](const auto& n) { return n.clock_offset_ms; });
  const Range drift = range_of(src, [](const auto& n) { return n.clock_drift_ppm; });
  const Range ddrift = range_of(src, [](const auto& n) { return n.display_drift_ppm; });
  const Range phase = range_of(src, [](const auto& n) { return n.display_phase_ms; });
  const Range render = range_of(src, [](const auto& n) { return n.render_ms; });
  const Range jitter = range_of(src, [](const auto& n) { return n.render_jitter_ms; });
  // A stream of its own, so scaling does not shift the run's other random draws.
  Rng rng(seed ^ 0x5ca1ab1e5ca1ab1eULL);
  auto draw = [&](Range r) { return r.lo == r.hi ? r.lo : rng.uniform(r.lo, r.hi); };

  const std::size_t width = std::max<std::size_t>(3, std::to_string(nodes - 1).size());
  const double tile_w = config.wall.tile_width_m;
  const double tile_h = config.wall.tile_height_m;
  const double pitch = tile_w + config.wall.bezel_x_m;
  const double left = config.wall.center_m.x - 0.5 * (pitch * static_cast<double>(nodes) - config.wall.bezel_x_m);
  const double bottom = config.wall.center_m.y - 0.5 * tile_h;
  out.wall = config::WallConfig{};
  out.wall.is_grid = true;
  out.wall.rows = 1;
  out.wall.columns = static_cast<int>(nodes);
  out.wall.tile_width_m = tile_w;
  out.wall.tile_height_m = tile_h;
  out.wall.bezel_x_m = config.wall.bezel_x_m;
  out.wall.center_m = config.wall.center_m;
  out.wall.canvas_width_px = static_cast<std::int64_t>(nodes) * config.display.width_px;
  out.wall.canvas_height_px = config.display.height_px;
  out.nodes.clear();
  for (std::size_t i = 0; i < nodes; ++i) {
    config::TileConfig tile;
    tile.name = "r0c" + std::to_string(i);
    const double x0 = left + pitch * static_cast<double>(i);
    tile.pa = {x0, bottom, config.wall.center_m.z};
    tile.pb = {x0 + tile_w, bottom, config.wall.center_m.z};
    tile.pc = {x0, bottom + tile_h, config.wall.center_m.z};
    tile.canvas_x_px = static_cast<std::int64_t>(i) * config.display.width_px;
    tile.row = 0;
    tile.column = static_cast<int>(i);
    out.wall.tiles.push_back(tile);

    config::NodeConfig n = proto;
    n.name = "node" + padded(i, width);
    n.tiles = {config::TileId{static_cast<std::uint32_t>(i)}};
    n.clock_offset_ms = draw(offset);
    n.clock_drift_ppm = draw(drift);
    n.display_drift_ppm = draw(ddrift);
    n.display_phase_ms = draw(phase);
    n.render_ms = draw(render);
    n.render_jitter_ms = draw(jitter);
    out.nodes.push_back(n);
  }
  std::vector<config::FaultConfig> faults;
  for (const auto& f : config.simulation.faults)
    if (f.node.value < nodes) faults.push_back(f);
  out.simulation.faults = faults;
  return out;
}

Status check_options(const config::Config& config, const SimOptions& options) {
  auto bad = [](std::string what) { return Status(make_error(ErrorCode::kInvalidInput, std::move(what))); };
  if (options.frames && options.seconds) return bad("--frames and --seconds exclude each other");
  if (options.frames && *options.frames < 1) return bad("--frames must be at least 1");
  if (options.seconds && !(*options.seconds > 0.0 && std::isfinite(*options.seconds)))
    return bad("--seconds must be a positive number");
  if (options.nodes && (*options.nodes < 1 || *options.nodes > 65536))
    return bad("--nodes must be between 1 and 65536");
  if (!options.nodes && config.nodes.empty()) return bad("the config has no nodes (use --nodes N)");
  if (options.tree_fanout < 2) return bad("tree fan-out must be at least 2");
  if (options.topology == Topology::kTree && !config.simulation.faults.empty())
    return bad("the tree topology is for scale studies: faults are not simulated with it");
  if (!(config.display.refresh_hz > 0.0)) return bad("display refresh must be positive");
  const std::size_t count = options.nodes ? *options.nodes : config.nodes.size();
  for (const auto& f : config.simulation.faults)
    if (f.node.value >= count && !options.nodes)
      return bad("a fault names node index " + std::to_string(f.node.value) + " but there are only " +
                 std::to_string(count) + " nodes");
  return {};
}

}  // namespace wallsync::sync::sim
