#include "render/mirror_pass.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "render/scene_gpu.h"
#include "render/shading_pass.h"

namespace wallsync::render {
namespace {

constexpr const char* kFlatVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position;
uniform mat4 u_model;
uniform mat4 u_view_projection;
uniform vec4 u_clip_plane;
void main() {
  vec4 world = u_model * vec4(a_position, 1.0);
  gl_ClipDistance[0] = dot(u_clip_plane, world);
  gl_Position = u_view_projection * world;
}
)";

constexpr const char* kFlatFragment = R"(#version 330 core
uniform vec4 u_color;
uniform uint u_id;
layout(location = 0) out vec4 o_color;
layout(location = 1) out uint o_id;
void main() {
  o_color = u_color;
  o_id = u_id;
}
)";

// The mirror surface blended over its reflection.
const glm::vec4 kMirrorTint{0.35f, 0.4f, 0.45f, 0.2f};

// A plane under a point transform A: (A^-T) pi.
glm::vec4 transform_plane(const glm::mat4& a, const glm::vec4& plane) {
  return glm::transpose(glm::inverse(a)) * plane;
}

std::uint32_t level_bits(int level) {
  return static_cast<std::uint32_t>(level) << kMirrorLevelShift;
}

// A mirror in `reflector`'s plane (the reflector itself, a neighbouring panel)
// lies on the reflection's clip plane, not beyond it: nothing of it shows there.
bool in_plane_of(const Mirror& reflector, const Mirror& m) {
  const glm::vec3 n = glm::normalize(reflector.normal);
  const float scale = 1.0f + glm::length(reflector.center) + glm::length(m.center);
  return std::abs(glm::dot(n, glm::normalize(m.normal))) > 1.0f - 1e-6f &&
         std::abs(glm::dot(n, m.center - reflector.center)) <= 1e-5f * scale;
}

// Sets the count bits of every pixel in the current scissor (the lighting
// that used them is finished).
void set_counts(GLint value) {
  glStencilMask(kMirrorCountMask);
  glClearStencil(value);
  glClear(GL_STENCIL_BUFFER_BIT);
  glClearStencil(0);
}

}  // namespace

glm::mat4 reflection_matrix(const glm::vec3& center, const glm::vec3& normal) {
  const glm::vec3 n = glm::normalize(normal);
  const float d = -glm::dot(n, center);
  glm::mat4 r(1.0f);
  for (int c = 0; c < 3; ++c)
    for (int row = 0; row < 3; ++row) r[c][row] -= 2.0f * n[row] * n[c];
  for (int row = 0; row < 3; ++row) r[3][row] = -2.0f * n[row] * d;
  return r;
}

Result<MirrorPass> MirrorPass::create() {
  Result<ShaderProgram> p = ShaderProgram::create("mirror flat", kFlatVertex, kFlatFragment);
  if (!p) return p.error();
  MirrorPass out;
  out.flat_ = std::move(p).value();
  return out;
}

void MirrorPass::draw_quad(const PassContext& ctx, const glm::mat4& model, const Reflection& clip,
                           glm::vec4 color, std::uint32_t id) const {
  flat_.use();
  flat_.set("u_model", model);
  flat_.set("u_view_projection", ctx.view.view_projection);
  glUniform4fv(glGetUniformLocation(flat_.id(), "u_clip_plane"), 1, &clip.clip_plane.x);
  glUniform4fv(glGetUniformLocation(flat_.id(), "u_color"), 1, &color.x);
  flat_.set("u_id", id);
  if (clip.clip_plane != glm::vec4(0.0f))
    glEnable(GL_CLIP_DISTANCE0);
  else
    glDisable(GL_CLIP_DISTANCE0);
  glBindVertexArray(ctx.gpu.mirror_quad().vao);
  glDrawElements(GL_TRIANGLES, ctx.gpu.mirror_quad().index_count, GL_UNSIGNED_INT, nullptr);
  glBindVertexArray(0);
}

void MirrorPass::run(const PassContext& ctx, const ReflectedSceneDrawer& draw_scene,
                     bool every_mirror) const {
  drawn_ = 0;
  const int depth = std::clamp(ctx.frame.scene->mirror_depth, 0, kMaxMirrorLevels);
  if (depth == 0) return;
  draw_level(ctx, Reflection{}, depth, draw_scene, every_mirror);
}

