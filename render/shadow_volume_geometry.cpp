#include "render/shadow_volume_geometry.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include "render/convex_separation.h"

namespace wallsync::render {
namespace {

void require(bool cond, const char* what) {
  if (!cond) {
    std::fprintf(stderr, "wallsync: bug: shadow volume: %s\n", what);
    std::abort();
  }
}

glm::dvec3 transform_point(const glm::dmat4& m, const glm::dvec3& p) {
  const glm::dvec4 h = m * glm::dvec4(p, 1.0);
  return glm::dvec3(h) / h.w;
}

std::vector<glm::dvec3> world_positions(const MeshTopology& topology, const glm::dmat4& model) {
  std::vector<glm::dvec3> out;
  out.reserve(topology.positions.size());
  for (const auto& p : topology.positions) out.push_back(transform_point(model, p));
  return out;
}

std::vector<std::uint8_t> lit_faces(const MeshTopology& topology, const std::vector<glm::dvec3>& world,
                                    double orientation, const glm::dvec4& lh) {
  std::vector<std::uint8_t> lit(topology.triangles.size(), 0);
  for (std::size_t t = 0; t < topology.triangles.size(); ++t) {
    if (topology.zero_area[t]) continue;
    const auto& c = topology.triangles[t];
    const glm::dvec3 a = world[c[0]];
    const glm::dvec3 n = orientation * glm::cross(world[c[1]] - a, world[c[2]] - a);
    lit[t] = glm::dot(n, glm::dvec3(lh)) - lh.w * glm::dot(n, a) > 0.0 ? 1 : 0;
  }
  return lit;
}

// Whether p lies inside the closed mesh: its winding number (the sum of the
// faces' solid angles over 4 pi, Van Oosterom and Strackee) is about +-1.
bool encloses(const MeshTopology& topology, const std::vector<glm::dvec3>& world, const glm::dvec3& p) {
  double total = 0.0;
  for (std::size_t t = 0; t < topology.triangles.size(); ++t) {
    if (topology.collapsed[t]) continue;
    const auto& c = topology.triangles[t];
    const glm::dvec3 a = world[c[0]] - p, b = world[c[1]] - p, d = world[c[2]] - p;
    const double la = glm::length(a), lb = glm::length(b), ld = glm::length(d);
    const double num = glm::dot(a, glm::cross(b, d));
    const double den = la * lb * ld + glm::dot(a, b) * ld + glm::dot(a, d) * lb + glm::dot(b, d) * la;
    total += 2.0 * std::atan2(num, den);
  }
  return std::abs(total) > 2.0 * 3.14159265358979323846;  // |winding| > 1/2
}

// Unprojects NDC through inverse(projection * view).
glm::dvec3 unproject(const glm::dmat4& inverse_vp, const glm::dvec3& ndc) {
  const glm::dvec4 h = inverse_vp * glm::dvec4(ndc, 1.0);
  return glm::dvec3(h) / h.w;
}

}  // namespace

glm::dvec4 ShadowLight::homogeneous() const {
  return kind == Kind::kPoint ? glm::dvec4(position, 1.0) : glm::dvec4(-direction, 0.0);
}

std::vector<std::uint8_t> faces_lit(const MeshTopology& topology, const glm::dmat4& model,
                                    const ShadowLight& light) {
  const double orientation = glm::determinant(glm::dmat3(model)) < 0.0 ? -1.0 : 1.0;
  return lit_faces(topology, world_positions(topology, model), orientation, light.homogeneous());
}

ShadowVolume build_shadow_volume(const MeshTopology& topology, const glm::dmat4& model,
                                 const ShadowLight& light, VolumeSpace space) {
  require(check_closed_manifold(topology).closed, "caster is not a closed 2-manifold");
  const glm::dvec4 lh = light.homogeneous();
  require(lh.w != 0.0 || glm::length(glm::dvec3(lh)) > 0.0, "directional light without direction");
  const bool mirrored = glm::determinant(glm::dmat3(model)) < 0.0;
  const std::vector<glm::dvec3> world = world_positions(topology, model);
  const auto n = static_cast<std::uint32_t>(world.size());

  ShadowVolume v;
  v.lit = lit_faces(topology, world, mirrored ? -1.0 : 1.0, lh);
  v.space = space;
  v.vertices.reserve(2 * n);
  const std::vector<glm::dvec3>& base = space == VolumeSpace::kWorld ? world : topology.positions;
  // The light as seen from the vertices' space; extrusion is linear in it.
  const glm::dvec4 lv = space == VolumeSpace::kWorld ? lh : glm::inverse(model) * lh;
  for (const auto& p : base) v.vertices.emplace_back(p, 1.0);
  for (const auto& p : base) v.vertices.emplace_back(p * lv.w - glm::dvec3(lv), 0.0);

  // Emits a triangle counter-clockwise from outside; a mirroring model matrix
  // turned the mesh's windings clockwise in world space, so swap two corners.
  auto emit = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    v.indices.insert(v.indices.end(), {a, mirrored ? c : b, mirrored ? b : c});
  };
  // A point light inside the solid shadows everything the rays leave it by: the
  // near cap is then the unlit faces turned inwards (the same sides and dark
  // cap close it). Outside, the lit faces themselves, facing the light.
  v.light_inside = light.kind == ShadowLight::Kind::kPoint && encloses(topology, world, light.position);
  for (std::size_t t = 0; t < topology.triangles.size(); ++t) {
    if (topology.collapsed[t] || (v.lit[t] != 0) == v.light_inside) continue;
    const auto& c = topology.triangles[t];
    if (v.light_inside) emit(c[0], c[2], c[1]);
    else emit(c[0], c[1], c[2]);
    ++v.light_cap_triangles;
  }
  for (std::size_t t = 0; t < topology.triangles.size(); ++t) {
    if (topology.collapsed[t] || v.lit[t]) continue;
    const auto& c = topology.triangles[t];
    emit(c[0] + n, c[1] + n, c[2] + n);  // dark cap: unlit faces at infinity, facing away
    ++v.dark_cap_triangles;
  }
  for (const TopologyEdge& e : topology.edges) {
    const bool lit0 = v.lit[e.face[0]] != 0, lit1 = v.lit[e.face[1]] != 0;
    if (lit0 == lit1) continue;
    // (a, b) as the lit face runs it; the side quad runs b -> a so it pairs with
    // the light cap, and a -> a_inf, b_inf -> b along the extrusion.
    const bool forward = lit0 ? e.forward[0] : e.forward[1];
    const std::uint32_t a = forward ? e.v0 : e.v1, b = forward ? e.v1 : e.v0;
    v.silhouette.push_back({a, b});
    emit(b, a, a + n);
    emit(b, a + n, b + n);
    v.side_triangles += 2;
  }
  return v;
}

