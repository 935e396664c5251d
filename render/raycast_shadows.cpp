#include "render/raycast_shadows.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include "render/fence.h"

namespace wallsync::render {
namespace {

void require(bool cond, const char* what) {
  if (!cond) {
    std::fprintf(stderr, "wallsync: bug: ray-cast shadows: %s\n", what);
    std::abort();
  }
}

constexpr std::uint32_t kLeafSize = 4;
// A ray this close to parallel to a triangle's plane (relative) misses it:
// its hit point would be noise.
constexpr double kParallel = 1e-14;
constexpr double kDepthStep = 1.0 / 16777216.0;  // one step of a 24-bit depth buffer

bool ray_box(const glm::dvec3& lo, const glm::dvec3& hi, const glm::dvec3& o, const glm::dvec3& inv_d,
             double t_min, double t_max) {
  for (int k = 0; k < 3; ++k) {
    double t0 = (lo[k] - o[k]) * inv_d[k], t1 = (hi[k] - o[k]) * inv_d[k];
    if (t0 > t1) std::swap(t0, t1);
    if (std::isnan(t0) || std::isnan(t1)) continue;  // 0 * inf: origin on the slab plane
    t_min = std::max(t_min, t0);
    t_max = std::min(t_max, t1);
    if (t_min > t_max) return false;
  }
  return true;
}

glm::dvec3 unproject(const glm::dmat4& inv_vp, double x_ndc, double y_ndc, double z_ndc) {
  const glm::dvec4 h = inv_vp * glm::dvec4(x_ndc, y_ndc, z_ndc, 1.0);
  return glm::dvec3(h) / h.w;
}

}  // namespace

ShadowCasters::ShadowCasters(const std::vector<Mesh>& meshes, const std::vector<MeshInstance>& instances)
    : ShadowCasters(meshes, instances, [&] {
        std::vector<std::uint8_t> inc(instances.size());
        for (std::size_t i = 0; i < instances.size(); ++i) inc[i] = instances[i].casts_shadows ? 1 : 0;
        return inc;
      }()) {}

ShadowCasters::ShadowCasters(const std::vector<Mesh>& meshes, const std::vector<MeshInstance>& instances,
                             const std::vector<std::uint8_t>& include) {
  require(include.size() == instances.size(), "include mask size differs from the instance count");
  for (std::size_t i = 0; i < instances.size(); ++i) {
    if (!include[i]) continue;
    const MeshInstance& inst = instances[i];
    require(inst.mesh < meshes.size(), "instance names a missing mesh");
    const Mesh& mesh = meshes[inst.mesh];
    const glm::dmat4 model(inst.model);
    auto world = [&](std::uint32_t idx) {
      require(idx < mesh.positions.size(), "index out of range");
      const glm::dvec4 h = model * glm::dvec4(glm::dvec3(mesh.positions[idx]), 1.0);
      return glm::dvec3(h) / h.w;
    };
    for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
      const glm::dvec3 a = world(mesh.indices[t]), b = world(mesh.indices[t + 1]), c = world(mesh.indices[t + 2]);
      Triangle tri{a, b - a, c - a, inst.first_primitive_id + static_cast<std::uint32_t>(t / 3),
                   mesh.alpha_tested, {}, {}, {}};
      if (tri.fence) {
        const glm::dvec3 ma(mesh.positions[mesh.indices[t]]);
        tri.ma = ma;
        tri.me1 = glm::dvec3(mesh.positions[mesh.indices[t + 1]]) - ma;
        tri.me2 = glm::dvec3(mesh.positions[mesh.indices[t + 2]]) - ma;
      }
      tris_.push_back(tri);
    }
  }
  if (!tris_.empty()) build(0, static_cast<std::uint32_t>(tris_.size()));
}

