#include "render/mesh_topology.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <tuple>
#include <unordered_map>

#include <glm/geometric.hpp>

namespace wallsync::render {
namespace {

// Below this sine of the corner angle a triangle counts as zero-area: its
// normal would be noise.
constexpr double kZeroAreaSine = 1e-9;

struct CellKey {
  std::int64_t x, y, z;
  bool operator==(const CellKey&) const = default;
};

struct CellHash {
  std::size_t operator()(const CellKey& k) const {
    std::uint64_t h = static_cast<std::uint64_t>(k.x) * 0x9e3779b97f4a7c15ull;
    h ^= static_cast<std::uint64_t>(k.y) * 0xc2b2ae3d27d4eb4full + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint64_t>(k.z) * 0x165667b19e3779f9ull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h);
  }
};

std::string format_point(const glm::dvec3& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.6g, %.6g, %.6g)", p.x, p.y, p.z);
  return buf;
}

// Greedy weld on a hash grid of cell size eps: a vertex joins the first earlier
// welded vertex within eps (checked in the 27 neighbouring cells).
void weld(const std::vector<glm::dvec3>& in, double eps, MeshTopology& out) {
  out.welded_of.resize(in.size());
  if (eps <= 0.0) {
    // Exact equality only (a mesh whose positions all coincide has eps 0).
    std::map<std::tuple<double, double, double>, std::uint32_t> exact;
    for (std::size_t i = 0; i < in.size(); ++i) {
      auto [it, inserted] = exact.try_emplace(std::tuple{in[i].x, in[i].y, in[i].z},
                                              static_cast<std::uint32_t>(out.positions.size()));
      if (inserted) out.positions.push_back(in[i]);
      out.welded_of[i] = it->second;
    }
    return;
  }
  std::unordered_map<CellKey, std::vector<std::uint32_t>, CellHash> grid;
  for (std::size_t i = 0; i < in.size(); ++i) {
    const glm::dvec3& p = in[i];
    const CellKey c{static_cast<std::int64_t>(std::floor(p.x / eps)),
                    static_cast<std::int64_t>(std::floor(p.y / eps)),
                    static_cast<std::int64_t>(std::floor(p.z / eps))};
    std::uint32_t found = kNoFace;
    for (std::int64_t dx = -1; dx <= 1 && found == kNoFace; ++dx)
      for (std::int64_t dy = -1; dy <= 1 && found == kNoFace; ++dy)
        for (std::int64_t dz = -1; dz <= 1 && found == kNoFace; ++dz) {
          auto it = grid.find(CellKey{c.x + dx, c.y + dy, c.z + dz});
          if (it == grid.end()) continue;
          for (std::uint32_t w : it->second)
            if (glm::distance(out.positions[w], p) <= eps) {
              found = w;
              break;
            }
        }
    if (found == kNoFace) {
      found = static_cast<std::uint32_t>(out.positions.size());
      out.positions.push_back(p);
      grid[c].push_back(found);
    }
    out.welded_of[i] = found;
  }
}

bool is_zero_area(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const double l2 = std::max({glm::dot(b - a, b - a), glm::dot(c - a, c - a), glm::dot(c - b, c - b)});
  return glm::length(glm::cross(b - a, c - a)) <= kZeroAreaSine * l2;
}

}  // namespace

