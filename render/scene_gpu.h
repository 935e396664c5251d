// A Scene's meshes uploaded to GL buffers, plus the programs the passes use.
//
// One vertex array per mesh (attribute 0 position, 1 normal; indexed
// uint32 triangles) and one for the unit mirror quad. Vertex arrays are not
// shared between contexts: a SceneGpu belongs to the context that made it.
// Requires: a current GL context. Thread safety: none.
#pragma once

#include <cstdint>
#include <vector>

#include <epoxy/gl.h>
#include <glm/vec4.hpp>

#include "config/result.h"
#include "render/scene.h"
#include "render/shader_program.h"

namespace wallsync::render {

struct GpuMesh {
  GLuint vao = 0;
  GLuint vertex_buffer = 0;
  GLuint index_buffer = 0;
  GLsizei index_count = 0;
};

class SceneGpu {
 public:
  static Result<SceneGpu> create(const Scene& scene);
  SceneGpu() = default;
  ~SceneGpu();
  SceneGpu(SceneGpu&& other) noexcept;
  SceneGpu& operator=(SceneGpu&& other) noexcept;
  SceneGpu(const SceneGpu&) = delete;
  SceneGpu& operator=(const SceneGpu&) = delete;

  const GpuMesh& mesh(std::uint32_t index) const { return meshes_.at(index); }
  const GpuMesh& mirror_quad() const { return mirror_quad_; }
  // Blinn-Phong surfaces: colour to location 0, primitive id to location 1.
  const ShaderProgram& surface_program() const { return surface_; }
  // The surface program's lights, two texels each (position, colour), in a
  // buffer texture: any number of them fits, where a uniform array would cap it.
  void upload_lights(const std::vector<glm::vec4>& texels) const;
  const std::vector<Aabb>& mesh_bounds() const { return bounds_; }

 private:
  void release();
  std::vector<GpuMesh> meshes_;
  GpuMesh mirror_quad_;
  std::vector<Aabb> bounds_;
  ShaderProgram surface_;
  GLuint light_buffer_ = 0;
  GLuint light_texture_ = 0;
};

}  // namespace wallsync::render