// Median split on the longest axis of the centroids' bounds.
void ShadowCasters::build(std::uint32_t first, std::uint32_t count) {
  const auto node_index = static_cast<std::uint32_t>(nodes_.size());
  nodes_.push_back({});
  glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
  glm::dvec3 clo = lo, chi = hi;
  for (std::uint32_t i = first; i < first + count; ++i) {
    const Triangle& t = tris_[i];
    for (const glm::dvec3& p : {t.a, t.a + t.e1, t.a + t.e2}) {
      lo = glm::min(lo, p);
      hi = glm::max(hi, p);
    }
    const glm::dvec3 centre = t.a + (t.e1 + t.e2) / 3.0;
    clo = glm::min(clo, centre);
    chi = glm::max(chi, centre);
  }
  nodes_[node_index].lo = lo;
  nodes_[node_index].hi = hi;
  if (count <= kLeafSize) {
    nodes_[node_index].first = first;
    nodes_[node_index].count = count;
    return;
  }
  const glm::dvec3 ext = chi - clo;
  const int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : (ext.y >= ext.z ? 1 : 2);
  const std::uint32_t half = count / 2;
  std::nth_element(tris_.begin() + first, tris_.begin() + first + half, tris_.begin() + first + count,
                   [axis](const Triangle& p, const Triangle& q) {
                     return (3.0 * p.a + p.e1 + p.e2)[axis] < (3.0 * q.a + q.e1 + q.e2)[axis];
                   });
  build(first, half);
  nodes_[node_index].first = static_cast<std::uint32_t>(nodes_.size());
  nodes_[node_index].count = 0;
  build(first + half, count - half);
}

bool ShadowCasters::hits(const Triangle& t, const glm::dvec3& o, const glm::dvec3& d, double t_min,
                         double t_max) const {
  const glm::dvec3 p = glm::cross(d, t.e2);
  const double det = glm::dot(t.e1, p);
  if (!(std::abs(det) > kParallel * glm::length(t.e1) * glm::length(t.e2) * glm::length(d))) return false;
  const double inv = 1.0 / det;
  const glm::dvec3 s = o - t.a;
  const double u = glm::dot(s, p) * inv;
  if (u < 0.0 || u > 1.0) return false;
  const glm::dvec3 q = glm::cross(s, t.e1);
  const double v = glm::dot(d, q) * inv;
  if (v < 0.0 || u + v > 1.0) return false;
  const double dist = glm::dot(t.e2, q) * inv;
  if (!(dist > t_min && dist < t_max)) return false;
  // Barycentrics survive the (affine) model matrix: the model-space hit point.
  return !(t.fence && fence_hole(t.ma + u * t.me1 + v * t.me2));
}

bool ShadowCasters::occluded(const glm::dvec3& from, const ShadowLight& light, double t_min,
                             std::uint32_t skip_id) const {
  if (nodes_.empty()) return false;
  glm::dvec3 d;
  double t_max;
  if (light.kind == ShadowLight::Kind::kPoint) {
    d = light.position - from;
    t_max = glm::length(d);
    if (!(t_max > 0)) return false;
    d /= t_max;
  } else {
    d = -glm::normalize(light.direction);
    t_max = std::numeric_limits<double>::infinity();
  }
  const glm::dvec3 inv_d(1.0 / d.x, 1.0 / d.y, 1.0 / d.z);
  std::uint32_t stack[64];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& n = nodes_[stack[--top]];
    if (!ray_box(n.lo, n.hi, from, inv_d, t_min, t_max)) continue;
    if (n.count > 0) {
      for (std::uint32_t i = n.first; i < n.first + n.count; ++i)
        if (tris_[i].id != skip_id && hits(tris_[i], from, d, t_min, t_max)) return true;
    } else {
      const auto self = static_cast<std::uint32_t>(&n - nodes_.data());
      stack[top++] = n.first;
      stack[top++] = self + 1;
    }
  }
  return false;
}

