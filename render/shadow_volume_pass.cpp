#include "render/shadow_volume_pass.h"

#include <algorithm>
#include <utility>

namespace wallsync::render {
namespace {

constexpr const char* kVolumeVertex = R"(#version 330 core
layout(location = 0) in vec4 a_position;  // world, w = 0 at infinity
uniform mat4 u_view_projection;
uniform mat4 u_reflect;
uniform vec4 u_clip_plane;
void main() {
  vec4 world = u_reflect * a_position;
  gl_ClipDistance[0] = dot(u_clip_plane, world);
  gl_Position = u_view_projection * world;
}
)";

constexpr const char* kVolumeFragment = R"(#version 330 core
layout(location = 0) out vec4 o_color;
void main() { o_color = vec4(1.0); }
)";

}  // namespace

VolumeBuffer::~VolumeBuffer() {
  release();
}

VolumeBuffer::VolumeBuffer(VolumeBuffer&& other) noexcept
    : vao_(std::exchange(other.vao_, 0)),
      vertices_(std::exchange(other.vertices_, 0)),
      indices_(std::exchange(other.indices_, 0)),
      cap_indices_(std::exchange(other.cap_indices_, 0)),
      side_indices_(std::exchange(other.side_indices_, 0)) {}

VolumeBuffer& VolumeBuffer::operator=(VolumeBuffer&& other) noexcept {
  if (this != &other) {
    release();
    vao_ = std::exchange(other.vao_, 0);
    vertices_ = std::exchange(other.vertices_, 0);
    indices_ = std::exchange(other.indices_, 0);
    cap_indices_ = std::exchange(other.cap_indices_, 0);
    side_indices_ = std::exchange(other.side_indices_, 0);
  }
  return *this;
}

void VolumeBuffer::release() {
  if (vao_ != 0) glDeleteVertexArrays(1, &vao_);
  if (vertices_ != 0) glDeleteBuffers(1, &vertices_);
  if (indices_ != 0) glDeleteBuffers(1, &indices_);
  vao_ = vertices_ = indices_ = 0;
}

void VolumeBuffer::upload(const std::vector<ShadowVolume>& volumes) {
  std::vector<glm::vec4> vertices;
  std::vector<std::uint32_t> caps, sides;
  for (const ShadowVolume& v : volumes) {
    const auto base = static_cast<std::uint32_t>(vertices.size());
    const std::vector<glm::vec4> f = to_float_vertices(v);
    vertices.insert(vertices.end(), f.begin(), f.end());
    const std::size_t cap_end = 3 * (v.light_cap_triangles + v.dark_cap_triangles);
    for (std::size_t i = 0; i < v.indices.size(); ++i)
      (i < cap_end ? caps : sides).push_back(base + v.indices[i]);
  }
  cap_indices_ = caps.size();
  side_indices_ = sides.size();
  // Sides first: z-pass draws [0, sides), z-fail everything.
  sides.insert(sides.end(), caps.begin(), caps.end());
  if (vao_ == 0) {
    glGenVertexArrays(1, &vao_);
    glGenBuffers(1, &vertices_);
    glGenBuffers(1, &indices_);
    glBindVertexArray(vao_);
    glBindBuffer(GL_ARRAY_BUFFER, vertices_);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, indices_);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 4, GL_FLOAT, GL_FALSE, sizeof(glm::vec4), nullptr);
  }
  glBindVertexArray(vao_);
  glBindBuffer(GL_ARRAY_BUFFER, vertices_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(glm::vec4)),
               vertices.data(), GL_DYNAMIC_DRAW);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER,
               static_cast<GLsizeiptr>(sides.size() * sizeof(std::uint32_t)), sides.data(),
               GL_DYNAMIC_DRAW);
  glBindVertexArray(0);
}

void VolumeBuffer::draw_sides() const {
  if (side_indices_ == 0) return;
  glBindVertexArray(vao_);
  glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(side_indices_), GL_UNSIGNED_INT, nullptr);
  glBindVertexArray(0);
}

void VolumeBuffer::draw_caps() const {
  if (cap_indices_ == 0) return;
  glBindVertexArray(vao_);
  glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(cap_indices_), GL_UNSIGNED_INT,
                 reinterpret_cast<const void*>(side_indices_ * sizeof(std::uint32_t)));
  glBindVertexArray(0);
}

