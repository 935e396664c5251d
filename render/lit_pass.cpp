#include "render/lit_pass.h"

#include <string>

#include <glm/gtc/matrix_inverse.hpp>

#include "render/fence.h"
#include "render/scene_gpu.h"

namespace wallsync::render {
namespace {

constexpr const char* kLitVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
uniform mat4 u_model;          // reflection included
uniform mat4 u_normal_matrix;
uniform mat4 u_view_projection;
uniform vec4 u_clip_plane;
out vec3 v_world;
out vec3 v_normal;
out vec3 v_model;  // fence cut-outs are defined in model space
invariant gl_Position;
void main() {
  v_model = a_position;
  vec4 world = u_model * vec4(a_position, 1.0);
  v_world = world.xyz;
  v_normal = mat3(u_normal_matrix) * a_normal;
  gl_ClipDistance[0] = dot(u_clip_plane, world);
  gl_Position = u_view_projection * world;
}
)";

// One light per pass (u_light_on), or ambient only. The shadow map is looked
// up at the un-reflected world position: maps are built in the real world.
//
// Map bias (normal offset): the point looked up is lifted off its surface
// towards the light by 1.5 map texels at its distance. A texel holds the
// surface where its centre ray meets it, up to half a texel diagonal (0.71
// texel) off the ray looked up; on a plane at angle a to the light, that
// sample is nearer the light by at most what a lift of 0.71 texel · sin(a)
// gains, so a lit plane never shadows itself, even at grazing angles. A
// margin of 1.5 texels along the ray stays on top for where that argument
// fails: a receiver meeting another map caster (a wall's foot on an open
// ground) lost its lowest pixel row without it. A contact shadow starts
// about lift plus margin off its caster: a centimetre or two at 3 m from a
// 1024-texel map.
// The normal is the triangle's own, from the position's derivatives: vertex
// normals may be smoothed (a box loaded without normals gets corner-averaged
// ones), and a slope taken from them understates the real one.
constexpr const char* kLitFragment = R"(
in vec3 v_world;
in vec3 v_normal;
in vec3 v_model;
uniform int u_alpha_tested;
uniform vec3 u_eye;
uniform vec3 u_ambient;
uniform vec3 u_diffuse;
uniform vec3 u_specular;
uniform float u_shininess;
uniform int u_light_on;
uniform vec4 u_light_position;   // reflected world; w = 0: direction the light travels
uniform vec3 u_light_color;
uniform vec4 u_map_light;        // real world, as the map was built
uniform int u_map_kind;          // 0 none, 1 cube, 2 2D
uniform samplerCube u_cube_map;
uniform sampler2D u_flat_map;
uniform mat4 u_map_matrix;       // 2D: world -> light clip
uniform mat4 u_unreflect;
uniform float u_texel;
uniform uint u_first_id;
layout(location = 0) out vec4 o_color;
layout(location = 1) out uint o_id;

const float kLiftTexels = 1.5;
const float kBiasTexels = 1.5;

// w: real-world position; n_geo: unit normal of its triangle (either side).
float map_visibility(vec3 w, vec3 n_geo) {
  if (u_map_kind == 1) {
    vec3 to_light = u_map_light.xyz - w;
    float dist = length(to_light);
    vec3 n = dot(n_geo, to_light) < 0.0 ? -n_geo : n_geo;
    vec3 d = w + n * (kLiftTexels * dist * u_texel) - u_map_light.xyz;
    float lifted = length(d);
    float bias = kBiasTexels * dist * u_texel + dist * 1e-4;
    return lifted - bias > texture(u_cube_map, d).r ? 0.0 : 1.0;
  }
  vec3 dir = normalize(u_map_light.xyz);
  vec3 n = dot(n_geo, dir) > 0.0 ? -n_geo : n_geo;
  vec3 p = w + n * (kLiftTexels * u_texel);
  vec4 c = u_map_matrix * vec4(p, 1.0);
  vec2 uv = c.xy / c.w * 0.5 + 0.5;
  if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0)))) return 1.0;
  float along = dot(p, dir);
  float bias = kBiasTexels * u_texel + abs(along) * 1e-5;
  return along - bias > texture(u_flat_map, uv).r ? 0.0 : 1.0;
}

void main() {
  if (u_alpha_tested != 0 && fence_hole(v_model)) discard;
  vec3 n = normalize(v_normal);
  if (!gl_FrontFacing) n = -n;
  // Derivatives here, in uniform control flow (not inside the branches below).
  vec3 w = (u_unreflect * vec4(v_world, 1.0)).xyz;
  vec3 g = cross(dFdx(w), dFdy(w));
  vec3 c = u_ambient * u_diffuse;
  if (u_light_on != 0) {
    vec3 v = normalize(u_eye - v_world);
    vec4 p = u_light_position;
    vec3 l = p.w == 0.0 ? -normalize(p.xyz) : normalize(p.xyz - v_world);
    float ndl = max(dot(n, l), 0.0);
    vec3 h = normalize(l + v);
    float s = ndl > 0.0 ? pow(max(dot(n, h), 0.0), u_shininess) : 0.0;
    float vis = 1.0;
    if (u_map_kind != 0 && ndl > 0.0) {
      vec3 n_geo = dot(g, g) > 1e-30 ? normalize(g) : normalize(mat3(u_unreflect) * n);
      vis = map_visibility(w, n_geo);
    }
    c = vis * u_light_color * (u_diffuse * ndl + u_specular * s);
  }
  o_color = vec4(min(c, vec3(1.0)), 1.0);
  o_id = u_first_id + uint(gl_PrimitiveID);
}
)";

