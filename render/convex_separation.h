// Conservative disjointness of two convex polyhedral sets, for pass decisions.
//
// A set is the convex hull of finite points plus the cone of recession
// directions: hull(points) + {sum t_k d_k, t_k >= 0}. That expresses boxes,
// pyramids, frusta with an infinite far plane, and shadow regions swept to
// infinity. The test is the separating-axis theorem with, as candidate axes,
// the cross products of every pair of edge vectors (point differences and
// directions) of both sets: a superset of the face normals and edge-edge
// crosses the theorem needs, so "disjoint" is exact up to rounding. A gap must
// exceed a small relative tolerance to count, so near-touching sets are
// reported as intersecting: callers use "disjoint" to skip work or to choose
// z-pass, where a false "intersecting" only costs speed.
// Thread safety: pure functions.
#pragma once

#include <vector>

#include <glm/vec3.hpp>

namespace wallsync::render {

struct ConvexSet {
  std::vector<glm::dvec3> points;      // at least one
  std::vector<glm::dvec3> directions;  // recession directions, may be empty
};

// True only when a separating plane with a clear gap exists.
bool convex_sets_disjoint(const ConvexSet& a, const ConvexSet& b);

}  // namespace wallsync::render
