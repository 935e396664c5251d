// Wall geometry: per-tile frusta by Kooima's generalized perspective projection.
//
// Screen corners pa (lower-left), pb (lower-right), pc (upper-left) and an eye
// position give an asymmetric frustum; the matrices follow OpenGL conventions
// (right-handed eye space, clip z in [-w, w]) and are written out here, so no
// GLM configuration macro changes them. Everything is double precision;
// render/ converts to float at the GL boundary.
// Thread safety: pure functions.
//
// Grid walls. The wall's own frame is x = right, y = up, z = normal (the side
// it faces). It is placed by M = Ry(yaw) * Rx(pitch), both right-handed, then
// translated to center_m: yaw 0 faces +z with right = +x; positive yaw turns
// the normal from +z towards +x; positive pitch tilts the top edge towards the
// side the wall faces (the normal dips downwards).
//
// Exact and rounded. TileConfig::pa/pb/pc are the exact physical active areas.
// Canvas positions are whole pixels: with px_per_m = tile pixels / tile metres
// per axis, a tile's origin is col * width_px + round(col * bezel_x_m * px_per_m_x)
// (same for rows), i.e. round(col * (tile_w + bezel_x) * px_per_m_x) computed
// without losing the exact integer part. The canvas ends at the last tile.
// Projection uses one pixel lattice: canvas pixel coordinate (u, v) (x right,
// y down, continuous) is the wall-plane point
//   left_edge + (u / px_per_m_x) * right - (v / px_per_m_y) * up,
// anchored at the top-left corner of tile r0c0's active area. The full-wall
// frustum spans exactly canvas_width_px x canvas_height_px of that lattice, and
// a grid tile's frustum spans exactly its pixel rectangle of it. So a stitched
// image matches the full-wall image pixel for pixel (to ~1e-9 px in double), and
// each tile's projected image sits at most 0.5 px per axis from its physical
// position (tile r0c0: exactly; the rounding error does not accumulate).
//
// Parallelogram screens (explicit corners whose edges are not perpendicular):
// the view uses the orthonormal basis vr = normalize(pb - pa),
// vn = normalize(vr x (pc - pa)), vu = vn x vr, and the projection adds an x-shear so that all four
// corners (pd = pb + pc - pa included) land exactly on the NDC corners.
#pragma once

#include <cstdint>
#include <utility>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "config/config.h"
#include "config/result.h"

namespace wallsync::config {

enum class Eye { kCenter, kLeft, kRight };

struct PixelRect {
  std::int64_t x = 0;  // top-left on the full-wall canvas
  std::int64_t y = 0;
  std::int64_t width = 0;
  std::int64_t height = 0;
};

// Near-plane extents of an off-axis frustum (glFrustum's l, r, b, t at n).
// For a parallelogram screen, l/r are the bottom edge's ends, b/t the heights of
// pa and pc along vu, and `shear` the screen's x shift per unit of y
// (dot(vr, pc - pa) / dot(vu, pc - pa)); it is 0 for a rectangle.
struct FrustumExtents {
  double left = 0, right = 0, bottom = 0, top = 0, near = 0, far = 0;
  double shear = 0;
};

struct TileView {
  glm::dmat4 view{1.0};        // room → eye space (rotation to the screen basis, then translate)
  glm::dmat4 projection{1.0};  // finite far plane
  // Far plane at infinity, for shadow volumes: Lengyel's tweaked matrix with
  // kInfiniteEpsilon, so points at infinity (w = 0) inside the frustum land at
  // z/w = 1 - epsilon and do not clip.
  glm::dmat4 projection_infinite{1.0};
  FrustumExtents extents;
  glm::dvec3 eye_m{0.0};
};

inline constexpr double kInfiniteEpsilon = 2.4e-7;  // 2^-22: still > 0 after float conversion

// Grid walls: fills wall.tiles (names "r{row}c{col}", corners, canvas
// positions, row-major, row 0 at the top) and the canvas size from the grid
// fields and the per-tile resolution. Bezel gaps appear on the canvas at the
// tiles' pixel density, rounded to whole pixels. Requires: wall.is_grid and
// validated (positive) sizes. Called by the loader.
void layout_grid(WallConfig& wall, const DisplayConfig& display);

// The largest canvas side either wall form may have (explicit canvas_px are
// capped the same): pixel coordinates then fit an int everywhere downstream.
inline constexpr std::int64_t kMaxCanvasPx = 16384LL * 256;
// The canvas width and height layout_grid would give, unrounded, so the loader
// can refuse an oversized grid before laying it out. Same requirements.
std::pair<double, double> grid_canvas_size_px(const WallConfig& wall, const DisplayConfig& display);

// Explicit-corner walls: sets the canvas size to enclose every tile's pixel
// rectangle (tiles keep the canvas positions the config gave; the canvas starts
// at (0, 0), so its size is the largest right and bottom edge). Requires:
// canvas positions >= 0. Called by the loader.
void layout_canvas(WallConfig& wall, const DisplayConfig& display);

// The eye position for `eye`, offset by half the eye separation along viewer.right.
glm::dvec3 eye_position(const Config& config, Eye eye);

// Kooima's projection for a screen and an eye: view = M^T * T(-eye) (M's
// columns vr, vu, vn), projection = frustum(l, r, b, t, n, f) (* shear).
// Requires: pa, pb, pc not collinear, eye strictly on the side the screen
// faces (vn side; not in its plane), 0 < near < far, all finite. A violation
// is a bug and aborts; validate_views turns these into errors for configs.
TileView kooima_view(const glm::dvec3& pa, const glm::dvec3& pb, const glm::dvec3& pc,
                     const glm::dvec3& eye, double near_m, double far_m);

// The frustum of one tile (or, for a planar grid wall, of the whole wall with
// `full_wall_view`) for the given eye. Grid tiles take their projection corners
// from the canvas pixel lattice (see the top of this file); explicit tiles use
// pa/pb/pc as given. Requires: the config passed validate_views; tile exists.
TileView tile_view(const Config& config, TileId tile, Eye eye = Eye::kCenter);
// The same for an eye anywhere (a tracked head): render code must use this,
// not kooima_view on pa/pb/pc, or grid tiles stop sharing the canvas lattice.
// Requires: the eye in front of the tile's screen.
TileView tile_view(const Config& config, TileId tile, const glm::dvec3& eye_m);
// The tile's rectangle on the full-wall canvas: its canvas position and the
// display resolution.
PixelRect tile_pixel_rect(const Config& config, TileId tile);

// Planar walls only (grid form): the frustum of the whole canvas, bezel gaps
// included, so that a stitched image of tiles matches it pixel for pixel.
// Requires: config.wall.is_grid (calling it for an explicit wall aborts).
TileView full_wall_view(const Config& config, Eye eye = Eye::kCenter);
TileView full_wall_view(const Config& config, const glm::dvec3& eye_m);

// Checks what kooima_view requires for every tile and every eye the config
// uses (the centre eye; left and right too in quad stereo): corners finite and
// not collinear, the eye in front of the screen, 0 < near < far. The error names
// the tile and carries its `where`. For the loader, after layout_grid/layout_canvas.
Status validate_views(const Config& config);
// The same for a tracked head `head_offset_m` away from the configured eye
// (a FrameStart's pose), so a pose behind a screen is an error, not an abort.
Status validate_views(const Config& config, const glm::dvec3& head_offset_m);

}  // namespace wallsync::config
