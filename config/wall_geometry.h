// Wall geometry: per-tile frusta by Kooima's generalized perspective projection.
//
// Screen corners pa (lower-left), pb (lower-right), pc (upper-left) and an eye
// position give an asymmetric frustum; the matrices follow OpenGL conventions
// (right-handed eye space, clip z in [-w, w]). Everything is double precision;
// render/ converts to float at the GL boundary.
// Thread safety: pure functions.
#pragma once

#include <cstdint>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "config/config.h"

namespace wallsync::config {

enum class Eye { kCenter, kLeft, kRight };

struct PixelRect {
  std::int64_t x = 0;  // top-left on the full-wall canvas
  std::int64_t y = 0;
  std::int64_t width = 0;
  std::int64_t height = 0;
};

// Near-plane extents of an off-axis frustum (glFrustum's l, r, b, t at n).
struct FrustumExtents {
  double left = 0, right = 0, bottom = 0, top = 0, near = 0, far = 0;
};

struct TileView {
  glm::dmat4 view{1.0};                  // room → eye space (rotation to the screen basis, then translate)
  glm::dmat4 projection{1.0};            // finite far plane
  glm::dmat4 projection_infinite{1.0};   // far plane at infinity, for shadow volumes
  FrustumExtents extents;
  glm::dvec3 eye_m{0.0};
};

// Grid walls: fills wall.tiles (names "r{row}c{col}", corners, canvas
// positions, row-major, row 0 at the top) and the canvas size from the grid
// fields and the per-tile resolution. Bezel gaps appear on the canvas at the
// tiles' pixel density, rounded to whole pixels. Requires: wall.is_grid and
// validated (positive) sizes. Called by the loader.
void layout_grid(WallConfig& wall, const DisplayConfig& display);

// Explicit-corner walls: sets the canvas size to enclose every tile's pixel
// rectangle (tiles keep the canvas positions the config gave). Called by the loader.
void layout_canvas(WallConfig& wall, const DisplayConfig& display);

// The eye position for `eye`, offset by half the eye separation along viewer.right.
glm::dvec3 eye_position(const Config& config, Eye eye);

// Kooima's projection for a screen and an eye. Requires: pa, pb, pc not collinear,
// eye not in the screen plane, 0 < near < far.
TileView kooima_view(const glm::dvec3& pa, const glm::dvec3& pb, const glm::dvec3& pc,
                     const glm::dvec3& eye, double near_m, double far_m);

// The frustum of one tile (or, for a planar grid wall, of the whole wall with
// `full_wall_view`) for the given eye.
TileView tile_view(const Config& config, TileId tile, Eye eye = Eye::kCenter);
PixelRect tile_pixel_rect(const Config& config, TileId tile);

// Planar walls only (grid form): the frustum of the whole canvas, bezel gaps
// included, so that a stitched image of tiles matches it pixel for pixel.
TileView full_wall_view(const Config& config, Eye eye = Eye::kCenter);

}  // namespace wallsync::config
