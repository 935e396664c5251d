// Readers for the spatial sections: wall (grid or explicit tiles), viewer, scene.
#include <algorithm>
#include <filesystem>

#include <glm/geometric.hpp>

#include "config/section_readers.h"

namespace wallsync::config {

namespace {

// Room coordinates beyond a thousand kilometres are a typo, not a display wall.
const Range kPosition{-1e6, 1e6, false, false, "m"};
const Range kDirection{-1e6, 1e6, false, false};

// A direction must have a length; it is stored normalised.
bool read_direction(TableReader& t, std::string_view key, glm::dvec3& out) {
  glm::dvec3 v = out;
  if (!t.read_vec3(key, v, kDirection)) return false;
  const double length = glm::length(v);
  if (!(length > 1e-12)) {
    t.fail(key, t.key_path(key) + " is the zero vector, expected a direction of non-zero length");
    return false;
  }
  out = v / length;
  return true;
}

const char* const kGridKeys[] = {"rows",     "columns", "tile_size_m", "bezel_m",
                                 "center_m", "yaw_deg", "pitch_deg"};

void read_grid(TableReader& t, WallConfig& wall) {
  wall.is_grid = true;
  // More than 256 rows or columns of monitors is no wall anyone builds.
  t.read_int_as("rows", wall.rows, 1, 256, "", Need::kRequired);
  t.read_int_as("columns", wall.columns, 1, 256, "", Need::kRequired);
  // From a micrometre (tiny LED modules are still > 1e-4 m) to ten kilometres.
  t.read_pair("tile_size_m", wall.tile_width_m, wall.tile_height_m,
              Range{1e-6, 1e4, false, false, "m"});
  t.read_pair("bezel_m", wall.bezel_x_m, wall.bezel_y_m, Range{0.0, 1e3, false, false, "m"});
  t.read_vec3("center_m", wall.center_m, kPosition);
  t.read_double("yaw_deg", wall.yaw_deg, Range{-360.0, 360.0, false, false, "deg"});
  t.read_double("pitch_deg", wall.pitch_deg, Range{-90.0, 90.0, false, false, "deg"});
}

// Kooima's projection needs a screen: pa→pb and pa→pc of non-zero length and not
// parallel (a parallelogram is fine; wall_geometry.h shears for it).
void check_corners(TableReader& t, const TileConfig& tile) {
  const glm::dvec3 u = tile.pb - tile.pa;
  const glm::dvec3 v = tile.pc - tile.pa;
  const double lu = glm::length(u);
  const double lv = glm::length(v);
  if (!(lu > 1e-9) || !(lv > 1e-9) || !(glm::length(glm::cross(u, v)) > 1e-6 * lu * lv)) {
    t.fail("lower_left", t.path() +
                             " corners are collinear or coincide, expected lower_left, "
                             "lower_right and upper_left spanning a screen");
    return;
  }
}

void read_explicit_tiles(TableReader& t, const std::vector<const toml::table*>& tables,
                         const DisplayConfig& display, WallConfig& wall) {
  wall.is_grid = false;
  std::int64_t next_x = 0;  // default canvas placement: side by side, left to right
  for (std::size_t i = 0; i < tables.size(); ++i) {
    const std::string path = "wall.tile[" + std::to_string(i) + "]";
    TableReader r(*tables[i], path, t.diag(),
                  {"name", "lower_left", "lower_right", "upper_left", "canvas_px", "window_px",
                   "monitor"});
    TileConfig tile;
    tile.where = r.where();
    bool ok = true;
    if (r.read_string("name", tile.name, Need::kRequired)) {
      tile.where = r.where("name");
      if (!is_valid_name(tile.name)) {
        r.fail("name", path + ".name = \"" + tile.name +
                           "\" is not a valid name, expected 1-64 of letters, digits, _ . -");
      }
      for (const TileConfig& other : wall.tiles) {
        if (other.name == tile.name) {
          r.fail("name", path + ".name = \"" + tile.name + "\" is already used at line " +
                             std::to_string(other.where.line) + ", expected unique tile names");
          break;
        }
      }
    }
    ok = r.read_vec3("lower_left", tile.pa, kPosition, Need::kRequired) && ok;
    ok = r.read_vec3("lower_right", tile.pb, kPosition, Need::kRequired) && ok;
    ok = r.read_vec3("upper_left", tile.pc, kPosition, Need::kRequired) && ok;
    if (ok) check_corners(r, tile);
    tile.canvas_x_px = next_x;
    tile.canvas_y_px = 0;
    r.read_int_pair("canvas_px", tile.canvas_x_px, tile.canvas_y_px, 0, 16384LL * 256, "px");
    next_x = tile.canvas_x_px + display.width_px;
    tile.has_window_px = r.read_int_pair("window_px", tile.window_x_px, tile.window_y_px,
                                         -kMaxScreenPx, kMaxScreenPx, "px");
    r.read_int_as("monitor", tile.monitor, 0, kMaxMonitor);
    wall.tiles.push_back(std::move(tile));
  }
}

}  // namespace

void read_wall(TableReader& root, const DisplayConfig& display, WallConfig& wall) {
  const toml::table* table = root.table("wall", Need::kRequired);
  if (!table) return;
  TableReader t(
      *table, "wall", root.diag(),
      {"rows", "columns", "tile_size_m", "bezel_m", "center_m", "yaw_deg", "pitch_deg", "tile"});
  if (!t.has("tile")) {
    read_grid(t, wall);
    return;
  }
  const auto tiles = t.table_array("tile");
  for (const char* key : kGridKeys) {
    if (t.has(key)) {
      t.fail(key, "wall." + std::string(key) +
                      " is a grid key but the wall lists [[wall.tile]] corners, expected either "
                      "the grid keys or explicit tiles");
    }
  }
  if (tiles.empty()) {
    t.fail("tile", "wall.tile is empty, expected at least one [[wall.tile]]");
    return;
  }
  read_explicit_tiles(t, tiles, display, wall);
}

void read_viewer(TableReader& root, ViewerConfig& viewer) {
  const toml::table* table = root.table("viewer");
  if (!table) return;
  TableReader t(*table, "viewer", root.diag(), {"eye_m", "right", "near_m", "far_m"});
  t.read_vec3("eye_m", viewer.eye_m, kPosition);
  read_direction(t, "right", viewer.right);
  // A near plane under a micrometre leaves no depth precision at all.
  t.read_double("near_m", viewer.near_m, Range{1e-6, 1e3, false, false, "m"});
  if (t.read_double("far_m", viewer.far_m, Range{0.0, 1e9, true, false, "m"}) &&
      !(viewer.far_m > viewer.near_m)) {
    t.fail("far_m", "viewer.far_m = " + format_number(viewer.far_m) +
                        " is not beyond viewer.near_m = " + format_number(viewer.near_m) +
                        ", expected far_m > near_m");
  }
}

void read_scene(TableReader& root, const std::string& source_path, SceneConfig& scene) {
  const toml::table* table = root.table("scene");
  if (!table) return;
  TableReader t(*table, "scene", root.diag(),
                {"builtin", "model", "scale", "mirror_depth", "light", "mirror"});
  if (t.read_string("builtin", scene.builtin)) {
    const auto& known = builtin_scene_names();
    if (std::find(known.begin(), known.end(), scene.builtin) == known.end()) {
      t.bad_choice("builtin", scene.builtin, std::vector<std::string_view>(known.begin(), known.end()));
    }
  }
  if (t.read_string("model", scene.model_path)) {
    scene.model_where = t.where("model");
    if (t.has("builtin")) {
      t.fail("model", "scene.model and scene.builtin are both given, expected one of them");
    }
    // Relative model paths are relative to the config file, not the working directory.
    const std::filesystem::path model(scene.model_path);
    if (model.is_relative()) {
      scene.model_path =
          (std::filesystem::path(source_path).parent_path() / model).lexically_normal().string();
    }
  }
  t.read_double("scale", scene.scale, Range{0.0, 1e6, true, false});
  t.read_int_as("mirror_depth", scene.mirror_depth, 0, 8, "levels");
  const auto lights = t.table_array("light");
  for (std::size_t i = 0; i < lights.size(); ++i) {
    TableReader l(*lights[i], "scene.light[" + std::to_string(i) + "]", root.diag(),
                  {"kind", "position_m", "direction", "color", "intensity", "casts_shadows"});
    LightConfig light;
    l.read_choice("kind", light.kind,
                  {{"point", LightKind::kPoint}, {"directional", LightKind::kDirectional}});
    l.read_vec3("position_m", light.position_m, kPosition);
    read_direction(l, "direction", light.direction);
    l.read_vec3("color", light.color, Range{0.0, 1e3});
    l.read_double("intensity", light.intensity, Range{0.0, 1e6});
    l.read_bool("casts_shadows", light.casts_shadows);
    scene.lights.push_back(light);
  }
  const auto mirrors = t.table_array("mirror");
  for (std::size_t i = 0; i < mirrors.size(); ++i) {
    const std::string path = "scene.mirror[" + std::to_string(i) + "]";
    TableReader m(*mirrors[i], path, root.diag(), {"center_m", "normal", "up", "size_m"});
    MirrorConfig mirror;
    m.read_vec3("center_m", mirror.center_m, kPosition);
    const bool has_normal = read_direction(m, "normal", mirror.normal);
    const bool has_up = read_direction(m, "up", mirror.up);
    if ((has_normal || has_up) && glm::length(glm::cross(mirror.normal, mirror.up)) < 1e-6) {
      m.fail(has_up ? "up" : "normal",
             path + ".up is parallel to its normal, expected an up direction across the mirror");
    }
    m.read_pair("size_m", mirror.width_m, mirror.height_m, Range{0.0, 1e4, true, false, "m"});
    scene.mirrors.push_back(mirror);
  }
}

}  // namespace wallsync::config
