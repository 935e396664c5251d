// Small configs for the simulator tests, built in code (independent of TOML).
#pragma once

#include <cstddef>
#include <string>

#include "config/config.h"

namespace wallsync::sync::sim::testing {

// `nodes` nodes, one tile each, on a 1-row wall; no jitter, no spikes.
inline config::Config make_config(std::size_t nodes, double refresh_hz, double render_ms) {
  config::Config c;
  c.cluster.name = "test";
  c.display.refresh_hz = refresh_hz;
  c.wall.rows = 1;
  c.wall.columns = static_cast<int>(nodes);
  for (std::size_t i = 0; i < nodes; ++i) {
    config::TileConfig t;
    // Appending (not "lit" + string) keeps GCC 12's -Wrestrict false positive away.
    t.name = "r0c";
    t.name += std::to_string(i);
    t.row = 0;
    t.column = static_cast<int>(i);
    c.wall.tiles.push_back(t);
    config::NodeConfig n;
    n.name = "n";
    n.name += std::to_string(i);
    n.tiles = {config::TileId{static_cast<std::uint32_t>(i)}};
    n.render_ms = render_ms;
    c.nodes.push_back(n);
  }
  c.simulation.link_latency_us = 50.0;
  c.simulation.link_jitter_us = 0.0;
  c.simulation.spike_probability = 0.0;
  return c;
}

}  // namespace wallsync::sync::sim::testing
