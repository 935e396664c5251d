// Triangulation of one polygon face (an OBJ "f" line with more than three
// corners), concave ones included.
//
// The polygon is projected onto its best-fit plane (Newell normal) and cut by
// ear clipping. A polygon that a fan from its first corner covers exactly
// (every convex one, many concave ones) takes an O(n) fan instead, so huge
// convex n-gons stay cheap. A strictly convex quad is split along its shorter
// diagonal (in 3D) instead: the gentler fold for a non-planar one. Every
// triangle keeps the polygon's winding, which front faces and shadow volumes
// depend on. A self-intersecting or degenerate polygon still yields n - 2
// triangles (the best the input allows).
// Thread safety: pure function.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

namespace wallsync::render {

// Requires: corners.size() >= 3. Returns 3 * (n - 2) indices into `corners`.
std::vector<std::uint32_t> triangulate_polygon(const std::vector<glm::dvec3>& corners);

}  // namespace wallsync::render
