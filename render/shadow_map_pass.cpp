#include "render/shadow_map_pass.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include <glm/gtc/matrix_transform.hpp>

#include "render/fence.h"
#include "render/scene_gpu.h"

namespace wallsync::render {
namespace {

constexpr const char* kMapVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position;
uniform mat4 u_model;
uniform mat4 u_view_projection;
out vec3 v_world;
out vec3 v_model;  // fence cut-outs are defined in model space
void main() {
  v_model = a_position;
  vec4 world = u_model * vec4(a_position, 1.0);
  v_world = world.xyz;
  gl_Position = u_view_projection * world;
}
)";

constexpr const char* kMapFragment = R"(
in vec3 v_world;
in vec3 v_model;
uniform int u_alpha_tested;
uniform vec4 u_light;  // (position, 1) or (direction, 0)
layout(location = 0) out float o_distance;
void main() {
  if (u_alpha_tested != 0 && fence_hole(v_model)) discard;  // light passes the holes
  o_distance = u_light.w != 0.0 ? length(v_world - u_light.xyz) : dot(v_world, normalize(u_light.xyz));
}
)";

constexpr float kFar = 3.0e38f;  // cleared texels: nothing casts there

GLuint make_fbo(GLenum texture_target, GLuint texture, GLuint depth) {
  GLuint fbo = 0;
  glGenFramebuffers(1, &fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, texture_target, texture, 0);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth);
  const GLenum buffers[1] = {GL_COLOR_ATTACHMENT0};
  glDrawBuffers(1, buffers);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  return fbo;
}

