// The passes of the base pipeline and the default pass graph.
//
//   clear           writes colour, depth, stencil, ids   scissored to the view
//   surface         writes colour, depth, ids            Blinn-Phong, all lights, no shadows
//   mirror_surface  reads depth; writes colour, depth, ids   if a mirror is in the frustum
//
// Each function sets all the GL state it relies on (see pass_graph.h). The
// stencil passes (shadow volumes, mirror reflections) insert themselves
// between these by name into the graph that make_default_pass_graph builds.
// Requires: a current GL context; ctx.target bound is not assumed.
// Thread safety: none.
#pragma once

#include <cstdint>

#include <glm/mat4x4.hpp>

#include "render/lit_pass.h"
#include "render/pass_graph.h"

namespace wallsync::render {

// What a mirror drawn as a plain surface is made of.
inline const Material kMirrorSurfaceMaterial{glm::vec3(0.35f, 0.4f, 0.45f), glm::vec3(0.9f),
                                             128.0f};

// Sets the state every base pass starts from: target bound, viewport and
// scissor to the view, depth test LESS with writes, back-face culling (CCW
// front), no blending, no stencil, no clip distance, all colour channels written.
void set_base_state(const PassContext& ctx);

void run_clear_pass(const PassContext& ctx);
void run_surface_pass(const PassContext& ctx);
void run_mirror_surface_pass(const PassContext& ctx);
// Only the visible mirrors whose back faces the eye, drawn exactly as
// run_mirror_surface_pass draws them: for pipelines that reflect in the
// fronts but must still draw the backs, which reflect nothing.
void run_mirror_back_pass(const PassContext& ctx);
// Mirror k drawn as that plain surface inside `reflection` (mirror_pass.h
// draws backs seen in a reflection so, and fronts in the deepest one):
// mirror, lights and normals in the reflected world, clipped at its plane,
// where `stencil` passes. Depth test LESS with writes, colour and ids written.
void draw_reflected_mirror_surface(const PassContext& ctx, const Reflection& reflection,
                                   const StencilGate& stencil, std::size_t k);

// Model matrix taking the unit quad (z = 0, facing +z) onto the mirror.
glm::mat4 mirror_model(const Mirror& mirror);
// Primitive ids of mirror k's two triangles start here (after every instance's).
std::uint32_t mirror_first_primitive_id(const Scene& scene, std::size_t k);

// clear → surface → mirror_surface.
PassGraph make_default_pass_graph();

}  // namespace wallsync::render
