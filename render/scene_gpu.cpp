#include "render/scene_gpu.h"

#include <algorithm>
#include <string>
#include <utility>

#include "render/fence.h"
#include "render/primitives.h"

namespace wallsync::render {
namespace {

// Apart from the lit pass's shadow maps (units 1 and 2).
constexpr GLint kLightTextureUnit = 3;

constexpr const char* kSurfaceVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
uniform mat4 u_model;
uniform mat4 u_normal_matrix;
uniform mat4 u_view_projection;
uniform vec4 u_clip_plane;  // used only with GL_CLIP_DISTANCE0 (mirror surfaces in reflections)
out vec3 v_world;
out vec3 v_normal;
out vec3 v_model;  // fence cut-outs are defined in model space
void main() {
  v_model = a_position;
  vec4 world = u_model * vec4(a_position, 1.0);
  v_world = world.xyz;
  v_normal = mat3(u_normal_matrix) * a_normal;
  gl_ClipDistance[0] = dot(u_clip_plane, world);
  gl_Position = u_view_projection * world;
}
)";

constexpr const char* kSurfaceFragment = R"(
in vec3 v_world;
in vec3 v_normal;
in vec3 v_model;
uniform int u_alpha_tested;  // 1: fence, fragments in holes are discarded
uniform vec3 u_eye;
uniform vec3 u_ambient;
uniform vec3 u_diffuse;
uniform vec3 u_specular;
uniform float u_shininess;
uniform int u_light_count;
// Texel 2i: light i's position (w = 0: direction the light travels); 2i + 1:
// its colour times intensity.
uniform samplerBuffer u_lights;
uniform uint u_first_id;
layout(location = 0) out vec4 o_color;
layout(location = 1) out uint o_id;
void main() {
  if (u_alpha_tested != 0 && fence_hole(v_model)) discard;
  vec3 n = normalize(v_normal);
  if (!gl_FrontFacing) n = -n;
  vec3 v = normalize(u_eye - v_world);
  vec3 c = u_ambient * u_diffuse;
  for (int i = 0; i < u_light_count; ++i) {
    vec4 p = texelFetch(u_lights, 2 * i);
    vec3 l = p.w == 0.0 ? -normalize(p.xyz) : normalize(p.xyz - v_world);
    float ndl = max(dot(n, l), 0.0);
    vec3 h = normalize(l + v);
    float s = ndl > 0.0 ? pow(max(dot(n, h), 0.0), u_shininess) : 0.0;
    c += texelFetch(u_lights, 2 * i + 1).rgb * (u_diffuse * ndl + u_specular * s);
  }
  o_color = vec4(min(c, vec3(1.0)), 1.0);
  o_id = u_first_id + uint(gl_PrimitiveID);
}
)";

GpuMesh upload(const Mesh& mesh) {
  GpuMesh g;
  std::vector<float> interleaved;
  interleaved.reserve(mesh.positions.size() * 6);
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const glm::vec3 n = i < mesh.normals.size() ? mesh.normals[i] : glm::vec3(0, 1, 0);
    interleaved.insert(interleaved.end(), {mesh.positions[i].x, mesh.positions[i].y, mesh.positions[i].z,
                                           n.x, n.y, n.z});
  }
  glGenVertexArrays(1, &g.vao);
  glBindVertexArray(g.vao);
  glGenBuffers(1, &g.vertex_buffer);
  glBindBuffer(GL_ARRAY_BUFFER, g.vertex_buffer);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(interleaved.size() * sizeof(float)),
               interleaved.data(), GL_STATIC_DRAW);
  glGenBuffers(1, &g.index_buffer);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.index_buffer);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(mesh.indices.size() * sizeof(std::uint32_t)),
               mesh.indices.data(), GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                        reinterpret_cast<const void*>(3 * sizeof(float)));
  glBindVertexArray(0);
  g.index_count = static_cast<GLsizei>(mesh.indices.size());
  return g;
}

