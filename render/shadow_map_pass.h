// Shadow-map fallback for casters that cannot have stencil volumes: meshes
// that are not closed 2-manifolds (open, non-manifold, degenerate) and
// alpha-tested "fence" meshes.
//
// Each shadow-casting light with such casters gets one map per frame: a cube
// map (six 90-degree faces) around a point light, or an orthographic map
// along a directional light that covers the fallback casters' bounding
// sphere. The map stores, per texel, the distance to the nearest fallback
// caster (R32F: Euclidean distance from a point light, distance along the
// direction for a directional one), so the lit pass compares distances
// directly, at a point lifted off the surface along its normal (lit_pass.cpp).
// Both faces of every caster triangle are drawn: open meshes have no inside.
// Requires: a current GL context. Thread safety: none.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include <epoxy/gl.h>

#include "config/result.h"
#include "render/lit_pass.h"
#include "render/pass_graph.h"
#include "render/shader_program.h"
#include "render/shadow_volume_geometry.h"

namespace wallsync::render {

class ShadowMap {
 public:
  static Result<ShadowMap> create(int size);
  ShadowMap() = default;
  ~ShadowMap();
  ShadowMap(ShadowMap&& other) noexcept;
  ShadowMap& operator=(ShadowMap&& other) noexcept;
  ShadowMap(const ShadowMap&) = delete;
  ShadowMap& operator=(const ShadowMap&) = delete;

  // Draws the instances `casters` of `frame` as seen from `light`.
  // Requires: bounds[i] are the world bounds of casters[i]; at least one caster.
  void render(const FrameState& frame, const SceneGpu& gpu, const Light& light,
              const std::vector<std::size_t>& casters, const std::vector<CasterBounds>& bounds);
  const ShadowMapBinding& binding() const { return binding_; }

 private:
  void release();
  int size_ = 0;
  ShaderProgram program_;
  GLuint cube_ = 0, flat_ = 0, depth_ = 0;
  std::array<GLuint, 7> fbos_{};  // six cube faces, then the flat map
  ShadowMapBinding binding_;
};

}  // namespace wallsync::render
