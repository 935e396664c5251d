#include "render/culling.h"

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

namespace wallsync::render {

Frustum frustum_from_matrix(const glm::mat4& m) {
  const glm::mat4 t = glm::transpose(m);  // rows of m as columns of t
  Frustum f;
  f.planes[0] = t[3] + t[0];  // left
  f.planes[1] = t[3] - t[0];  // right
  f.planes[2] = t[3] + t[1];  // bottom
  f.planes[3] = t[3] - t[1];  // top
  f.planes[4] = t[3] + t[2];  // near
  f.planes[5] = t[3] - t[2];  // far (degenerate for an infinite projection: harmless)
  for (glm::vec4& p : f.planes) {
    const float len = glm::length(glm::vec3(p));
    if (len > 0.0f) p /= len;
  }
  return f;
}

bool intersects(const Frustum& frustum, const Aabb& box) {
  for (const glm::vec4& p : frustum.planes) {
    // The box corner furthest along the plane normal.
    const glm::vec3 v{p.x >= 0 ? box.max.x : box.min.x, p.y >= 0 ? box.max.y : box.min.y,
                      p.z >= 0 ? box.max.z : box.min.z};
    if (glm::dot(glm::vec3(p), v) + p.w < 0.0f) return false;
  }
  return true;
}

}  // namespace wallsync::render
