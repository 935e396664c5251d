// The validated cluster configuration.
//
// A `Config` is produced once by `load_config` (config_loader.h) and is never
// re-parsed or re-checked downstream (STYLE.md point 6). Every field has its
// default here, so a zero-effort config still means something. Units are in
// the field names. All positions are in room coordinates, metres, right-handed
// with +y up. Tiles and nodes are referred to by index (TileId / NodeId) into
// the vectors below; indices are stable for the life of a Config.
// Thread safety: immutable after loading; share freely.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "config/result.h"

namespace wallsync::config {

// Strong small types for identities (STYLE.md point 7).
struct NodeId {
  std::uint32_t value = 0;
  friend bool operator==(NodeId, NodeId) = default;
  friend auto operator<=>(NodeId, NodeId) = default;
};
struct TileId {
  std::uint32_t value = 0;
  friend bool operator==(TileId, TileId) = default;
  friend auto operator<=>(TileId, TileId) = default;
};

enum class StereoMode { kMono, kQuad };
enum class LatePolicy { kDrop, kWait, kStop };
enum class RenderBackend { kNull, kGl };
enum class ContextKind { kHeadless, kWindow };
enum class LightKind { kPoint, kDirectional };
enum class FaultKind { kCrash, kStall, kRestart, kClockStep };

struct ClusterConfig {
  std::string name = "wallsync";
  std::string master_host = "127.0.0.1";  // address the master binds and nodes connect to
  std::uint16_t master_port = 7400;
  std::string token;  // empty: no authentication (loopback only)
  // {host}, {command}, {quoted_command} and {node} are substituted for remote
  // nodes; ssh hands its arguments to the remote shell: {quoted_command}.
  std::string launch_command = "ssh -n {host} {quoted_command}";
  std::int64_t handshake_timeout_ms = 2000;
};

struct DisplayConfig {
  double refresh_hz = 60.0;
  std::uint32_t width_px = 1920;   // per tile
  std::uint32_t height_px = 1080;  // per tile
  StereoMode stereo = StereoMode::kMono;
  double eye_separation_m = 0.065;
};

// One tile of the wall, in its final form whether the config gave a grid or
// explicit corners. Corners are of the active area (bezels excluded):
// pa = lower-left, pb = lower-right, pc = upper-left (Kooima's naming).
struct TileConfig {
  std::string name;     // grid tiles are named "r{row}c{col}", row 0 at the top
  glm::dvec3 pa{0.0};
  glm::dvec3 pb{0.0};
  glm::dvec3 pc{0.0};
  // Top-left of this tile on the full-wall canvas, whole pixels.
  std::int64_t canvas_x_px = 0;
  std::int64_t canvas_y_px = 0;
  int row = -1;  // grid position; -1 for explicit tiles
  int column = -1;
  SourceLocation where;
  // Last, so positional initialisers above keep working.
  // Window placement overrides of an explicit tile (`window_px`, `monitor`);
  // unset, the [render] rule applies (origin + canvas position, render.monitor).
  bool has_window_px = false;
  std::int64_t window_x_px = 0;  // screen position of the window's top-left
  std::int64_t window_y_px = 0;
  int monitor = -1;  // GLFW monitor index for fullscreen; -1: render.monitor
};

struct WallConfig {
  bool is_grid = true;
  // Grid form (meaningful only when is_grid).
  int rows = 1;
  int columns = 1;
  double tile_width_m = 1.0;   // active area
  double tile_height_m = 0.5625;
  double bezel_x_m = 0.0;      // gap between active areas of horizontal neighbours
  double bezel_y_m = 0.0;      // gap between active areas of vertical neighbours
  glm::dvec3 center_m{0.0, 1.5, 0.0};
  double yaw_deg = 0.0;        // about +y; 0 means the wall faces +z
  double pitch_deg = 0.0;      // about the wall's horizontal axis
  // Canvas size in pixels (bezel gaps included, same pixel density).
  std::int64_t canvas_width_px = 0;
  std::int64_t canvas_height_px = 0;
  std::vector<TileConfig> tiles;  // row-major for grids
};

struct ViewerConfig {
  glm::dvec3 eye_m{0.0, 1.5, 2.0};  // centre between the eyes
  glm::dvec3 right{1.0, 0.0, 0.0};  // interocular axis (unit length)
  double near_m = 0.05;
  double far_m = 1000.0;
};

struct SyncConfig {
  bool swaplock = true;
  bool genlock = true;
  std::int64_t barrier_timeout_ms = 100;
  LatePolicy late_policy = LatePolicy::kDrop;
  std::int64_t swap_margin_us = 2000;       // added to the measured one-way latency
  std::int64_t clock_sync_interval_ms = 250;
  double genlock_max_slew_ppm = 1000.0;     // bound on the servo's period adjustment (0.1 %)
  std::int64_t swap_poll_us = 0;  // node polls for Swap this long after Ready; 0: sleeps
  bool keep_cpus_awake = false;   // nodes spin idle-class threads so no CPU halts
};

struct NodeConfig {
  std::string name;
  std::string host = "127.0.0.1";
  std::vector<TileId> tiles;
  // Simulated PC clock: local = offset + (1 + drift·1e-6)·(machine − t0).
  double clock_offset_ms = 0.0;
  double clock_drift_ppm = 0.0;
  // Simulated display.
  double display_drift_ppm = 0.0;
  double display_phase_ms = 0.0;
  // Simulated render load (null renderer; added on top of real GL work otherwise).
  double render_ms = 1.0;
  double render_jitter_ms = 0.0;
  SourceLocation where;
};

struct LightConfig {
  LightKind kind = LightKind::kPoint;
  glm::dvec3 position_m{0.0, 4.0, 2.0};  // point lights
  glm::dvec3 direction{0.0, -1.0, 0.0};  // directional lights (towards which light travels)
  glm::dvec3 color{1.0, 1.0, 1.0};
  double intensity = 1.0;
  bool casts_shadows = true;
};

struct MirrorConfig {
  glm::dvec3 center_m{0.0, 1.0, -1.0};
  glm::dvec3 normal{0.0, 0.0, 1.0};
  glm::dvec3 up{0.0, 1.0, 0.0};
  double width_m = 1.0;
  double height_m = 1.0;
};

// The built-in scenes render/ can build (render tests hold it to that).
inline const std::vector<std::string>& builtin_scene_names() {
  static const std::vector<std::string> names = {"courtyard", "empty"};
  return names;
}

struct SceneConfig {
  std::string builtin = "courtyard";  // one of builtin_scene_names(); used when model_path is empty
  std::string model_path;             // Wavefront OBJ, relative to the config file
  SourceLocation model_where;         // of scene.model, for errors about the file
  std::vector<LightConfig> lights;
  std::vector<MirrorConfig> mirrors;
  int mirror_depth = 1;               // recursion levels for mirrors
  double scale = 1.0;                 // uniform scale of the whole scene
};

struct RenderConfig {
  RenderBackend backend = RenderBackend::kNull;
  ContextKind context = ContextKind::kHeadless;
  int save_every_frames = 0;  // 0: never save front buffers during a run
  // Window context only. Windowed: each tile's window at origin + its canvas
  // position. Fullscreen: each window covers monitor `monitor` (GLFW's index)
  // in that monitor's current video mode.
  bool fullscreen = false;
  int monitor = 0;
  std::int64_t window_origin_x_px = 0;
  std::int64_t window_origin_y_px = 0;
};

struct ReportConfig {
  std::string out_dir = "out/run";
  std::int64_t flush_interval_ms = 1000;
};

// Simulated network and scripted faults, used by `wallsync simulate`.
struct FaultConfig {
  FaultKind kind = FaultKind::kCrash;
  NodeId node;
  double at_s = 0.0;
  double duration_s = 0.0;  // stall length, or downtime before restart
  double step_ms = 0.0;     // clock step size
};

struct SimulationConfig {
  double link_latency_us = 50.0;
  double link_jitter_us = 10.0;
  double spike_probability = 0.0;  // per message
  double spike_ms = 5.0;
  std::uint64_t seed = 1;
  std::vector<FaultConfig> faults;
};

struct Config {
  std::string source_path;  // the file it was loaded from
  ClusterConfig cluster;
  DisplayConfig display;
  WallConfig wall;
  ViewerConfig viewer;
  SyncConfig sync;
  std::vector<NodeConfig> nodes;
  SceneConfig scene;
  RenderConfig render;
  ReportConfig report;
  SimulationConfig simulation;

  const TileConfig& tile(TileId id) const { return wall.tiles.at(id.value); }
  const NodeConfig& node(NodeId id) const { return nodes.at(id.value); }
  std::optional<NodeId> find_node(const std::string& name) const {
    for (std::uint32_t i = 0; i < nodes.size(); ++i)
      if (nodes[i].name == name) return NodeId{i};
    return std::nullopt;
  }
  std::optional<TileId> find_tile(const std::string& name) const {
    for (std::uint32_t i = 0; i < wall.tiles.size(); ++i)
      if (wall.tiles[i].name == name) return TileId{i};
    return std::nullopt;
  }
};

}  // namespace wallsync::config
