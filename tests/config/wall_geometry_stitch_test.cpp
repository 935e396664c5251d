// The tiles' frusta stitch into the full-wall frustum: shared pixel lattice,
// bezel gaps, and identical canvas pixels through either view.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "config/wall_geometry.h"
#include "tests/config/geometry_test_util.h"

namespace wallsync::config {
namespace {

using testing::canvas_pixel;
using testing::GridSpec;
using testing::make_grid_config;
using testing::ray_hit;
using testing::tile_pixel;
using testing::wall_axes;

// Pixel positions here are a few thousand px from doubles with 53-bit
// mantissas; the chain P * V * p and its inverse loses maybe 1e3 ulps, i.e.
// ~1e-9 px. 1e-6 px leaves room for that and is still 5e5 times smaller than
// the 0.5 px rounding offset a wrong (physical-corner) tile frustum would show.
constexpr double kTolPx = 1e-6;

// A 3x4 wall with bezels that land on fractional pixels, yawed and pitched,
// seen from off-centre.
GridSpec tilted_bezel_wall() {
  GridSpec s;
  s.rows = 3;
  s.columns = 4;
  s.width_px = 1920;
  s.height_px = 1200;
  s.tile_width_m = 0.712;
  s.tile_height_m = 0.445;
  s.bezel_x_m = 0.0117;  // 31.55 px per gap
  s.bezel_y_m = 0.0093;  // 25.08 px per gap
  s.center_m = {0.4, 1.7, -0.8};
  s.yaw_deg = 27.0;
  s.pitch_deg = -11.0;
  s.eye_m = {1.1, 1.35, 1.6};
  return s;
}

TEST(WallStitchTest, TileCornerRaysHitTheirPixelRectOnTheFullCanvas) {
  const Config c = make_grid_config(tilted_bezel_wall());
  const TileView full = full_wall_view(c);
  const TileConfig& t0 = c.wall.tiles[0];
  const glm::dvec3 normal = glm::normalize(glm::cross(t0.pb - t0.pa, t0.pc - t0.pa));
  for (std::uint32_t i = 0; i < c.wall.tiles.size(); ++i) {
    const TileView v = tile_view(c, TileId{i});
    const PixelRect r = tile_pixel_rect(c, TileId{i});
    for (int cx = -1; cx <= 1; cx += 2) {
      for (int cy = -1; cy <= 1; cy += 2) {
        const glm::dvec3 hit = ray_hit(v, cx, cy, t0.pa, normal);
        const glm::dvec2 px = testing::ndc_to_pixel(testing::project(full, hit), 0, 0,
                                                    static_cast<double>(c.wall.canvas_width_px),
                                                    static_cast<double>(c.wall.canvas_height_px));
        const double want_x = static_cast<double>(cx < 0 ? r.x : r.x + r.width);
        const double want_y = static_cast<double>(cy > 0 ? r.y : r.y + r.height);
        EXPECT_NEAR(px.x, want_x, kTolPx) << "tile " << i << " corner " << cx << "," << cy;
        EXPECT_NEAR(px.y, want_y, kTolPx) << "tile " << i << " corner " << cx << "," << cy;
      }
    }
  }
}

TEST(WallStitchTest, OuterTileCornersAreTheFullWallCorners) {
  const Config c = make_grid_config(tilted_bezel_wall());
  const TileView full = full_wall_view(c);
  const TileConfig& t0 = c.wall.tiles[0];
  const glm::dvec3 n = glm::normalize(glm::cross(t0.pb - t0.pa, t0.pc - t0.pa));
  const auto last = static_cast<std::uint32_t>(c.wall.tiles.size() - 1);
  // Metres on a ~3 m wall: 1e-9 m is ~1e-6 px at ~2700 px/m.
  const double tol_m = 1e-9;
  const glm::dvec3 a = ray_hit(full, -1, 1, t0.pa, n);
  const glm::dvec3 b = ray_hit(tile_view(c, TileId{0}), -1, 1, t0.pa, n);
  EXPECT_LT(glm::length(a - b), tol_m);
  const glm::dvec3 e = ray_hit(full, 1, -1, t0.pa, n);
  const glm::dvec3 f = ray_hit(tile_view(c, TileId{last}), 1, -1, t0.pa, n);
  EXPECT_LT(glm::length(e - f), tol_m);
  // And tile r0c0's top-left is its exact physical corner (the lattice anchor).
  EXPECT_LT(glm::length(b - t0.pc), tol_m);
}

TEST(WallStitchTest, NeighbourEdgeRaysMeetAcrossTheBezel) {
  const GridSpec s = tilted_bezel_wall();
  const Config c = make_grid_config(s);
  const testing::WallAxes ax = wall_axes(s.yaw_deg, s.pitch_deg);
  const double px_per_m_x = s.width_px / s.tile_width_m;
  const double px_per_m_y = s.height_px / s.tile_height_m;
  const glm::dvec3 p0 = c.wall.tiles[0].pa;
  for (int row = 0; row < s.rows; ++row) {
    for (int col = 0; col < s.columns; ++col) {
      const auto id = static_cast<std::uint32_t>(row * s.columns + col);
      const TileView v = tile_view(c, TileId{id});
      if (col + 1 < s.columns) {
        const TileView w = tile_view(c, TileId{id + 1});
        const glm::dvec3 gap =
            ray_hit(w, -1, 0.3, p0, ax.normal) - ray_hit(v, 1, 0.3, p0, ax.normal);
        const auto gap_px = static_cast<double>(c.wall.tiles[id + 1].canvas_x_px -
                                                c.wall.tiles[id].canvas_x_px - s.width_px);
        // The gap is along the wall's right axis, exactly the rounded canvas gap ...
        EXPECT_NEAR(glm::dot(gap, ax.right), gap_px / px_per_m_x, 1e-9);
        EXPECT_NEAR(glm::dot(gap, ax.up), 0.0, 1e-9);
        // ... which is the physical bezel to within one pixel (two roundings of <= 0.5 px).
        EXPECT_NEAR(glm::dot(gap, ax.right), s.bezel_x_m, 1.0 / px_per_m_x);
      }
      if (row + 1 < s.rows) {
        const auto below = id + static_cast<std::uint32_t>(s.columns);
        const TileView w = tile_view(c, TileId{below});
        const glm::dvec3 gap =
            ray_hit(v, -0.4, -1, p0, ax.normal) - ray_hit(w, -0.4, 1, p0, ax.normal);
        const auto gap_px = static_cast<double>(c.wall.tiles[below].canvas_y_px -
                                                c.wall.tiles[id].canvas_y_px - s.height_px);
        EXPECT_NEAR(glm::dot(gap, ax.up), gap_px / px_per_m_y, 1e-9);
        EXPECT_NEAR(glm::dot(gap, ax.right), 0.0, 1e-9);
        EXPECT_NEAR(glm::dot(gap, ax.up), s.bezel_y_m, 1.0 / px_per_m_y);
      }
    }
  }
}

// Random points on each tile's physical active area (built from the axes the
// header documents, not from the library's lattice) land on the same canvas
// pixel through the tile's frustum and through the full-wall frustum.
void expect_same_pixels(const GridSpec& s, int points_per_tile, unsigned seed) {
  const Config c = make_grid_config(s);
  const testing::WallAxes ax = wall_axes(s.yaw_deg, s.pitch_deg);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (std::uint32_t i = 0; i < c.wall.tiles.size(); ++i) {
    const TileConfig& t = c.wall.tiles[i];
    for (int k = 0; k < points_per_tile; ++k) {
      const glm::dvec3 p =
          t.pa + unit(rng) * s.tile_width_m * ax.right + unit(rng) * s.tile_height_m * ax.up;
      const glm::dvec2 via_tile = tile_pixel(c, TileId{i}, p);
      const glm::dvec2 via_full = canvas_pixel(c, p);
      ASSERT_NEAR(via_tile.x, via_full.x, kTolPx) << t.name << " point " << k;
      ASSERT_NEAR(via_tile.y, via_full.y, kTolPx) << t.name << " point " << k;
      // The tile's image sits within half a pixel of its physical place.
      const PixelRect r = tile_pixel_rect(c, TileId{i});
      EXPECT_GT(via_tile.x, static_cast<double>(r.x) - 0.5 - kTolPx);
      EXPECT_LT(via_tile.x, static_cast<double>(r.x + r.width) + 0.5 + kTolPx);
      EXPECT_GT(via_tile.y, static_cast<double>(r.y) - 0.5 - kTolPx);
      EXPECT_LT(via_tile.y, static_cast<double>(r.y + r.height) + 0.5 + kTolPx);
    }
  }
}

TEST(WallStitchTest, WallPointsMapToTheSameCanvasPixelThroughTileAndFullWall) {
  expect_same_pixels(tilted_bezel_wall(), 200, 1);
}

TEST(WallStitchTest, SamePixelsWithoutBezelsOrRotation) {
  GridSpec s;
  s.rows = 2;
  s.columns = 2;
  expect_same_pixels(s, 200, 2);
}

TEST(WallStitchTest, SamePixelsOnAWideWallWithHalfPixelBezels) {
  GridSpec s;
  s.rows = 1;
  s.columns = 9;
  s.width_px = 1000;
  s.height_px = 1000;
  s.tile_width_m = 1.0;
  s.tile_height_m = 1.0;
  s.bezel_x_m = 0.0005;  // 0.5 px: every rounding is a tie or close to one
  s.yaw_deg = -40.0;
  s.eye_m = {-2.0, 1.0, 3.0};
  expect_same_pixels(s, 100, 3);
}

TEST(WallStitchTest, TrackedEyeViewsStillShareTheCanvasLattice) {
  const Config c = make_grid_config(tilted_bezel_wall());
  const glm::dvec3 head{-0.7, 1.9, 0.9};  // a tracked head, not the configured eye
  const TileView full = full_wall_view(c, head);
  const testing::WallAxes ax = wall_axes(27.0, -11.0);
  for (std::uint32_t i = 0; i < c.wall.tiles.size(); ++i) {
    const TileView v = tile_view(c, TileId{i}, head);
    EXPECT_EQ(v.eye_m, head);
    const PixelRect r = tile_pixel_rect(c, TileId{i});
    const glm::dvec3 p = c.wall.tiles[i].pa + 0.3 * c.wall.tile_width_m * ax.right +
                         0.8 * c.wall.tile_height_m * ax.up;
    const glm::dvec2 a = testing::ndc_to_pixel(
        testing::project(v, p), static_cast<double>(r.x), static_cast<double>(r.y),
        static_cast<double>(r.width), static_cast<double>(r.height));
    const glm::dvec2 b = testing::ndc_to_pixel(testing::project(full, p), 0, 0,
                                               static_cast<double>(c.wall.canvas_width_px),
                                               static_cast<double>(c.wall.canvas_height_px));
    EXPECT_NEAR(a.x, b.x, kTolPx) << c.wall.tiles[i].name;
    EXPECT_NEAR(a.y, b.y, kTolPx) << c.wall.tiles[i].name;
  }
  // The Eye overloads are the explicit-eye ones at eye_position.
  const glm::dmat4 l1 = tile_view(c, TileId{5}, Eye::kLeft).projection;
  const glm::dmat4 l2 = tile_view(c, TileId{5}, eye_position(c, Eye::kLeft)).projection;
  EXPECT_EQ(l1, l2);
}

TEST(WallStitchTest, TilesAndGapsCoverTheCanvasWithoutOverlap) {
  const Config c = make_grid_config(tilted_bezel_wall());
  // Every tile lies inside the canvas; neighbours never overlap and leave a gap
  // of the rounded bezel width.
  for (const TileConfig& t : c.wall.tiles) {
    EXPECT_GE(t.canvas_x_px, 0);
    EXPECT_LE(t.canvas_x_px + c.display.width_px, c.wall.canvas_width_px);
    EXPECT_LE(t.canvas_y_px + c.display.height_px, c.wall.canvas_height_px);
  }
  const double gap_px = c.wall.bezel_x_m * c.display.width_px / c.wall.tile_width_m;
  for (int col = 1; col < c.wall.columns; ++col) {
    const std::int64_t gap =
        c.wall.tiles[col].canvas_x_px - c.wall.tiles[col - 1].canvas_x_px - c.display.width_px;
    EXPECT_GE(gap, 0);
    EXPECT_LE(std::abs(static_cast<double>(gap) - gap_px), 1.0);
  }
}

}  // namespace
}  // namespace wallsync::config