std::vector<glm::vec4> to_float_vertices(const ShadowVolume& volume) {
  std::vector<glm::vec4> out;
  out.reserve(volume.vertices.size());
  for (const auto& p : volume.vertices) out.emplace_back(p);
  return out;
}

std::array<glm::dvec3, 8> CasterBounds::corners() const {
  std::array<glm::dvec3, 8> c;
  for (int i = 0; i < 8; ++i)
    c[static_cast<std::size_t>(i)] = {(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z};
  return c;
}

CasterBounds world_bounds(const Mesh& mesh, const glm::dmat4& model) {
  CasterBounds box;
  bool first = true;
  for (const auto& p : mesh.positions) {
    const glm::dvec3 w = transform_point(model, glm::dvec3(p));
    box.lo = first ? w : glm::min(box.lo, w);
    box.hi = first ? w : glm::max(box.hi, w);
    first = false;
  }
  return box;
}

std::array<glm::dvec3, 4> near_plane_corners(const glm::dmat4& view, const glm::dmat4& projection) {
  const glm::dmat4 inv = glm::inverse(projection * view);
  return {unproject(inv, {-1, -1, -1}), unproject(inv, {1, -1, -1}), unproject(inv, {1, 1, -1}),
          unproject(inv, {-1, 1, -1})};
}

bool z_pass_safe(const std::array<glm::dvec3, 4>& near_corners, const ShadowLight& light,
                 const std::vector<CasterBounds>& caster_bounds) {
  // Every eye ray starts on the near rectangle; its start lies in a shadow volume
  // only if the segment from it to the light meets a caster, so the hull of the
  // light and the rectangle (or the prism swept to a directional light) must
  // miss every caster's bounds.
  ConvexSet reach;
  reach.points.assign(near_corners.begin(), near_corners.end());
  if (light.kind == ShadowLight::Kind::kPoint) reach.points.push_back(light.position);
  else reach.directions.push_back(-light.direction);
  for (const CasterBounds& box : caster_bounds) {
    const auto corners = box.corners();
    const ConvexSet caster{{corners.begin(), corners.end()}, {}};
    if (!convex_sets_disjoint(reach, caster)) return false;
  }
  return true;
}

bool shadows_may_touch_frustum(const glm::dmat4& view, const glm::dmat4& projection,
                               const ShadowLight& light, const std::vector<CasterBounds>& caster_bounds) {
  const glm::dmat4 inv = glm::inverse(projection * view);
  const glm::dvec3 eye = glm::dvec3(glm::inverse(view)[3]);
  ConvexSet frustum;
  for (double x : {-1.0, 1.0})
    for (double y : {-1.0, 1.0}) {
      const glm::dvec3 near = unproject(inv, {x, y, -1.0});
      frustum.points.push_back(near);
      const glm::dvec4 far = inv * glm::dvec4(x, y, 1.0, 1.0);
      // An infinite far plane maps NDC z = 1 to w = 0 (or nearly, with the
      // clipping epsilon): the corner ray itself is the recession direction.
      if (std::abs(far.w) <= 1e-9 * glm::length(glm::dvec3(far)))
        frustum.directions.push_back(near - eye);
      else
        frustum.points.push_back(glm::dvec3(far) / far.w);
    }
  for (const CasterBounds& box : caster_bounds) {
    const auto corners = box.corners();
    ConvexSet region{{corners.begin(), corners.end()}, {}};
    // The region behind the box from the light lies in hull(corners) + cone(c - L)
    // for a point light, hull(corners) + cone(d) for a directional one.
    if (light.kind == ShadowLight::Kind::kPoint)
      for (const auto& c : corners) region.directions.push_back(c - light.position);
    else
      region.directions.push_back(light.direction);
    if (!convex_sets_disjoint(frustum, region)) return true;
  }
  return false;
}

ScissorRect shadow_scissor(const glm::dmat4& view, const glm::dmat4& projection, int width, int height,
                           const ShadowLight& light, const std::vector<CasterBounds>& caster_bounds) {
  const ScissorRect full{0, 0, width, height};
  const glm::dmat4 vp = projection * view;
  double lo_x = 1.0, hi_x = -1.0, lo_y = 1.0, hi_y = -1.0;  // NDC; empty while lo > hi
  auto include = [&](const glm::dvec4& clip) {
    const double x = clip.x / clip.w, y = clip.y / clip.w;
    if (lo_x > hi_x) lo_x = hi_x = x, lo_y = hi_y = y;
    lo_x = std::min(lo_x, x), hi_x = std::max(hi_x, x);
    lo_y = std::min(lo_y, y), hi_y = std::max(hi_y, y);
  };
  bool any = false;
  for (const CasterBounds& box : caster_bounds) {
    // Skip casters whose shadow cannot reach the frustum at all.
    if (!shadows_may_touch_frustum(view, projection, light, {box})) continue;
    any = true;
    for (const glm::dvec3& c : box.corners()) {
      const glm::dvec4 clip = vp * glm::dvec4(c, 1.0);
      if (!(clip.w > 0)) return full;  // behind the eye: the image is unbounded
      include(clip);
      const glm::dvec3 sweep = light.kind == ShadowLight::Kind::kPoint ? c - light.position : light.direction;
      const glm::dvec4 vanish = vp * glm::dvec4(sweep, 0.0);
      // A sweep that does not recede in front of the eye leaves the image.
      if (!(vanish.w > 1e-12 * glm::length(glm::dvec3(vanish)))) return full;
      include(vanish);
    }
  }
  if (!any) return {};
  // Clamped to just outside the tile first, so the conversion to int cannot overflow.
  auto to_px = [](double ndc, int size) { return (std::clamp(ndc, -2.0, 2.0) + 1.0) * 0.5 * size; };
  const int x0 = std::max(0, static_cast<int>(std::floor(to_px(lo_x, width))) - 1);
  const int x1 = std::min(width, static_cast<int>(std::ceil(to_px(hi_x, width))) + 1);
  const int y0 = std::max(0, static_cast<int>(std::floor(to_px(lo_y, height))) - 1);
  const int y1 = std::min(height, static_cast<int>(std::ceil(to_px(hi_y, height))) + 1);
  if (x1 <= x0 || y1 <= y0) return {};
  return {x0, y0, x1 - x0, y1 - y0};
}

}  // namespace wallsync::render
