// Edge adjacency of a triangle mesh, for silhouettes and the closed-manifold check.
//
// Vertices are first welded by position (OBJ meshes repeat a position once per
// face for its normals or texture coordinates; adjacency must see one vertex).
// Welding merges positions closer than `weld_epsilon` x (bounding-box diagonal),
// greedily in vertex order, so the result is deterministic.
//
// Degenerate triangles: a triangle whose welded corners repeat a vertex
// ("collapsed") has two coincident edges that cancel; it is left out of the
// adjacency, which is exact. A triangle with three distinct but collinear
// corners ("zero area") is kept: its edges are real topology (it fills a
// T-junction), and whatever facing it is given, its caps have no area and its
// side quads cancel, so shadow volumes stay correct. Both kinds are counted.
//
// Triangle index t here is the mesh's triangle t (indices[3t..3t+2]), so
// primitive ids and per-triangle flags line up with the Mesh.
// Thread safety: plain values and pure functions.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "config/result.h"
#include "render/mesh.h"

namespace wallsync::render {

inline constexpr std::uint32_t kNoFace = 0xffffffffu;
inline constexpr double kDefaultWeldEpsilon = 1e-6;  // relative to the bbox diagonal

struct TopologyEdge {
  std::uint32_t v0 = 0;  // welded vertex ids, v0 < v1
  std::uint32_t v1 = 0;
  // The first two faces using the edge (kNoFace when absent) and whether each
  // runs v0 -> v1 (forward) in its counter-clockwise order.
  std::array<std::uint32_t, 2> face{kNoFace, kNoFace};
  std::array<bool, 2> forward{false, false};
  std::uint32_t face_count = 0;  // all incidences; more than 2 is non-manifold
};

struct MeshTopology {
  std::vector<glm::dvec3> positions;           // welded, model space
  std::vector<std::uint32_t> welded_of;        // mesh vertex -> welded vertex
  std::vector<std::array<std::uint32_t, 3>> triangles;  // welded corners, per mesh triangle
  std::vector<std::uint8_t> collapsed;         // 1: repeats a welded vertex, not in edges
  std::vector<std::uint8_t> zero_area;         // 1: collinear corners (collapsed included)
  std::vector<TopologyEdge> edges;
  // Per triangle, the edge index of sides (c0,c1), (c1,c2), (c2,c0); kNoFace if collapsed.
  std::vector<std::array<std::uint32_t, 3>> triangle_edges;
  std::size_t collapsed_count = 0;
  std::size_t zero_area_count = 0;  // collapsed included
};

// Welds and builds the adjacency. Fails (kInvalidInput, naming the mesh and the
// triangle) when the index count is not a multiple of 3 or an index is out of range.
Result<MeshTopology> build_topology(const Mesh& mesh, double weld_epsilon = kDefaultWeldEpsilon);

// Same, on raw positions and indices (used for meshes built in code, e.g. the
// shadow volume itself). `name` only labels error messages.
Result<MeshTopology> build_topology(const std::vector<glm::dvec3>& positions,
                                    const std::vector<std::uint32_t>& indices,
                                    const std::string& name,
                                    double weld_epsilon = kDefaultWeldEpsilon);

enum class ManifoldProblem {
  kNone,
  kNoTriangles,          // nothing but collapsed triangles (or nothing at all)
  kOpenEdge,             // an edge with one face: a hole
  kNonManifoldEdge,      // an edge with three or more faces
  kInconsistentOrientation,  // two faces run the edge the same way
};

struct ManifoldCheck {
  bool closed = false;
  ManifoldProblem problem = ManifoldProblem::kNone;
  std::uint32_t edge = kNoFace;  // index into MeshTopology::edges, kNoFace if none
  glm::dvec3 a{0.0};             // the offending edge's welded end points (model space)
  glm::dvec3 b{0.0};
  std::string message;           // one line, e.g. "open edge (1, 0, 0)-(1, 1, 0): 1 face"
};

// Closed 2-manifold: every edge has exactly two faces running it in opposite
// directions. Reports the first offending edge in edge order. Vertex manifoldness
// (two cones touching at a vertex) is not checked: it does not break volumes.
ManifoldCheck check_closed_manifold(const MeshTopology& topology);

// Convenience: build_topology + check_closed_manifold; false for invalid meshes.
bool is_closed_manifold(const Mesh& mesh);

}  // namespace wallsync::render
