#include "tests/render/test_configs.h"

#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>
#include <unistd.h>

#include "config/config_loader.h"
#include "config/wall_geometry.h"
#include "render/stitch.h"
#include "render/wall_renderer.h"

namespace wallsync::render::testing {

config::Config load_example(const std::string& name, std::uint32_t width, std::uint32_t height) {
  const std::string path = std::string(WALLSYNC_SOURCE_DIR) + "/config/examples/" + name;
  Result<config::Config> loaded = config::load_config(path);
  if (!loaded) {
    ADD_FAILURE() << loaded.error().to_string();
    std::abort();
  }
  config::Config c = std::move(loaded).value();
  const double sx = double(width) / c.display.width_px, sy = double(height) / c.display.height_px;
  c.display.width_px = width;
  c.display.height_px = height;
  if (c.wall.is_grid) {
    config::layout_grid(c.wall, c.display);
  } else {
    for (config::TileConfig& t : c.wall.tiles) {
      t.canvas_x_px = static_cast<std::int64_t>(std::llround(double(t.canvas_x_px) * sx));
      t.canvas_y_px = static_cast<std::int64_t>(std::llround(double(t.canvas_y_px) * sy));
    }
    config::layout_canvas(c.wall, c.display);
  }
  return c;
}

config::Config one_tile_config(const glm::dvec3& pa, const glm::dvec3& pb, const glm::dvec3& pc,
                               const glm::dvec3& eye, std::uint32_t width, std::uint32_t height) {
  config::Config c;
  c.display.width_px = width;
  c.display.height_px = height;
  c.wall.is_grid = false;
  config::TileConfig t;
  t.name = "t";
  t.pa = pa;
  t.pb = pb;
  t.pc = pc;
  c.wall.tiles.push_back(t);
  config::layout_canvas(c.wall, c.display);
  c.viewer.eye_m = eye;
  return c;
}

Comparison compare_away_from_edges(const config::Config& config, const Image& a, const Image& b,
                                   const std::vector<std::uint32_t>& ids_a,
                                   const std::vector<std::uint32_t>& ids_b, int tolerance) {
  Comparison out;
  const int w = a.width, h = a.height;
  const auto near_edge = [&](const std::vector<std::uint32_t>& ids, int x, int y) {
    const std::uint32_t id = ids[std::size_t(y) * w + x];
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int nx = x + dx, ny = y + dy;
        if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
        if (ids[std::size_t(ny) * w + nx] != id) return true;
      }
    return false;
  };
  for (std::uint32_t i = 0; i < config.wall.tiles.size(); ++i) {
    const config::PixelRect r = config::tile_pixel_rect(config, config::TileId{i});
    for (int y = int(r.y); y < int(r.y + r.height); ++y)
      for (int x = int(r.x); x < int(r.x + r.width); ++x) {
        if (near_edge(ids_a, x, y) || near_edge(ids_b, x, y)) {
          ++out.near_edge;
          continue;
        }
        ++out.compared;
        const int d = channel_difference(a.at(x, y), b.at(x, y));
        if (d > out.max_difference) out.max_difference = d;
        if (d > tolerance) ++out.mismatched;
      }
  }
  return out;
}

namespace {

// The tiles' id images placed on the canvas; gaps get an id no primitive has.
std::vector<std::uint32_t> stitch_ids(const config::Config& c,
                                      const std::vector<std::vector<std::uint32_t>>& tiles) {
  const auto cw = static_cast<std::size_t>(c.wall.canvas_width_px);
  std::vector<std::uint32_t> out(cw * static_cast<std::size_t>(c.wall.canvas_height_px),
                                 0xFFFFFFFFu);
  for (std::uint32_t i = 0; i < tiles.size(); ++i) {
    const config::PixelRect r = config::tile_pixel_rect(c, config::TileId{i});
    for (std::int64_t y = 0; y < r.height; ++y)
      for (std::int64_t x = 0; x < r.width; ++x)
        out[std::size_t(r.y + y) * cw + std::size_t(r.x + x)] =
            tiles[i][std::size_t(y * r.width + x)];
  }
  return out;
}

}  // namespace

Result<StitchProof> compare_stitched_tiles(WallRenderer& r, const config::Config& c,
                                           double scene_time_s, int eye, int tolerance) {
  const config::Eye which = r.eye_count() == 1
                                ? config::Eye::kCenter
                                : (eye == 0 ? config::Eye::kLeft : config::Eye::kRight);
  std::vector<Image> tiles;
  std::vector<std::vector<std::uint32_t>> tile_ids;
  for (std::size_t i = 0; i < r.tile_count(); ++i) {
    tiles.push_back(r.read_front(i, eye));
    tile_ids.push_back(r.read_front_ids(i, eye));
  }
  Result<Image> stitched = stitch_tiles(c, tiles);
  if (!stitched) return stitched.error();
  StitchProof proof;
  Result<Image> reference = r.render_canvas(scene_time_s, which, nullptr, &proof.reference_ids);
  if (!reference) return reference.error();
  proof.comparison = compare_away_from_edges(c, *stitched, *reference, stitch_ids(c, tile_ids),
                                             proof.reference_ids, tolerance);
  return proof;
}

namespace {

// Owner access to every folder first: a test may leave one read-only
// (image_test.cpp), and then its files could not be removed.
void remove_tree(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::error_code ec, ignored;
  fs::permissions(dir, fs::perms::owner_all, fs::perm_options::add, ignored);
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->is_directory(ignored) && !it->is_symlink(ignored))
      fs::permissions(it->path(), fs::perms::owner_all, fs::perm_options::add, ignored);
  fs::remove_all(dir, ignored);
}

// Never destroyed: the atexit handler below may run after static destructors.
std::vector<std::string>& made_dirs() {
  static auto* made = new std::vector<std::string>;
  return *made;
}

// At exit. Death tests' children leave with _exit, so they never run it and
// never remove a folder their parent still uses.
void remove_made_dirs() {
  for (const std::string& d : made_dirs()) remove_tree(d);
}

}  // namespace

std::string temp_dir() {
  static const bool registered = std::atexit(remove_made_dirs) == 0;
  (void)registered;
  std::string tmpl = (std::filesystem::temp_directory_path() / "wallsync-render-XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) std::abort();
  made_dirs().push_back(tmpl);
  return tmpl;
}

}  // namespace wallsync::render::testing
