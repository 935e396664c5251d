// CPU point-sampling of projected triangles, shared by the Warnock oracle and
// its brute-force reference.
//
// Conventions (the GL comparison depends on them):
// - Pixel space: x right, y DOWN, row 0 is the top row; pixel (x, y) covers
//   [x, x+1) x [y, y+1) and is sampled at its centre (x + 0.5, y + 0.5).
//   x_px = (ndc_x + 1) / 2 * width, y_px = (1 - ndc_y) / 2 * height. GL's
//   window origin is bottom-left, so GL read-back row r is row height-1-r here.
// - Depth: window depth z_win = (ndc_z + 1) / 2 in [0, 1], as GL writes it with
//   glDepthRange(0, 1); smaller is nearer. z_win is affine in pixel space over
//   a triangle, so each polygon carries its depth plane.
// - Vertices are snapped to 1/256 px after projection, as rasterizers do.
// - Clipping: in homogeneous clip space against the near (z >= -w) and far
//   (z <= w) planes, as GL does; x and y are not clipped (guard band).
// - Fill rule: a centre exactly on an edge belongs to the polygon only for a
//   top edge (horizontal, interior below) or a left edge (interior to its
//   right), in this y-down image (Direct3D's top-left rule). GL leaves the tie
//   rule to the implementation; ties are within any epsilon of an edge, so they
//   are flagged ambiguous and a comparison with GL excludes them.
// - Visibility: nearest depth wins; at equal depth the first in draw order
//   (instance order, then triangle order) wins, as with GL_LESS.
// - Ambiguous pixel: its centre is within edge_epsilon_px of the boundary of a
//   polygon that could be visible there (depth <= nearest + depth_epsilon), or
//   the two nearest covering depths are within depth_epsilon.
// Thread safety: pure functions on values.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec2.hpp>

#include "render/mesh.h"

namespace wallsync::render {

inline constexpr int kMaxPolygonVertices = 5;  // a triangle clipped by near and far

struct RasterOptions {
  // llvmpipe snaps vertices to 1/256 px and interpolates depth in float; these
  // margins cover that with room to spare.
  double edge_epsilon_px = 0.01;
  double depth_epsilon = 1e-5;  // in window-depth units
  bool cull_back_faces = false;  // GL_CULL_FACE with GL_BACK, counter-clockwise front faces
};

// A triangle after clipping and projection: a convex polygon in pixel space
// whose vertices run so that the interior is on the positive side of every edge.
struct ScreenPolygon {
  std::uint32_t id = 0;  // primitive id
  int count = 0;
  std::array<glm::dvec2, kMaxPolygonVertices> v{};
  std::array<bool, kMaxPolygonVertices> top_left{};  // edge v[i] -> v[i+1] owns its ties
  double depth_a = 0, depth_b = 0, depth_c = 0;      // z_win = a x + b y + c
  double x_min = 0, x_max = 0, y_min = 0, y_max = 0;  // pixel-space bounds
  bool back_facing = false;                            // clockwise in GL's window space

  double depth_at(double x, double y) const { return depth_a * x + depth_b * y + depth_c; }
  // Signed distance in pixels from edge i's line, positive inside.
  double edge_distance(int i, double x, double y) const;
  // Point sample with the fill rule.
  bool covers(double x, double y) const;
  // Within eps of the boundary: inside or outside by less than eps from every
  // edge line, less than eps from one, and within the bounds grown by eps.
  bool near_boundary(double x, double y, double eps) const;
};

// Every triangle of every instance, in draw order, clipped and projected with
// view_projection (= projection * view) to a width x height pixel grid.
// Zero-area projections (and back faces when culling) are left out.
// Requires: valid meshes (indices in range), width and height > 0.
std::vector<ScreenPolygon> project_scene(const std::vector<Mesh>& meshes,
                                         const std::vector<MeshInstance>& instances,
                                         const glm::dmat4& view_projection, int width, int height,
                                         const RasterOptions& options = {});

// Why a pixel is ambiguous (bits of IdImage::ambiguous and PixelSample::ambiguous).
inline constexpr std::uint8_t kAmbiguousEdge = 1;   // centre within edge_epsilon_px of an edge
inline constexpr std::uint8_t kAmbiguousDepth = 2;  // two nearest depths within depth_epsilon

struct IdImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint32_t> ids;       // row-major, top row first; 0 = nothing
  // Non-zero where a GL comparison should not count: kAmbiguousEdge and/or kAmbiguousDepth.
  std::vector<std::uint8_t> ambiguous;
  std::vector<float> depth;             // window depth of the visible polygon; 1 = nothing
  std::size_t ambiguous_count = 0;

  std::uint32_t at(int x, int y) const { return ids[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)]; }
};

// The result of sampling one pixel centre against some polygons.
struct PixelSample {
  std::uint32_t id = 0;
  std::uint8_t ambiguous = 0;  // kAmbiguousEdge | kAmbiguousDepth
  double depth = 1.0;
};
PixelSample sample_pixel(const std::vector<ScreenPolygon>& polygons,
                         const std::vector<std::uint32_t>& candidates, double x, double y,
                         const RasterOptions& options);

// The simplest oracle: every pixel centre against every polygon.
IdImage reference_id_image(const std::vector<ScreenPolygon>& polygons, int width, int height,
                           const RasterOptions& options = {});

// GL read-back rows (bottom first) to this image's order (top first), or back.
template <typename T>
std::vector<T> flip_rows(const std::vector<T>& image, int width, int height) {
  std::vector<T> out(image.size());
  const auto w = static_cast<std::size_t>(width);
  for (std::size_t y = 0; y < static_cast<std::size_t>(height); ++y)
    for (std::size_t x = 0; x < w; ++x) out[(static_cast<std::size_t>(height) - 1 - y) * w + x] = image[y * w + x];
  return out;
}

}  // namespace wallsync::render
