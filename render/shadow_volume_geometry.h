// Stencil shadow-volume geometry on the CPU: facing, silhouettes, capped volumes
// extruded to infinity, and the decisions the volume pass needs (z-pass
// safety, whether a light's volumes can touch a frustum).
//
// Conventions. World space, double precision. A light is a projective point
// Lh: a point light (p, 1), a directional light (-d, 0) where d is the way its
// light travels. A face with outward normal n through vertex a faces the light
// ("lit") when dot(n, Lh.xyz) - Lh.w * dot(n, a) > 0; zero-area faces and faces
// exactly edge-on to the light count as unlit. A vertex p extruded to infinity
// is (p * Lh.w - Lh.xyz, 0): (p - L, 0) for a point light, (d, 0) for a
// directional one.
//
// The volume is a closed triangle mesh in homogeneous space whose triangles are
// counter-clockwise seen from outside (front faces face out), as the mesh's
// own faces are. Draw it with a projection whose far plane is at infinity
// (TileView::projection_infinite) or with GL_DEPTH_CLAMP, then
//   z-fail: back faces GL_INCR_WRAP on depth fail, front faces GL_DECR_WRAP on depth fail;
//   z-pass: front faces GL_INCR_WRAP on depth pass, back faces GL_DECR_WRAP on depth pass;
// a pixel is in shadow where the count is non-zero. Triangles are ordered light
// cap, dark cap, sides (ranges in ShadowVolume), so z-pass may draw sides only.
// A volume's model matrix may mirror (negative determinant): windings are fixed up.
// A point light inside the closed caster (winding number test) gets the
// mirror construction: near cap = the unlit faces reversed, so everything the
// light's rays reach only through the surface is in shadow (light_inside).
// Requires: the light is not on the caster's surface.
// Thread safety: pure functions on values.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "render/mesh.h"
#include "render/mesh_topology.h"

namespace wallsync::render {

struct ShadowLight {
  enum class Kind { kPoint, kDirectional };
  Kind kind = Kind::kPoint;
  glm::dvec3 position{0.0};              // point light, world space
  glm::dvec3 direction{0.0, -1.0, 0.0};  // directional: the way light travels (any length > 0)

  static ShadowLight point(const glm::dvec3& p) { return {Kind::kPoint, p, {0.0, -1.0, 0.0}}; }
  static ShadowLight directional(const glm::dvec3& d) { return {Kind::kDirectional, glm::dvec3(0.0), d}; }
  // (p, 1) or (-d, 0).
  glm::dvec4 homogeneous() const;
};

// Where volume vertices live. kWorld: ready for view * projection. kModel:
// the caster's own (welded) positions, bit-identical to the Mesh's floats, with
// the light taken into model space; draw with the instance's model matrix in
// the same shader expression as the scene (model * vec4(p, w) is right for
// w = 0 too) so the light cap's depths equal the caster's own and z-fail does
// not speckle lit faces.
enum class VolumeSpace { kWorld, kModel };

struct ShadowVolume {
  // [0, n): the caster's welded vertices, w = 1;
  // [n, 2n): the same vertices extruded to infinity, w = 0 (n = positions.size()).
  // Windings are counter-clockwise seen from outside in WORLD space in both
  // spaces: do not flip glFrontFace for a mirroring model matrix.
  std::vector<glm::dvec4> vertices;
  VolumeSpace space = VolumeSpace::kWorld;
  std::vector<std::uint32_t> indices;  // three per triangle
  // Triangle ranges in `indices` (in triangles): [0, light_cap), then dark cap, then sides.
  std::size_t light_cap_triangles = 0;  // the near cap (see light_inside)
  std::size_t dark_cap_triangles = 0;
  std::size_t side_triangles = 0;
  // Silhouette edges as welded vertex pairs (a, b), in the order the lit face runs them.
  std::vector<std::array<std::uint32_t, 2>> silhouette;
  std::vector<std::uint8_t> lit;  // per mesh triangle; collapsed triangles are 0
  bool light_inside = false;      // near cap made of the unlit faces, reversed
};

// Per mesh triangle, whether it faces the light (same rule as above).
std::vector<std::uint8_t> faces_lit(const MeshTopology& topology, const glm::dmat4& model,
                                    const ShadowLight& light);

// Requires: check_closed_manifold(topology).closed (aborts otherwise: callers
// route open meshes to the shadow map at load time).
ShadowVolume build_shadow_volume(const MeshTopology& topology, const glm::dmat4& model,
                                 const ShadowLight& light, VolumeSpace space = VolumeSpace::kWorld);

// The volume as float vertices for a GL vertex buffer (same order as `vertices`).
std::vector<glm::vec4> to_float_vertices(const ShadowVolume& volume);

struct CasterBounds {
  glm::dvec3 lo{0.0};
  glm::dvec3 hi{0.0};
  std::array<glm::dvec3, 8> corners() const;
};

// World-space bounds of mesh vertices under `model` (the 8 transformed corners'
// bounds would be looser; this is the exact bound of the vertices).
CasterBounds world_bounds(const Mesh& mesh, const glm::dmat4& model);

// The 4 world-space corners of the near-plane rectangle of view * projection:
// un-projected NDC (-1,-1,-1), (1,-1,-1), (1,1,-1), (-1,1,-1).
std::array<glm::dvec3, 4> near_plane_corners(const glm::dmat4& view, const glm::dmat4& projection);

// z-pass is safe for this tile and light when the near-plane rectangle is
// provably outside every shadow volume: the hull of the light and the rectangle
// (point light) or the rectangle swept towards the light (directional) is
// disjoint from every caster's bounds. Conservative: false when in doubt.
bool z_pass_safe(const std::array<glm::dvec3, 4>& near_corners, const ShadowLight& light,
                 const std::vector<CasterBounds>& caster_bounds);

// Whether any caster's shadow region (its bounds swept away from the light to
// infinity) can meet the frustum of view * projection (finite or infinite far
// plane). False means the light's volume pass can be skipped for the tile.
bool shadows_may_touch_frustum(const glm::dmat4& view, const glm::dmat4& projection,
                               const ShadowLight& light, const std::vector<CasterBounds>& caster_bounds);

// A scissor rectangle in GL window coordinates (origin bottom-left, as
// glScissor takes it), for the per-light stencil clear.
struct ScissorRect {
  int x = 0;
  int y = 0;  // from the bottom row
  int width = 0;
  int height = 0;
  bool empty() const { return width <= 0 || height <= 0; }
};

// Conservative screen bounds of every caster's shadow region (bounds swept away
// from the light to infinity) for a width x height tile: the projected hull of
// the box corners and the vanishing points of the sweep directions, grown by
// one pixel and clipped to the tile. The whole tile when part of a region lies
// behind the eye or reaches the horizon of a sweep; empty when nothing shows.
ScissorRect shadow_scissor(const glm::dmat4& view, const glm::dmat4& projection, int width, int height,
                           const ShadowLight& light, const std::vector<CasterBounds>& caster_bounds);

}  // namespace wallsync::render