Result<VolumeProgram> VolumeProgram::create() {
  Result<ShaderProgram> p = ShaderProgram::create("shadow volume", kVolumeVertex, kVolumeFragment);
  if (!p) return p.error();
  VolumeProgram out;
  out.program_ = std::move(p).value();
  return out;
}

bool run_volume_pass(const PassContext& ctx, const VolumeProgram& program,
                     const VolumeBuffer& volumes, const Reflection& reflection,
                     const VolumePassDesc& desc) {
  ctx.target.bind();
  const glm::ivec4 vp = ctx.view.setup.viewport;
  glViewport(vp.x, vp.y, vp.z, vp.w);
  glEnable(GL_SCISSOR_TEST);
  glScissor(desc.scissor.x, desc.scissor.y, desc.scissor.width, desc.scissor.height);
  glDisable(GL_BLEND);
  glStencilMask(desc.count_mask);
  glClearStencil(0);
  glClear(GL_STENCIL_BUFFER_BIT);  // only the count bits, only inside the scissor
  if (desc.scissor.empty() || volumes.empty()) return false;

  glColorMask(GL_FALSE, GL_FALSE, GL_FALSE, GL_FALSE);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDepthMask(GL_FALSE);
  glEnable(GL_DEPTH_CLAMP);
  glDisable(GL_CULL_FACE);
  glFrontFace(reflection.flip_winding ? GL_CW : GL_CCW);
  if (reflection.clip_plane != glm::vec4(0.0f))
    glEnable(GL_CLIP_DISTANCE0);
  else
    glDisable(GL_CLIP_DISTANCE0);
  glEnable(GL_STENCIL_TEST);
  if (desc.gate.enabled)
    glStencilFunc(GL_EQUAL, static_cast<GLint>(desc.gate.ref), desc.gate.mask);
  else
    glStencilFunc(GL_ALWAYS, 0, 0xFF);
  const bool z_fail = desc.method == VolumeMethod::kZFail;
  if (z_fail) {
    // Count the volume faces behind the visible surface: exits +1, entries -1.
    glStencilOpSeparate(GL_BACK, GL_KEEP, GL_INCR_WRAP, GL_KEEP);
    glStencilOpSeparate(GL_FRONT, GL_KEEP, GL_DECR_WRAP, GL_KEEP);
  } else {
    // Count the faces in front of it: entries +1, exits -1.
    glStencilOpSeparate(GL_FRONT, GL_KEEP, GL_KEEP, GL_INCR_WRAP);
    glStencilOpSeparate(GL_BACK, GL_KEEP, GL_KEEP, GL_DECR_WRAP);
  }
  const ShaderProgram& p = program.program();
  p.use();
  p.set("u_view_projection", ctx.view.view_projection);
  p.set("u_reflect", reflection.matrix);
  glUniform4fv(glGetUniformLocation(p.id(), "u_clip_plane"), 1, &reflection.clip_plane.x);
  if (desc.samples_query != 0) glBeginQuery(GL_SAMPLES_PASSED, desc.samples_query);
  glDisable(GL_POLYGON_OFFSET_FILL);
  volumes.draw_sides();
  if (z_fail) {
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(1.0f, 2.0f);
    volumes.draw_caps();
  }
  if (desc.samples_query != 0) glEndQuery(GL_SAMPLES_PASSED);

  glStencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
  glStencilMask(0xFF);
  glDisable(GL_POLYGON_OFFSET_FILL);
  glDisable(GL_DEPTH_CLAMP);
  glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
  glDepthMask(GL_TRUE);
  return true;
}

ScissorRect volume_scissor(const ViewState& view, const ShadowLight& light,
                           const std::vector<CasterBounds>& casters) {
  const glm::ivec4 vp = view.setup.viewport;
  ScissorRect r = shadow_scissor(glm::dmat4(view.setup.view), glm::dmat4(view.setup.projection),
                                 vp.z, vp.w, light, casters);
  if (r.empty()) return r;
  r.x += vp.x;
  r.y += vp.y;
  return r;
}

}  // namespace wallsync::render
