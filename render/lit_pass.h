// Ambient and per-light additive shading for the stencil pipeline.
//
// The multi-pass lighting of the classic stencil-shadow pipeline: one ambient
// pass lays down depth, ids and ambient colour; then each light adds its
// Blinn-Phong term with depth test EQUAL, only where the stencil says "lit".
// Both passes use one program (same vertex shader, `invariant gl_Position`),
// so the EQUAL test sees bit-identical depths.
// A Reflection carries what a pass drawn inside a planar mirror needs: the
// reflection matrix applied to the world, the clip plane at the mirror
// (gl_ClipDistance[0]) and the flipped winding (glFrontFace(GL_CW)).
// Requires: a current GL context. Thread safety: none.
#pragma once

#include <cstdint>

#include <glm/mat4x4.hpp>
#include <glm/vec4.hpp>

#include "config/result.h"
#include "render/pass_graph.h"
#include "render/shader_program.h"

namespace wallsync::render {

struct Reflection {
  glm::mat4 matrix{1.0f};      // world -> reflected world (identity: no mirror)
  glm::vec4 clip_plane{0.0f};  // keep dot(plane, (p_reflected, 1)) >= 0; zero: no clipping
  bool flip_winding = false;   // odd number of reflections
  int level = 0;               // mirror recursion level (stencil level bits)
};

// Which stencil values the lit pass accepts: (stencil & mask) == ref.
struct StencilGate {
  bool enabled = false;
  std::uint32_t ref = 0;
  std::uint32_t mask = 0xFF;
};

// A light's shadow map as the lit shader samples it (see shadow_map_pass.h).
struct ShadowMapBinding {
  int kind = 0;  // 0: none, 1: cube (point light), 2: 2D (directional light)
  unsigned texture = 0;
  glm::mat4 light_view_projection{1.0f};  // 2D maps: world -> light clip space
  float texel_angle = 0.0f;               // radians (cube) or world units (2D) per texel
};

class LitProgram {
 public:
  static Result<LitProgram> create();
  const ShaderProgram& program() const { return program_; }

 private:
  ShaderProgram program_;
};

// Sets target, viewport, scissor to the view, cull/winding for `reflection`,
// and the program's per-view uniforms.
void begin_lit_state(const PassContext& ctx, const LitProgram& lit, const Reflection& reflection);

// Ambient colour, depth (LESS, written) and ids of every visible instance.
// `stencil`: where drawing is allowed (mirror levels), or disabled.
void draw_ambient(const PassContext& ctx, const LitProgram& lit, const Reflection& reflection,
                  const StencilGate& stencil);

// Adds light `light` where depth equals and the stencil gate passes.
void draw_lit(const PassContext& ctx, const LitProgram& lit, const Reflection& reflection,
              std::size_t light, const StencilGate& stencil, const ShadowMapBinding& map);

// Every instance drawn with the current program's u_model/u_normal_matrix,
// instance-visible ones only when `cull` (mirror views do not cull).
void draw_instances(const PassContext& ctx, const ShaderProgram& p, const glm::mat4& reflect,
                    bool cull, bool with_material);

}  // namespace wallsync::render
