#include "render/primitives.h"

#include <cmath>
#include <cstdint>

namespace wallsync::render {
namespace {

constexpr float kPi = 3.14159265358979f;

void add_vertex(Mesh& m, glm::vec3 p, glm::vec3 n) {
  m.positions.push_back(p);
  m.normals.push_back(n);
}

void add_tri(Mesh& m, std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  m.indices.insert(m.indices.end(), {a, b, c});
}

}  // namespace

Mesh make_box(const std::string& name, glm::vec3 size) {
  Mesh m;
  m.name = name;
  const glm::vec3 h = size * 0.5f;
  // Each face: normal n, and two in-plane axes u, v with u × v = n.
  const glm::vec3 normals[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (const glm::vec3& n : normals) {
    const glm::vec3 u = std::abs(n.y) > 0.5f ? glm::vec3(1, 0, 0) * n.y : glm::vec3(-n.z, 0, n.x);
    const glm::vec3 v = glm::cross(n, u);
    const auto base = static_cast<std::uint32_t>(m.positions.size());
    for (const glm::vec2 c : {glm::vec2(-1, -1), glm::vec2(1, -1), glm::vec2(1, 1), glm::vec2(-1, 1)})
      add_vertex(m, (n + u * c.x + v * c.y) * h, n);
    add_tri(m, base, base + 1, base + 2);
    add_tri(m, base, base + 2, base + 3);
  }
  return m;
}

Mesh make_sphere(const std::string& name, float radius, int slices, int stacks) {
  Mesh m;
  m.name = name;
  add_vertex(m, {0, radius, 0}, {0, 1, 0});  // north pole, shared
  for (int i = 1; i < stacks; ++i) {
    const float phi = kPi * static_cast<float>(i) / static_cast<float>(stacks);
    for (int j = 0; j < slices; ++j) {
      const float theta = 2.0f * kPi * static_cast<float>(j) / static_cast<float>(slices);
      const glm::vec3 n{std::sin(phi) * std::cos(theta), std::cos(phi), -std::sin(phi) * std::sin(theta)};
      add_vertex(m, n * radius, n);
    }
  }
  const auto south = static_cast<std::uint32_t>(m.positions.size());
  add_vertex(m, {0, -radius, 0}, {0, -1, 0});
  const auto ring = [&](int i, int j) {
    return static_cast<std::uint32_t>(1 + (i - 1) * slices + (j % slices));
  };
  for (int j = 0; j < slices; ++j) add_tri(m, 0, ring(1, j), ring(1, j + 1));
  for (int i = 1; i + 1 < stacks; ++i) {
    for (int j = 0; j < slices; ++j) {
      add_tri(m, ring(i, j), ring(i + 1, j), ring(i + 1, j + 1));
      add_tri(m, ring(i, j), ring(i + 1, j + 1), ring(i, j + 1));
    }
  }
  for (int j = 0; j < slices; ++j) add_tri(m, south, ring(stacks - 1, j + 1), ring(stacks - 1, j));
  return m;
}

Mesh make_torus(const std::string& name, float major_radius, float minor_radius, int major_segments,
                int minor_segments) {
  Mesh m;
  m.name = name;
  for (int i = 0; i < major_segments; ++i) {
    const float u = 2.0f * kPi * static_cast<float>(i) / static_cast<float>(major_segments);
    const glm::vec3 dir{std::cos(u), 0.0f, -std::sin(u)};
    for (int j = 0; j < minor_segments; ++j) {
      const float v = 2.0f * kPi * static_cast<float>(j) / static_cast<float>(minor_segments);
      const glm::vec3 n = dir * std::cos(v) + glm::vec3(0, std::sin(v), 0);
      add_vertex(m, dir * major_radius + n * minor_radius, n);
    }
  }
  const auto idx = [&](int i, int j) {
    return static_cast<std::uint32_t>((i % major_segments) * minor_segments + (j % minor_segments));
  };
  for (int i = 0; i < major_segments; ++i) {
    for (int j = 0; j < minor_segments; ++j) {
      add_tri(m, idx(i, j), idx(i + 1, j), idx(i + 1, j + 1));
      add_tri(m, idx(i, j), idx(i + 1, j + 1), idx(i, j + 1));
    }
  }
  return m;
}

Mesh make_plane(const std::string& name, float size) {
  Mesh m;
  m.name = name;
  const float h = size * 0.5f;
  const glm::vec3 n{0, 1, 0};
  add_vertex(m, {-h, 0, h}, n);
  add_vertex(m, {h, 0, h}, n);
  add_vertex(m, {h, 0, -h}, n);
  add_vertex(m, {-h, 0, -h}, n);
  add_tri(m, 0, 1, 2);
  add_tri(m, 0, 2, 3);
  return m;
}

Mesh make_quad(const std::string& name, float width, float height) {
  Mesh m;
  m.name = name;
  const float w = width * 0.5f, h = height * 0.5f;
  const glm::vec3 n{0, 0, 1};
  add_vertex(m, {-w, -h, 0}, n);
  add_vertex(m, {w, -h, 0}, n);
  add_vertex(m, {w, h, 0}, n);
  add_vertex(m, {-w, h, 0}, n);
  add_tri(m, 0, 1, 2);
  add_tri(m, 0, 2, 3);
  return m;
}

}  // namespace wallsync::render