void set_stencil(const StencilGate& gate) {
  if (!gate.enabled) {
    glDisable(GL_STENCIL_TEST);
    return;
  }
  glEnable(GL_STENCIL_TEST);
  glStencilFunc(GL_EQUAL, static_cast<GLint>(gate.ref), gate.mask);
  glStencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
  glStencilMask(0);
}

}  // namespace

Result<LitProgram> LitProgram::create() {
  Result<ShaderProgram> p = ShaderProgram::create("lit", kLitVertex, std::string("#version 330 core\n") + fence_hole_glsl() + kLitFragment);
  if (!p) return p.error();
  LitProgram out;
  out.program_ = std::move(p).value();
  out.program_.use();
  out.program_.set("u_cube_map", 1);
  out.program_.set("u_flat_map", 2);
  glUseProgram(0);
  return out;
}

void begin_lit_state(const PassContext& ctx, const LitProgram& lit, const Reflection& reflection) {
  ctx.target.bind();
  const glm::ivec4 vp = ctx.view.setup.viewport;
  glViewport(vp.x, vp.y, vp.z, vp.w);
  glEnable(GL_SCISSOR_TEST);
  glScissor(vp.x, vp.y, vp.z, vp.w);
  glEnable(GL_DEPTH_TEST);
  glDisable(GL_DEPTH_CLAMP);
  glDisable(GL_POLYGON_OFFSET_FILL);
  glEnable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  glFrontFace(reflection.flip_winding ? GL_CW : GL_CCW);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  if (reflection.clip_plane != glm::vec4(0.0f))
    glEnable(GL_CLIP_DISTANCE0);
  else
    glDisable(GL_CLIP_DISTANCE0);
  const ShaderProgram& p = lit.program();
  p.use();
  p.set("u_view_projection", ctx.view.view_projection);
  p.set("u_eye", ctx.view.setup.eye_m);
  glUniform4fv(glGetUniformLocation(p.id(), "u_clip_plane"), 1, &reflection.clip_plane.x);
  p.set("u_unreflect", glm::inverse(reflection.matrix));
  p.set("u_map_kind", 0);
  p.set("u_light_on", 0);
}

void draw_instances(const PassContext& ctx, const ShaderProgram& p, const glm::mat4& reflect,
                    bool cull, bool with_material) {
  const Scene& scene = *ctx.frame.scene;
  for (std::size_t i = 0; i < scene.instances.size(); ++i) {
    if (cull && !ctx.view.instance_visible[i]) continue;
    const MeshInstance& inst = scene.instances[i];
    if (with_material) {
      p.set("u_diffuse", inst.material.diffuse);
      p.set("u_specular", inst.material.specular);
      p.set("u_shininess", inst.material.shininess);
      p.set("u_first_id", inst.first_primitive_id);
    }
    p.set("u_alpha_tested", scene.meshes.at(inst.mesh).alpha_tested ? 1 : 0);
    const glm::mat4 model = reflect * ctx.frame.models[i];
    p.set("u_model", model);
    p.set("u_normal_matrix", glm::mat4(glm::inverseTranspose(glm::mat3(model))));
    const GpuMesh& mesh = ctx.gpu.mesh(inst.mesh);
    glBindVertexArray(mesh.vao);
    glDrawElements(GL_TRIANGLES, mesh.index_count, GL_UNSIGNED_INT, nullptr);
  }
  glBindVertexArray(0);
}

void draw_ambient(const PassContext& ctx, const LitProgram& lit, const Reflection& reflection,
                  const StencilGate& stencil) {
  begin_lit_state(ctx, lit, reflection);
  glDepthFunc(GL_LESS);
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);
  set_stencil(stencil);
  lit.program().set("u_ambient", ctx.frame.scene->ambient);
  draw_instances(ctx, lit.program(), reflection.matrix, reflection.level == 0, true);
}

void draw_lit(const PassContext& ctx, const LitProgram& lit, const Reflection& reflection,
              std::size_t light, const StencilGate& stencil, const ShadowMapBinding& map) {
  begin_lit_state(ctx, lit, reflection);
  glDepthFunc(GL_EQUAL);
  glDepthMask(GL_FALSE);
  glEnable(GL_BLEND);
  glBlendEquation(GL_FUNC_ADD);
  glBlendFunc(GL_ONE, GL_ONE);
  set_stencil(stencil);
  const ShaderProgram& p = lit.program();
  const Light& l = ctx.frame.scene->lights.at(light);
  const glm::vec4 real = l.kind == config::LightKind::kDirectional ? glm::vec4(l.direction, 0.0f)
                                                                   : glm::vec4(l.position, 1.0f);
  // A direction reflects without translation; a position with it.
  const glm::vec4 reflected = reflection.matrix * real;
  p.set("u_light_on", 1);
  p.set("u_ambient", glm::vec3(0.0f));
  glUniform4fv(glGetUniformLocation(p.id(), "u_light_position"), 1, &reflected.x);
  p.set("u_light_color", l.color * l.intensity);
  p.set("u_map_kind", map.kind);
  if (map.kind != 0) {
    glUniform4fv(glGetUniformLocation(p.id(), "u_map_light"), 1, &real.x);
    p.set("u_map_matrix", map.light_view_projection);
    p.set("u_texel", map.texel_angle);
    glActiveTexture(map.kind == 1 ? GL_TEXTURE1 : GL_TEXTURE2);
    glBindTexture(map.kind == 1 ? GL_TEXTURE_CUBE_MAP : GL_TEXTURE_2D, map.texture);
    glActiveTexture(GL_TEXTURE0);
  }
  draw_instances(ctx, p, reflection.matrix, reflection.level == 0, true);
  glDisable(GL_BLEND);
  glStencilMask(0xFF);
}

}  // namespace wallsync::render
