#include "render/shading_pass.h"

#include <algorithm>
#include <vector>

#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/matrix_transform.hpp>

namespace wallsync::render {
namespace {

// Dark lights are left out: they add nothing to the sum. `reflect`: the
// lights of a reflected world (a direction reflects without translation).
void set_lights(const ShaderProgram& p, const SceneGpu& gpu, const Scene& scene,
                const glm::mat4* reflect = nullptr) {
  std::vector<glm::vec4> texels;
  texels.reserve(2 * scene.lights.size());
  for (const Light& l : scene.lights) {
    if (light_is_dark(l)) continue;
    glm::vec4 position = l.kind == config::LightKind::kDirectional ? glm::vec4(l.direction, 0.0f)
                                                                   : glm::vec4(l.position, 1.0f);
    if (reflect != nullptr) position = *reflect * position;
    texels.push_back(position);
    texels.emplace_back(l.color * l.intensity, 0.0f);
  }
  p.set("u_light_count", static_cast<int>(texels.size() / 2));
  gpu.upload_lights(texels);
  p.set("u_ambient", scene.ambient);
}

void set_material(const ShaderProgram& p, const Material& m) {
  p.set("u_diffuse", m.diffuse);
  p.set("u_specular", m.specular);
  p.set("u_shininess", m.shininess);
}

void draw(const ShaderProgram& p, const GpuMesh& mesh, const glm::mat4& model) {
  p.set("u_model", model);
  p.set("u_normal_matrix", glm::mat4(glm::inverseTranspose(glm::mat3(model))));
  glBindVertexArray(mesh.vao);
  glDrawElements(GL_TRIANGLES, mesh.index_count, GL_UNSIGNED_INT, nullptr);
}

// The surface program in use with this view's matrices and the scene's lights.
const ShaderProgram& use_surface_program(const PassContext& ctx,
                                         const glm::mat4* reflect = nullptr) {
  const ShaderProgram& p = ctx.gpu.surface_program();
  p.use();
  p.set("u_view_projection", ctx.view.view_projection);
  p.set("u_eye", ctx.view.setup.eye_m);
  set_lights(p, ctx.gpu, *ctx.frame.scene, reflect);
  return p;
}

// Mirrors as plain opaque surfaces: every visible one, or (`backs_only`) only
// those the eye sees from behind, which reflect nothing.
void draw_mirror_surfaces(const PassContext& ctx, bool backs_only) {
  set_base_state(ctx);
  glDisable(GL_CULL_FACE);  // a mirror's back is drawn too (plain surface)
  const Scene& scene = *ctx.frame.scene;
  const ShaderProgram& p = use_surface_program(ctx);
  set_material(p, kMirrorSurfaceMaterial);
  p.set("u_alpha_tested", 0);  // mirrors are solid
  for (std::size_t k = 0; k < scene.mirrors.size(); ++k) {
    if (!ctx.view.mirror_visible[k]) continue;
    if (backs_only && ctx.view.mirror_facing[k]) continue;
    p.set("u_first_id", mirror_first_primitive_id(scene, k));
    draw(p, ctx.gpu.mirror_quad(), mirror_model(scene.mirrors[k]));
  }
  glBindVertexArray(0);
}

}  // namespace

void set_base_state(const PassContext& ctx) {
  ctx.target.bind();
  const glm::ivec4 vp = ctx.view.setup.viewport;
  glViewport(vp.x, vp.y, vp.z, vp.w);
  glEnable(GL_SCISSOR_TEST);
  glScissor(vp.x, vp.y, vp.z, vp.w);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDepthMask(GL_TRUE);
  glEnable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  glFrontFace(GL_CCW);
  glDisable(GL_BLEND);
  glDisable(GL_STENCIL_TEST);
  glDisable(GL_DEPTH_CLAMP);
  glDisable(GL_CLIP_DISTANCE0);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  glStencilMask(0xFF);
}

void run_clear_pass(const PassContext& ctx) {
  set_base_state(ctx);
  const glm::vec3 c = ctx.frame.scene->clear_color;
  const GLfloat color[4] = {c.r, c.g, c.b, 1.0f};
  glClearBufferfv(GL_COLOR, 0, color);
  if (ctx.target.has_ids()) {
    const GLuint none[4] = {0, 0, 0, 0};
    glClearBufferuiv(GL_COLOR, 1, none);
  }
  glClearBufferfi(GL_DEPTH_STENCIL, 0, 1.0f, 0);
}

void run_surface_pass(const PassContext& ctx) {
  set_base_state(ctx);
  const Scene& scene = *ctx.frame.scene;
  const ShaderProgram& p = use_surface_program(ctx);
  for (std::size_t i = 0; i < scene.instances.size(); ++i) {
    if (!ctx.view.instance_visible[i]) continue;
    const MeshInstance& inst = scene.instances[i];
    set_material(p, inst.material);
    p.set("u_first_id", inst.first_primitive_id);
    p.set("u_alpha_tested", scene.meshes.at(inst.mesh).alpha_tested ? 1 : 0);
    draw(p, ctx.gpu.mesh(inst.mesh), ctx.frame.models[i]);
  }
  glBindVertexArray(0);
}

void run_mirror_surface_pass(const PassContext& ctx) { draw_mirror_surfaces(ctx, false); }

void run_mirror_back_pass(const PassContext& ctx) { draw_mirror_surfaces(ctx, true); }

void draw_reflected_mirror_surface(const PassContext& ctx, const Reflection& reflection,
                                   const StencilGate& stencil, std::size_t k) {
  set_base_state(ctx);
  glDisable(GL_CULL_FACE);
  // The reflection flips the winding; gl_FrontFacing must still mean the mirror's front.
  glFrontFace(reflection.flip_winding ? GL_CW : GL_CCW);
  if (reflection.clip_plane != glm::vec4(0.0f)) glEnable(GL_CLIP_DISTANCE0);
  if (stencil.enabled) {
    glEnable(GL_STENCIL_TEST);
    glStencilFunc(GL_EQUAL, static_cast<GLint>(stencil.ref), stencil.mask);
    glStencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
    glStencilMask(0);
  }
  const Scene& scene = *ctx.frame.scene;
  const ShaderProgram& p = use_surface_program(ctx, &reflection.matrix);
  glUniform4fv(glGetUniformLocation(p.id(), "u_clip_plane"), 1, &reflection.clip_plane.x);
  set_material(p, kMirrorSurfaceMaterial);
  p.set("u_alpha_tested", 0);
  p.set("u_first_id", mirror_first_primitive_id(scene, k));
  draw(p, ctx.gpu.mirror_quad(), reflection.matrix * mirror_model(scene.mirrors.at(k)));
  glBindVertexArray(0);
  glStencilMask(0xFF);
  glDisable(GL_STENCIL_TEST);
  glDisable(GL_CLIP_DISTANCE0);
}

glm::mat4 mirror_model(const Mirror& m) {
  const glm::vec3 n = glm::normalize(m.normal);
  const glm::vec3 right = glm::normalize(glm::cross(m.up, n));
  const glm::vec3 up = glm::cross(n, right);
  glm::mat4 model(1.0f);
  model[0] = glm::vec4(right * m.width, 0.0f);
  model[1] = glm::vec4(up * m.height, 0.0f);
  model[2] = glm::vec4(n, 0.0f);
  model[3] = glm::vec4(m.center, 1.0f);
  return model;
}

std::uint32_t mirror_first_primitive_id(const Scene& scene, std::size_t k) {
  std::uint32_t next = 1;
  for (const MeshInstance& inst : scene.instances) {
    next = std::max(next, inst.first_primitive_id +
                              static_cast<std::uint32_t>(scene.meshes.at(inst.mesh).indices.size() / 3));
  }
  return next + static_cast<std::uint32_t>(2 * k);
}

PassGraph make_default_pass_graph() {
  PassGraph g;
  g.add({"clear", 0, kColor | kDepth | kStencil | kIds, {}, run_clear_pass});
  g.add({"surface", kDepth, kColor | kDepth | kIds, {}, run_surface_pass});
  g.add({"mirror_surface", kDepth, kColor | kDepth | kIds,
         [](const PassContext& ctx) { return ctx.view.mirrors_visible > 0; }, run_mirror_surface_pass});
  return g;
}

}  // namespace wallsync::render
