// Per-view frustum culling of instances by world-space bounding boxes.
//
// The planes come from projection · view (Gribb–Hartmann); a box is culled
// only when it lies entirely outside one plane, so culling is conservative:
// it never drops an instance that covers a pixel. This is what keeps the sum
// of per-tile render times close to one full-wall render.
// Thread safety: pure functions and values.
#pragma once

#include <array>

#include <glm/mat4x4.hpp>
#include <glm/vec4.hpp>

#include "render/scene.h"

namespace wallsync::render {

struct Frustum {
  std::array<glm::vec4, 6> planes;  // inside: dot(plane, (p, 1)) >= 0
};

Frustum frustum_from_matrix(const glm::mat4& view_projection);
bool intersects(const Frustum& frustum, const Aabb& box);

}  // namespace wallsync::render