void destroy(GpuMesh& g) {
  if (g.vao != 0) glDeleteVertexArrays(1, &g.vao);
  if (g.vertex_buffer != 0) glDeleteBuffers(1, &g.vertex_buffer);
  if (g.index_buffer != 0) glDeleteBuffers(1, &g.index_buffer);
  g = GpuMesh{};
}

}  // namespace

Result<SceneGpu> SceneGpu::create(const Scene& scene) {
  SceneGpu out;
  Result<ShaderProgram> program = ShaderProgram::create(
      "surface", kSurfaceVertex, std::string("#version 330 core\n") + fence_hole_glsl() + kSurfaceFragment);
  if (!program) return program.error();
  out.surface_ = std::move(program).value();
  out.surface_.use();
  out.surface_.set("u_lights", kLightTextureUnit);
  glUseProgram(0);
  glGenBuffers(1, &out.light_buffer_);
  glBindBuffer(GL_TEXTURE_BUFFER, out.light_buffer_);
  glBufferData(GL_TEXTURE_BUFFER, 2 * sizeof(glm::vec4), nullptr, GL_DYNAMIC_DRAW);
  glBindBuffer(GL_TEXTURE_BUFFER, 0);
  glGenTextures(1, &out.light_texture_);
  glBindTexture(GL_TEXTURE_BUFFER, out.light_texture_);
  glTexBuffer(GL_TEXTURE_BUFFER, GL_RGBA32F, out.light_buffer_);
  glBindTexture(GL_TEXTURE_BUFFER, 0);
  for (const Mesh& m : scene.meshes) {
    out.meshes_.push_back(upload(m));
    out.bounds_.push_back(render::mesh_bounds(m));
  }
  out.mirror_quad_ = upload(make_quad("mirror", 1.0f, 1.0f));
  return out;
}

void SceneGpu::upload_lights(const std::vector<glm::vec4>& texels) const {
  glBindBuffer(GL_TEXTURE_BUFFER, light_buffer_);
  // Never empty: a buffer texture over no storage is not one to bind.
  const std::size_t n = std::max<std::size_t>(texels.size(), 2);
  glBufferData(GL_TEXTURE_BUFFER, static_cast<GLsizeiptr>(n * sizeof(glm::vec4)), nullptr,
               GL_DYNAMIC_DRAW);
  if (!texels.empty())
    glBufferSubData(GL_TEXTURE_BUFFER, 0,
                    static_cast<GLsizeiptr>(texels.size() * sizeof(glm::vec4)), texels.data());
  glBindBuffer(GL_TEXTURE_BUFFER, 0);
  glActiveTexture(GL_TEXTURE0 + kLightTextureUnit);
  glBindTexture(GL_TEXTURE_BUFFER, light_texture_);
  glActiveTexture(GL_TEXTURE0);
}

SceneGpu::~SceneGpu() { release(); }

SceneGpu::SceneGpu(SceneGpu&& other) noexcept
    : meshes_(std::move(other.meshes_)),
      mirror_quad_(std::exchange(other.mirror_quad_, GpuMesh{})),
      bounds_(std::move(other.bounds_)),
      surface_(std::move(other.surface_)),
      light_buffer_(std::exchange(other.light_buffer_, 0)),
      light_texture_(std::exchange(other.light_texture_, 0)) {
  other.meshes_.clear();
}

SceneGpu& SceneGpu::operator=(SceneGpu&& other) noexcept {
  if (this != &other) {
    release();
    meshes_ = std::move(other.meshes_);
    other.meshes_.clear();
    mirror_quad_ = std::exchange(other.mirror_quad_, GpuMesh{});
    bounds_ = std::move(other.bounds_);
    surface_ = std::move(other.surface_);
    light_buffer_ = std::exchange(other.light_buffer_, 0);
    light_texture_ = std::exchange(other.light_texture_, 0);
  }
  return *this;
}

void SceneGpu::release() {
  for (GpuMesh& g : meshes_) destroy(g);
  meshes_.clear();
  destroy(mirror_quad_);
  if (light_texture_ != 0) glDeleteTextures(1, &light_texture_);
  if (light_buffer_ != 0) glDeleteBuffers(1, &light_buffer_);
  light_texture_ = light_buffer_ = 0;
}

}  // namespace wallsync::render