ShadowOracleImage raycast_shadows(const std::vector<float>& depth, int width, int height,
                                  const glm::dmat4& view, const glm::dmat4& projection,
                                  const std::vector<ShadowLight>& lights, const ShadowCasters& casters,
                                  const RayCastOptions& options, const std::vector<std::uint32_t>* ids) {
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  require(width > 0 && height > 0 && depth.size() == n, "depth image size differs from width x height");
  require(ids == nullptr || ids->size() == n, "id image size differs from width x height");
  const glm::dmat4 inv_vp = glm::inverse(projection * view);
  const glm::dvec3 eye = glm::dvec3(glm::inverse(view)[3]);

  ShadowOracleImage out;
  out.width = width;
  out.height = height;
  out.surface.assign(n, 0);
  out.lights.resize(lights.size());
  for (auto& m : out.lights) {
    m.in_shadow.assign(n, 0);
    m.edge.assign(n, 0);
  }
  const auto w = static_cast<std::size_t>(width);
  for (std::size_t y = 0; y < static_cast<std::size_t>(height); ++y)
    for (std::size_t x = 0; x < w; ++x) {
      const std::size_t i = y * w + x;
      const double z = depth[i];
      if (!(z < 1.0)) continue;  // cleared: background
      out.surface[i] = 1;
      const double xn = 2.0 * (static_cast<double>(x) + 0.5) / width - 1.0;
      const double yn = 1.0 - 2.0 * (static_cast<double>(y) + 0.5) / height;
      const glm::dvec3 p = unproject(inv_vp, xn, yn, 2.0 * z - 1.0);
      const glm::dvec3 p_next = unproject(inv_vp, xn, yn, 2.0 * std::min(1.0, z + kDepthStep) - 1.0);
      const double t_min = options.depth_slack_ulps * glm::distance(p, p_next) +
                           options.relative_offset * glm::distance(p, eye);
      const std::uint32_t skip = ids ? (*ids)[i] : 0;
      for (std::size_t l = 0; l < lights.size(); ++l)
        out.lights[l].in_shadow[i] = casters.occluded(p, lights[l], t_min, skip) ? 1 : 0;
    }
  for (auto& m : out.lights) {
    for (std::size_t y = 0; y < static_cast<std::size_t>(height); ++y)
      for (std::size_t x = 0; x < w; ++x) {
        const std::size_t i = y * w + x;
        if (!out.surface[i]) continue;
        m.shadowed += m.in_shadow[i];
        bool edge = false;
        for (int dy = -1; dy <= 1 && !edge; ++dy)
          for (int dx = -1; dx <= 1 && !edge; ++dx) {
            const auto nx = static_cast<std::ptrdiff_t>(x) + dx, ny = static_cast<std::ptrdiff_t>(y) + dy;
            if (nx < 0 || ny < 0 || nx >= width || ny >= height) continue;
            const std::size_t j = static_cast<std::size_t>(ny) * w + static_cast<std::size_t>(nx);
            edge = out.surface[j] && m.in_shadow[j] != m.in_shadow[i];
          }
        m.edge[i] = edge ? 1 : 0;
        m.edges += edge ? 1 : 0;
      }
  }
  return out;
}

MaskComparison compare_shadow_mask(const ShadowOracleImage& oracle, std::size_t light,
                                   const std::vector<std::uint8_t>& in_shadow_top_first,
                                   const std::vector<std::uint8_t>* also_exclude) {
  require(light < oracle.lights.size(), "no such light in the oracle image");
  require(in_shadow_top_first.size() == oracle.surface.size(), "mask size differs from the oracle image");
  require(also_exclude == nullptr || also_exclude->size() == oracle.surface.size(),
          "exclusion mask size differs from the oracle image");
  const LightShadowMask& m = oracle.lights[light];
  MaskComparison c;
  for (std::size_t i = 0; i < oracle.surface.size(); ++i) {
    if (!oracle.surface[i]) continue;
    if (m.edge[i] || (also_exclude && (*also_exclude)[i])) {
      ++c.excluded;
      continue;
    }
    ++c.compared;
    c.agree += (m.in_shadow[i] != 0) == (in_shadow_top_first[i] != 0);
  }
  return c;
}

}  // namespace wallsync::render
