#include "render/cpu_raster.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include <glm/geometric.hpp>
#include <glm/vec4.hpp>

namespace wallsync::render {
namespace {

void require(bool cond, const char* what) {
  if (!cond) {
    std::fprintf(stderr, "wallsync: bug: cpu raster: %s\n", what);
    std::abort();
  }
}

// Rasterizers snap vertices to a sub-pixel grid (llvmpipe: 8 bits). Snapping
// here too keeps vertices that should be on a pixel centre exactly there.
constexpr double kSubpixelSteps = 256.0;
double snap(double px) { return std::round(px * kSubpixelSteps) / kSubpixelSteps; }

struct ClipPolygon {
  int count = 0;
  std::array<glm::dvec4, kMaxPolygonVertices + 1> v{};
};

// Sutherland-Hodgman against one plane: keeps dist(v) = dot(plane, v) >= 0.
ClipPolygon clip(const ClipPolygon& in, const glm::dvec4& plane) {
  ClipPolygon out;
  for (int i = 0; i < in.count; ++i) {
    const glm::dvec4& a = in.v[static_cast<std::size_t>(i)];
    const glm::dvec4& b = in.v[static_cast<std::size_t>((i + 1) % in.count)];
    const double da = glm::dot(plane, a), db = glm::dot(plane, b);
    if (da >= 0) out.v[static_cast<std::size_t>(out.count++)] = a;
    if ((da >= 0) != (db >= 0)) out.v[static_cast<std::size_t>(out.count++)] = a + (b - a) * (da / (da - db));
  }
  return out;
}

double signed_area2(const ScreenPolygon& p) {
  double a = 0;
  for (int i = 0; i < p.count; ++i) {
    const glm::dvec2& u = p.v[static_cast<std::size_t>(i)];
    const glm::dvec2& w = p.v[static_cast<std::size_t>((i + 1) % p.count)];
    a += u.x * w.y - u.y * w.x;
  }
  return a;
}

// Depth plane through the three vertices spanning the largest triangle.
bool fit_depth_plane(ScreenPolygon& p, const std::array<double, kMaxPolygonVertices>& z) {
  double best = 0;
  int bi = 1, bj = 2;
  for (int i = 1; i < p.count; ++i)
    for (int j = i + 1; j < p.count; ++j) {
      const glm::dvec2 e1 = p.v[static_cast<std::size_t>(i)] - p.v[0];
      const glm::dvec2 e2 = p.v[static_cast<std::size_t>(j)] - p.v[0];
      const double a = std::abs(e1.x * e2.y - e1.y * e2.x);
      if (a > best) best = a, bi = i, bj = j;
    }
  if (!(best > 0)) return false;
  const glm::dvec2 e1 = p.v[static_cast<std::size_t>(bi)] - p.v[0];
  const glm::dvec2 e2 = p.v[static_cast<std::size_t>(bj)] - p.v[0];
  const double dz1 = z[static_cast<std::size_t>(bi)] - z[0], dz2 = z[static_cast<std::size_t>(bj)] - z[0];
  const double det = e1.x * e2.y - e1.y * e2.x;
  p.depth_a = (dz1 * e2.y - dz2 * e1.y) / det;
  p.depth_b = (e1.x * dz2 - e2.x * dz1) / det;
  p.depth_c = z[0] - p.depth_a * p.v[0].x - p.depth_b * p.v[0].y;
  return true;
}

}  // namespace

double ScreenPolygon::edge_distance(int i, double x, double y) const {
  glm::dvec2 a = v[static_cast<std::size_t>(i)];
  glm::dvec2 b = v[static_cast<std::size_t>((i + 1) % count)];
  // Evaluated from the lexicographically smaller end point, so the two polygons
  // sharing an edge get exactly opposite values and a centre is never owned twice.
  // Written from the vertices (not a precomputed a x + b y + c) so that a centre
  // exactly on an edge through representable points gives exactly 0.
  const bool swapped = b.x < a.x || (b.x == a.x && b.y < a.y);
  if (swapped) std::swap(a, b);
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double e = (dx * (y - a.y) - dy * (x - a.x)) / std::sqrt(dx * dx + dy * dy);
  return swapped ? -e : e;
}

bool ScreenPolygon::covers(double x, double y) const {
  for (int i = 0; i < count; ++i) {
    const double e = edge_distance(i, x, y);
    if (e < 0 || (e == 0 && !top_left[static_cast<std::size_t>(i)])) return false;
  }
  return true;
}

bool ScreenPolygon::near_boundary(double x, double y, double eps) const {
  // The bounds cut off the long mitre the edge lines form beyond a sharp vertex.
  if (x < x_min - eps || x > x_max + eps || y < y_min - eps || y > y_max + eps) return false;
  double closest = std::numeric_limits<double>::infinity();
  for (int i = 0; i < count; ++i) {
    const double e = edge_distance(i, x, y);
    if (e <= -eps) return false;
    closest = std::min(closest, std::abs(e));
  }
  return closest < eps;
}

std::vector<ScreenPolygon> project_scene(const std::vector<Mesh>& meshes,
                                         const std::vector<MeshInstance>& instances,
                                         const glm::dmat4& view_projection, int width, int height,
                                         const RasterOptions& options) {
  require(width > 0 && height > 0, "image size must be positive");
  std::vector<ScreenPolygon> out;
  const double w_px = width, h_px = height;
  for (const MeshInstance& inst : instances) {
    require(inst.mesh < meshes.size(), "instance names a missing mesh");
    const Mesh& mesh = meshes[inst.mesh];
    require(mesh.indices.size() % 3 == 0, "index count not a multiple of 3");
    const glm::dmat4 mvp = view_projection * glm::dmat4(inst.model);
    for (std::size_t t = 0; t < mesh.indices.size() / 3; ++t) {
      ClipPolygon poly;
      poly.count = 3;
      for (std::size_t k = 0; k < 3; ++k) {
        const std::uint32_t idx = mesh.indices[3 * t + k];
        require(idx < mesh.positions.size(), "index out of range");
        poly.v[k] = mvp * glm::dvec4(glm::dvec3(mesh.positions[idx]), 1.0);
      }
      poly = clip(poly, {0, 0, 1, 1});   // near: z + w >= 0
      poly = clip(poly, {0, 0, -1, 1});  // far: w - z >= 0
      if (poly.count < 3) continue;
      ScreenPolygon sp;
      sp.id = inst.first_primitive_id + static_cast<std::uint32_t>(t);
      sp.count = poly.count;
      std::array<double, kMaxPolygonVertices> z{};
      bool finite = true;
      for (int k = 0; k < poly.count; ++k) {
        const glm::dvec4& c = poly.v[static_cast<std::size_t>(k)];
        if (!(c.w > 0)) finite = false;
        const double inv_w = 1.0 / c.w;
        sp.v[static_cast<std::size_t>(k)] = {snap((c.x * inv_w + 1.0) * 0.5 * w_px),
                                             snap((1.0 - c.y * inv_w) * 0.5 * h_px)};
        z[static_cast<std::size_t>(k)] = (c.z * inv_w + 1.0) * 0.5;
      }
      if (!finite) continue;
      const double area = signed_area2(sp);
      if (!(std::abs(area) > 0)) continue;
      // y points down here, so GL's counter-clockwise front faces have negative area.
      sp.back_facing = area > 0;
      if (options.cull_back_faces && sp.back_facing) continue;
      if (area < 0) {
        std::reverse(sp.v.begin(), sp.v.begin() + sp.count);
        std::reverse(z.begin(), z.begin() + sp.count);
      }
      if (!fit_depth_plane(sp, z)) continue;
      sp.x_min = sp.y_min = std::numeric_limits<double>::infinity();
      sp.x_max = sp.y_max = -std::numeric_limits<double>::infinity();
      for (int k = 0; k < sp.count; ++k) {
        const glm::dvec2& a = sp.v[static_cast<std::size_t>(k)];
        const glm::dvec2& b = sp.v[static_cast<std::size_t>((k + 1) % sp.count)];
        const double dx = b.x - a.x, dy = b.y - a.y;
        sp.top_left[static_cast<std::size_t>(k)] = dy < 0 || (dy == 0 && dx > 0);
        sp.x_min = std::min(sp.x_min, a.x);
        sp.x_max = std::max(sp.x_max, a.x);
        sp.y_min = std::min(sp.y_min, a.y);
        sp.y_max = std::max(sp.y_max, a.y);
      }
      out.push_back(sp);
    }
  }
  return out;
}

PixelSample sample_pixel(const std::vector<ScreenPolygon>& polygons,
                         const std::vector<std::uint32_t>& candidates, double x, double y,
                         const RasterOptions& options) {
  constexpr double kFar = std::numeric_limits<double>::infinity();
  double nearest = kFar, second = kFar;
  PixelSample s;
  for (std::uint32_t c : candidates) {
    const ScreenPolygon& p = polygons[c];
    if (!p.covers(x, y)) continue;
    const double z = p.depth_at(x, y);
    if (z < nearest) {
      second = nearest;
      nearest = z;
      s.id = p.id;
      s.depth = z;
    } else if (z < second) {
      second = z;
    }
  }
  if (second - nearest < options.depth_epsilon) s.ambiguous |= kAmbiguousDepth;
  for (std::uint32_t c : candidates) {
    const ScreenPolygon& p = polygons[c];
    if (p.near_boundary(x, y, options.edge_epsilon_px) &&
        (nearest == kFar || p.depth_at(x, y) <= nearest + options.depth_epsilon)) {
      s.ambiguous |= kAmbiguousEdge;
      break;
    }
  }
  return s;
}

IdImage reference_id_image(const std::vector<ScreenPolygon>& polygons, int width, int height,
                           const RasterOptions& options) {
  IdImage img;
  img.width = width;
  img.height = height;
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  img.ids.assign(n, 0);
  img.ambiguous.assign(n, 0);
  img.depth.assign(n, 1.0f);
  std::vector<std::uint32_t> all(polygons.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<std::uint32_t>(i);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const PixelSample s = sample_pixel(polygons, all, x + 0.5, y + 0.5, options);
      const std::size_t i = static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x);
      img.ids[i] = s.id;
      img.ambiguous[i] = s.ambiguous;
      img.depth[i] = static_cast<float>(s.depth);
      img.ambiguous_count += s.ambiguous != 0 ? 1 : 0;
    }
  return img;
}

}  // namespace wallsync::render
