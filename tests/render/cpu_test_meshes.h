// Small closed and open meshes built in code for the CPU render tests, plus
// independent geometric checks (signed volume, winding number) used as oracles.
// Independent of render/primitives on purpose: these tests pin the topology
// code, not the scene builders.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "render/mesh.h"

namespace wallsync::render::testing {

// Cube [-h, h]^3 with 8 shared vertices, counter-clockwise seen from outside.
inline Mesh indexed_cube(float h = 1.0f) {
  Mesh m;
  m.name = "cube";
  for (int i = 0; i < 8; ++i)
    m.positions.push_back({(i & 1) ? h : -h, (i & 2) ? h : -h, (i & 4) ? h : -h});
  // Each face as a quad (a, b, c, d) counter-clockwise from outside.
  const std::uint32_t quads[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                     {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  for (const auto& q : quads) m.indices.insert(m.indices.end(), {q[0], q[1], q[2], q[0], q[2], q[3]});
  m.normals.assign(m.positions.size(), glm::vec3(0.0f));
  return m;
}

// The same cube as an OBJ exporter writes it: 4 own vertices per face (24), so
// that each face can carry its own normal. `jitter` moves every copy slightly.
inline Mesh face_vertex_cube(float h = 1.0f, float jitter = 0.0f) {
  const Mesh shared = indexed_cube(h);
  Mesh m;
  m.name = "obj-cube";
  for (std::size_t t = 0; t < shared.indices.size(); ++t) {
    // Positions per face: reuse the quad's corners by triangle order.
    const glm::vec3 p = shared.positions[shared.indices[t]];
    const float j = jitter * static_cast<float>((t % 5) + 1) / 5.0f;
    m.positions.push_back(p + glm::vec3(j, -j, j));
    m.indices.push_back(static_cast<std::uint32_t>(t));
  }
  m.normals.assign(m.positions.size(), glm::vec3(0.0f));
  return m;
}

// Torus around +y with a duplicated seam ((nu+1) x (nv+1) vertices).
inline Mesh torus(float major, float minor, int nu, int nv) {
  Mesh m;
  m.name = "torus";
  for (int i = 0; i <= nu; ++i)
    for (int j = 0; j <= nv; ++j) {
      // The seam repeats the first row and column exactly, as generators do.
      const double u = 2.0 * std::numbers::pi * (i % nu) / nu, v = 2.0 * std::numbers::pi * (j % nv) / nv;
      const double r = major + minor * std::cos(v);
      m.positions.push_back(glm::vec3(glm::dvec3(r * std::cos(u), minor * std::sin(v), -r * std::sin(u))));
    }
  auto at = [nv](int i, int j) { return static_cast<std::uint32_t>(i * (nv + 1) + j); };
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j)
      m.indices.insert(m.indices.end(), {at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j), at(i + 1, j + 1), at(i, j + 1)});
  m.normals.assign(m.positions.size(), glm::vec3(0.0f));
  return m;
}

// UV sphere with (stacks+1) x (slices+1) vertices: the pole rows repeat one
// position, so the pole quads give collapsed triangles (2 x slices of them).
inline Mesh uv_sphere(float radius, int slices, int stacks) {
  Mesh m;
  m.name = "sphere";
  for (int i = 0; i <= stacks; ++i)
    for (int j = 0; j <= slices; ++j) {
      const double theta = std::numbers::pi * i / stacks, phi = 2.0 * std::numbers::pi * (j % slices) / slices;
      const double st = (i == 0 || i == stacks) ? 0.0 : std::sin(theta);
      m.positions.push_back(glm::vec3(glm::dvec3(radius * st * std::cos(phi), radius * std::cos(theta),
                                                 -radius * st * std::sin(phi))));
    }
  auto at = [slices](int i, int j) { return static_cast<std::uint32_t>(i * (slices + 1) + j); };
  for (int i = 0; i < stacks; ++i)
    for (int j = 0; j < slices; ++j)
      m.indices.insert(m.indices.end(), {at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j), at(i + 1, j + 1), at(i, j + 1)});
  m.normals.assign(m.positions.size(), glm::vec3(0.0f));
  return m;
}

// Signed volume of a closed triangle mesh (divergence theorem): positive when
// the faces are counter-clockwise seen from outside.
inline double signed_volume(const std::vector<glm::dvec3>& p, const std::vector<std::uint32_t>& idx) {
  double v = 0;
  for (std::size_t t = 0; t + 2 < idx.size(); t += 3)
    v += glm::dot(p[idx[t]], glm::cross(p[idx[t + 1]], p[idx[t + 2]])) / 6.0;
  return v;
}

// Winding number of a closed triangle mesh around q (sum of solid angles / 4 pi,
// Van Oosterom and Strackee): 1 inside a positively oriented mesh, 0 outside.
inline double winding_number(const std::vector<glm::dvec3>& p, const std::vector<std::uint32_t>& idx,
                             const glm::dvec3& q) {
  double total = 0;
  for (std::size_t t = 0; t + 2 < idx.size(); t += 3) {
    const glm::dvec3 a = p[idx[t]] - q, b = p[idx[t + 1]] - q, c = p[idx[t + 2]] - q;
    const double la = glm::length(a), lb = glm::length(b), lc = glm::length(c);
    const double num = glm::dot(a, glm::cross(b, c));
    const double den = la * lb * lc + glm::dot(a, b) * lc + glm::dot(a, c) * lb + glm::dot(b, c) * la;
    total += 2.0 * std::atan2(num, den);
  }
  return total / (4.0 * std::numbers::pi);
}

// A homogeneous volume made finite: each w = 0 vertex (dir, 0), paired with the
// finite vertex i of the same index - n, becomes finite_i + t_far * dir. Planes
// through the light stay planes, so near the caster the finite volume equals
// the infinite one.
inline std::vector<glm::dvec3> truncate_volume(const std::vector<glm::dvec4>& vertices, double t_far) {
  const std::size_t n = vertices.size() / 2;
  std::vector<glm::dvec3> out(vertices.size());
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = glm::dvec3(vertices[i]);
    out[i + n] = out[i] + t_far * glm::dvec3(vertices[i + n]);
  }
  return out;
}

}  // namespace wallsync::render::testing
