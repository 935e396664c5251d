// Triangle meshes and scene geometry shared by the GL passes and the CPU oracles.
//
// A Mesh is indexed triangles in its own model space. A closed 2-manifold mesh
// (every edge shared by exactly two faces) can cast stencil shadow volumes;
// others (and alpha-tested "fence" meshes) cast through the shadow map.
// Thread safety: plain values.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

namespace wallsync::render {

struct Mesh {
  std::string name;
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;      // per vertex, same size as positions
  std::vector<std::uint32_t> indices;  // three per triangle, counter-clockwise front faces
  bool alpha_tested = false;           // fence: procedural cut-out (render/fence.h), no volumes
};

struct Material {
  glm::vec3 diffuse{0.8f};
  glm::vec3 specular{0.2f};
  float shininess = 32.0f;
};

// One placed mesh. The primitive id of triangle t of instance i is
// `first_primitive_id + t`, unique across the scene (for ID images).
struct MeshInstance {
  std::uint32_t mesh = 0;  // index into Scene::meshes
  glm::mat4 model{1.0f};
  Material material;
  bool casts_shadows = true;
  std::uint32_t first_primitive_id = 1;  // 0 means "no primitive" (clear)
};

}  // namespace wallsync::render