void MirrorPass::draw_level(const PassContext& ctx, const Reflection& parent, int levels_left,
                            const ReflectedSceneDrawer& draw_scene, bool every_mirror) const {
  const Scene& scene = *ctx.frame.scene;
  const glm::vec3 clear = scene.clear_color;
  const glm::ivec4 vp = ctx.view.setup.viewport;
  for (std::size_t k = 0; k < scene.mirrors.size(); ++k) {
    if (parent.level == 0 && !every_mirror && !ctx.view.mirror_visible[k]) continue;
    const Mirror& mirror = scene.mirrors[k];
    // The mirror as it appears in the parent's (reflected) world.
    const glm::mat4 model = parent.matrix * mirror_model(mirror);
    const glm::vec4 plane_here = transform_plane(parent.matrix, mirror_plane(mirror));
    // Only a mirror's front reflects; a viewer behind it sees its back.
    if (glm::dot(plane_here, glm::vec4(ctx.view.setup.eye_m, 1.0f)) <= 0.0f) continue;
    const int level = parent.level + 1;
    const std::uint32_t id = mirror_first_primitive_id(scene, k);

    // 1. Mark.
    ctx.target.bind();
    glViewport(vp.x, vp.y, vp.z, vp.w);
    glEnable(GL_SCISSOR_TEST);
    glScissor(vp.x, vp.y, vp.z, vp.w);
    glDisable(GL_BLEND);
    glDisable(GL_CULL_FACE);
    glDisable(GL_DEPTH_CLAMP);
    glDisable(GL_POLYGON_OFFSET_FILL);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_FALSE);
    glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
    // GL tests and replaces with one reference, so the level moves by INCR on
    // the whole value: counts at 0x3F carry into the level bits (L-1 -> L, counts 0).
    glEnable(GL_STENCIL_TEST);
    set_counts(0x3F);
    glStencilMask(0xFF);
    glStencilFunc(GL_EQUAL, static_cast<GLint>(level_bits(parent.level)), kMirrorLevelMask);
    glStencilOp(GL_KEEP, GL_KEEP, GL_INCR);
    draw_quad(ctx, model, parent, glm::vec4(0.0f), 0);

    // 2. Far depth and the clear colour where the reflection will be.
    glStencilFunc(GL_EQUAL, static_cast<GLint>(level_bits(level)), kMirrorLevelMask);
    glStencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
    glStencilMask(0);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    glDepthFunc(GL_ALWAYS);
    glDepthMask(GL_TRUE);
    glDepthRange(1.0, 1.0);
    draw_quad(ctx, model, parent, glm::vec4(clear, 1.0f), 0);
    glDepthRange(0.0, 1.0);

    // 3. The reflected world.
    Reflection child;
    child.matrix = parent.matrix * reflection_matrix(mirror.center, mirror.normal);
    child.clip_plane = transform_plane(child.matrix, mirror_plane(mirror));
    child.flip_winding = !parent.flip_winding;
    child.level = level;
    draw_scene(ctx, child);
    ++drawn_;

    // 4. Plain surfaces, as in the main view, for the mirrors in it that
    // reflect nothing: those seen from behind, and in the deepest reflection
    // those seen from the front too, or what lies behind them would show
    // (before 5, so a back in front of a reflecting front hides it there too).
    const bool deepest = levels_left == 1;
    const StencilGate in_child{true, level_bits(level), kMirrorLevelMask};
    for (std::size_t j = 0; j < scene.mirrors.size(); ++j) {
      if (in_plane_of(mirror, scene.mirrors[j])) continue;
      const glm::vec4 plane_j = transform_plane(child.matrix, mirror_plane(scene.mirrors[j]));
      const bool front = glm::dot(plane_j, glm::vec4(ctx.view.setup.eye_m, 1.0f)) > 0.0f;
      if (front && !deepest) continue;
      draw_reflected_mirror_surface(ctx, child, in_child, j);
    }

    // 5. Mirrors inside the reflection.
    if (levels_left > 1) draw_level(ctx, child, levels_left - 1, draw_scene, every_mirror);

    // 6. The surface on top; level back to the parent's.
    ctx.target.bind();
    glViewport(vp.x, vp.y, vp.z, vp.w);
    glEnable(GL_SCISSOR_TEST);
    glScissor(vp.x, vp.y, vp.z, vp.w);
    glDisable(GL_CULL_FACE);
    glDisable(GL_DEPTH_CLAMP);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_ALWAYS);
    glDepthMask(GL_TRUE);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    // Counts at 0 borrow from the level bits: DECR takes L back to L-1.
    glEnable(GL_STENCIL_TEST);
    set_counts(0);
    glStencilMask(0xFF);
    glStencilFunc(GL_EQUAL, static_cast<GLint>(level_bits(level)), kMirrorLevelMask);
    glStencilOp(GL_KEEP, GL_KEEP, GL_DECR);
    draw_quad(ctx, model, parent, kMirrorTint, id);
    glDisable(GL_BLEND);
  }
  glStencilMask(0xFF);
  glDisable(GL_CLIP_DISTANCE0);
  glDisable(GL_STENCIL_TEST);
}

}  // namespace wallsync::render