Result<MeshTopology> build_topology(const std::vector<glm::dvec3>& positions,
                                    const std::vector<std::uint32_t>& indices,
                                    const std::string& name, double weld_epsilon) {
  if (indices.size() % 3 != 0)
    return make_error(ErrorCode::kInvalidInput,
                      "mesh '" + name + "': " + std::to_string(indices.size()) +
                          " indices is not a multiple of 3");
  for (std::size_t i = 0; i < indices.size(); ++i)
    if (indices[i] >= positions.size())
      return make_error(ErrorCode::kInvalidInput,
                        "mesh '" + name + "': triangle " + std::to_string(i / 3) + " uses vertex " +
                            std::to_string(indices[i]) + " of " + std::to_string(positions.size()));

  MeshTopology topo;
  double diagonal = 0.0;
  if (!positions.empty()) {
    glm::dvec3 lo = positions[0], hi = positions[0];
    for (const auto& p : positions) {
      lo = glm::min(lo, p);
      hi = glm::max(hi, p);
    }
    diagonal = glm::length(hi - lo);
  }
  weld(positions, weld_epsilon * diagonal, topo);

  const std::size_t n_tri = indices.size() / 3;
  topo.triangles.resize(n_tri);
  topo.collapsed.assign(n_tri, 0);
  topo.zero_area.assign(n_tri, 0);
  topo.triangle_edges.assign(n_tri, {kNoFace, kNoFace, kNoFace});
  std::unordered_map<std::uint64_t, std::uint32_t> edge_of;
  for (std::size_t t = 0; t < n_tri; ++t) {
    std::array<std::uint32_t, 3> c{topo.welded_of[indices[3 * t]], topo.welded_of[indices[3 * t + 1]],
                                   topo.welded_of[indices[3 * t + 2]]};
    topo.triangles[t] = c;
    if (c[0] == c[1] || c[1] == c[2] || c[2] == c[0]) {
      topo.collapsed[t] = topo.zero_area[t] = 1;
      ++topo.collapsed_count;
      ++topo.zero_area_count;
      continue;
    }
    if (is_zero_area(topo.positions[c[0]], topo.positions[c[1]], topo.positions[c[2]])) {
      topo.zero_area[t] = 1;
      ++topo.zero_area_count;
    }
    for (int s = 0; s < 3; ++s) {
      const std::uint32_t from = c[s], to = c[(s + 1) % 3];
      const std::uint32_t lo = std::min(from, to), hi = std::max(from, to);
      const std::uint64_t key = (static_cast<std::uint64_t>(lo) << 32) | hi;
      auto [it, inserted] = edge_of.try_emplace(key, static_cast<std::uint32_t>(topo.edges.size()));
      if (inserted) topo.edges.push_back(TopologyEdge{lo, hi, {kNoFace, kNoFace}, {false, false}, 0});
      TopologyEdge& e = topo.edges[it->second];
      if (e.face_count < 2) {
        e.face[e.face_count] = static_cast<std::uint32_t>(t);
        e.forward[e.face_count] = from == lo;
      }
      ++e.face_count;
      topo.triangle_edges[t][static_cast<std::size_t>(s)] = it->second;
    }
  }
  return topo;
}

Result<MeshTopology> build_topology(const Mesh& mesh, double weld_epsilon) {
  std::vector<glm::dvec3> positions(mesh.positions.begin(), mesh.positions.end());
  return build_topology(positions, mesh.indices, mesh.name, weld_epsilon);
}

ManifoldCheck check_closed_manifold(const MeshTopology& topology) {
  ManifoldCheck check;
  if (topology.edges.empty()) {
    check.problem = ManifoldProblem::kNoTriangles;
    check.message = "no triangles with three distinct corners";
    return check;
  }
  for (std::size_t i = 0; i < topology.edges.size(); ++i) {
    const TopologyEdge& e = topology.edges[i];
    ManifoldProblem problem = ManifoldProblem::kNone;
    if (e.face_count == 1) problem = ManifoldProblem::kOpenEdge;
    else if (e.face_count > 2) problem = ManifoldProblem::kNonManifoldEdge;
    else if (e.forward[0] == e.forward[1]) problem = ManifoldProblem::kInconsistentOrientation;
    if (problem == ManifoldProblem::kNone) continue;
    check.problem = problem;
    check.edge = static_cast<std::uint32_t>(i);
    check.a = topology.positions[e.v0];
    check.b = topology.positions[e.v1];
    const std::string where = format_point(check.a) + "-" + format_point(check.b);
    switch (problem) {
      case ManifoldProblem::kOpenEdge: check.message = "open edge " + where + ": 1 face"; break;
      case ManifoldProblem::kNonManifoldEdge:
        check.message = "non-manifold edge " + where + ": " + std::to_string(e.face_count) + " faces";
        break;
      default: check.message = "inconsistently oriented faces at edge " + where; break;
    }
    return check;
  }
  check.closed = true;
  return check;
}

bool is_closed_manifold(const Mesh& mesh) {
  auto topo = build_topology(mesh);
  return topo.ok() && check_closed_manifold(*topo).closed;
}

}  // namespace wallsync::render
