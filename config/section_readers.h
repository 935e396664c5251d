// The loader's per-section readers: one function per top-level TOML table.
//
// Each reads its section from the root table into the matching Config part,
// checking types, ranges and unknown keys, and reports problems into the
// reader's Diagnostics. Cross-section rules (tiles on nodes, eye placement,
// token) are checked afterwards by config_loader.cpp.
// Thread safety: as TableReader.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "config/config.h"
#include "config/toml_reader.h"

namespace wallsync::config {

// What the node and fault sections name by string, resolved once the wall is known.
struct NameRefs {
  std::vector<std::vector<LocatedString>> node_tiles;  // per node, as written
  std::vector<LocatedString> fault_nodes;              // per fault
};

void read_cluster(TableReader& root, ClusterConfig& cluster);
void read_display(TableReader& root, DisplayConfig& display);
// Fills the grid fields, or the explicit tiles with their corners and canvas
// positions; layout (grid corners, canvas size) is left to wall_geometry.h.
void read_wall(TableReader& root, const DisplayConfig& display, WallConfig& wall);
void read_viewer(TableReader& root, ViewerConfig& viewer);
void read_sync(TableReader& root, SyncConfig& sync);
void read_nodes(TableReader& root, std::vector<NodeConfig>& nodes, NameRefs& refs);
void read_scene(TableReader& root, const std::string& source_path, SceneConfig& scene);
void read_render(TableReader& root, RenderConfig& render);
void read_report(TableReader& root, ReportConfig& report);
void read_simulation(TableReader& root, SimulationConfig& simulation, NameRefs& refs);

// Window placement bounds: X11 screen coordinates are 16-bit signed, and no
// machine has more than a few dozen monitors.
inline constexpr std::int64_t kMaxScreenPx = 32767;
inline constexpr std::int64_t kMaxMonitor = 63;

// Names of nodes and tiles: 1–64 of [A-Za-z0-9_.-] (they end up in file names,
// CSV columns and launch commands).
bool is_valid_name(const std::string& name);

}  // namespace wallsync::config