void set_sampling(GLenum target) {
  glTexParameteri(target, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(target, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(target, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(target, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTexParameteri(target, GL_TEXTURE_WRAP_R, GL_CLAMP_TO_EDGE);
}

}  // namespace

Result<ShadowMap> ShadowMap::create(int size) {
  Result<ShaderProgram> p = ShaderProgram::create("shadow map", kMapVertex,
                                                   std::string("#version 330 core\n") + fence_hole_glsl() + kMapFragment);
  if (!p) return p.error();
  ShadowMap m;
  m.size_ = size;
  m.program_ = std::move(p).value();
  glGenTextures(1, &m.cube_);
  glBindTexture(GL_TEXTURE_CUBE_MAP, m.cube_);
  glTexStorage2D(GL_TEXTURE_CUBE_MAP, 1, GL_R32F, size, size);
  set_sampling(GL_TEXTURE_CUBE_MAP);
  glGenTextures(1, &m.flat_);
  glBindTexture(GL_TEXTURE_2D, m.flat_);
  glTexStorage2D(GL_TEXTURE_2D, 1, GL_R32F, size, size);
  set_sampling(GL_TEXTURE_2D);
  glBindTexture(GL_TEXTURE_2D, 0);
  glGenRenderbuffers(1, &m.depth_);
  glBindRenderbuffer(GL_RENDERBUFFER, m.depth_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, size, size);
  glBindRenderbuffer(GL_RENDERBUFFER, 0);
  for (int f = 0; f < 6; ++f)
    m.fbos_[static_cast<std::size_t>(f)] =
        make_fbo(static_cast<GLenum>(GL_TEXTURE_CUBE_MAP_POSITIVE_X + f), m.cube_, m.depth_);
  m.fbos_[6] = make_fbo(GL_TEXTURE_2D, m.flat_, m.depth_);
  return m;
}

ShadowMap::~ShadowMap() {
  release();
}

ShadowMap::ShadowMap(ShadowMap&& other) noexcept
    : size_(other.size_),
      program_(std::move(other.program_)),
      cube_(std::exchange(other.cube_, 0)),
      flat_(std::exchange(other.flat_, 0)),
      depth_(std::exchange(other.depth_, 0)),
      fbos_(std::exchange(other.fbos_, {})),
      binding_(other.binding_) {}

ShadowMap& ShadowMap::operator=(ShadowMap&& other) noexcept {
  if (this != &other) {
    release();
    size_ = other.size_;
    program_ = std::move(other.program_);
    cube_ = std::exchange(other.cube_, 0);
    flat_ = std::exchange(other.flat_, 0);
    depth_ = std::exchange(other.depth_, 0);
    fbos_ = std::exchange(other.fbos_, {});
    binding_ = other.binding_;
  }
  return *this;
}

void ShadowMap::release() {
  for (GLuint& f : fbos_)
    if (f != 0) glDeleteFramebuffers(1, &f), f = 0;
  if (cube_ != 0) glDeleteTextures(1, &cube_);
  if (flat_ != 0) glDeleteTextures(1, &flat_);
  if (depth_ != 0) glDeleteRenderbuffers(1, &depth_);
  cube_ = flat_ = depth_ = 0;
}

void ShadowMap::render(const FrameState& frame, const SceneGpu& gpu, const Light& light,
                       const std::vector<std::size_t>& casters,
                       const std::vector<CasterBounds>& bounds) {
  const Scene& scene = *frame.scene;
  const bool point = light.kind == config::LightKind::kPoint;
  glm::dvec3 lo = bounds.at(0).lo, hi = bounds.at(0).hi;
  for (const CasterBounds& b : bounds) lo = glm::min(lo, b.lo), hi = glm::max(hi, b.hi);

  glViewport(0, 0, size_, size_);
  glDisable(GL_SCISSOR_TEST);
  glDisable(GL_STENCIL_TEST);
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);
  glDisable(GL_CLIP_DISTANCE0);
  glDisable(GL_POLYGON_OFFSET_FILL);
  glDisable(GL_DEPTH_CLAMP);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDepthMask(GL_TRUE);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  program_.use();
  const glm::vec4 lh = point ? glm::vec4(light.position, 1.0f) : glm::vec4(light.direction, 0.0f);
  glUniform4fv(glGetUniformLocation(program_.id(), "u_light"), 1, &lh.x);

  auto draw_casters = [&](const glm::mat4& vp) {
    program_.set("u_view_projection", vp);
    const GLfloat far[4] = {kFar, 0, 0, 0};
    glClearBufferfv(GL_COLOR, 0, far);
    glClear(GL_DEPTH_BUFFER_BIT);
    for (const std::size_t i : casters) {
      program_.set("u_model", frame.models[i]);
      program_.set("u_alpha_tested", scene.meshes.at(scene.instances[i].mesh).alpha_tested ? 1 : 0);
      const GpuMesh& mesh = gpu.mesh(scene.instances[i].mesh);
      glBindVertexArray(mesh.vao);
      glDrawElements(GL_TRIANGLES, mesh.index_count, GL_UNSIGNED_INT, nullptr);
    }
  };

  binding_ = {};
  if (point) {
    const glm::dvec3 l(light.position);
    double reach = 0.0;
    for (const CasterBounds& b : bounds)
      for (const glm::dvec3& c : b.corners()) reach = std::max(reach, glm::length(c - l));
    const auto far = static_cast<float>(reach * 1.01 + 1e-6);
    const glm::mat4 proj = glm::perspective(glm::radians(90.0f), 1.0f, far * 1e-5f, far);
    const glm::vec3 p = light.position;
    const std::array<std::pair<glm::vec3, glm::vec3>, 6> faces = {{{{1, 0, 0}, {0, -1, 0}},
                                                                   {{-1, 0, 0}, {0, -1, 0}},
                                                                   {{0, 1, 0}, {0, 0, 1}},
                                                                   {{0, -1, 0}, {0, 0, -1}},
                                                                   {{0, 0, 1}, {0, -1, 0}},
                                                                   {{0, 0, -1}, {0, -1, 0}}}};
    for (std::size_t f = 0; f < 6; ++f) {
      glBindFramebuffer(GL_FRAMEBUFFER, fbos_[f]);
      draw_casters(proj * glm::lookAt(p, p + faces[f].first, faces[f].second));
    }
    binding_.kind = 1;
    binding_.texture = cube_;
    binding_.texel_angle = 2.0f / static_cast<float>(size_);
  } else {
    const glm::dvec3 centre = (lo + hi) * 0.5;
    const double radius = std::max(glm::length(hi - lo) * 0.5, 1e-9);
    const glm::dvec3 d = glm::normalize(glm::dvec3(light.direction));
    const glm::dvec3 up = std::abs(d.y) < 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0);
    const glm::dmat4 view = glm::lookAt(centre - d * (2.0 * radius), centre, up);
    const glm::dmat4 proj =
        glm::ortho(-radius, radius, -radius, radius, 0.5 * radius, 3.5 * radius);
    binding_.light_view_projection = glm::mat4(proj * view);
    glBindFramebuffer(GL_FRAMEBUFFER, fbos_[6]);
    draw_casters(binding_.light_view_projection);
    binding_.kind = 2;
    binding_.texture = flat_;
    binding_.texel_angle = static_cast<float>(2.0 * radius / size_);
  }
  glBindVertexArray(0);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

}  // namespace wallsync::render
