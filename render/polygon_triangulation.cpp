#include "render/polygon_triangulation.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>

namespace wallsync::render {
namespace {

using Point = glm::dvec2;

// A fan sliver may turn back by this fraction of the polygon's area: a finely
// tessellated circle written with six decimals wobbles by that much, and the
// overlap it causes is far below a pixel.
constexpr double kSliverFraction = 1e-7;

double cross(Point a, Point b) { return a.x * b.y - a.y * b.x; }
// Twice the signed area of abc: positive when counter-clockwise.
double turn(Point a, Point b, Point c) { return cross(b - a, c - a); }

// The corners in the polygon's best-fit plane, oriented so that the polygon
// runs counter-clockwise; empty when it has no area to orient it by.
std::vector<Point> project(const std::vector<glm::dvec3>& corners) {
  // Relative to the first corner: a small face far from the origin keeps its precision.
  const glm::dvec3 origin = corners[0];
  glm::dvec3 normal(0.0);  // Newell's normal: twice the vector area
  for (std::size_t i = 1; i + 1 < corners.size(); ++i)
    normal += glm::cross(corners[i] - origin, corners[i + 1] - origin);
  const double length = glm::length(normal);
  if (!(length > 0.0)) return {};
  const glm::dvec3 w = normal / length;
  const glm::dvec3 helper = std::abs(w.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
  const glm::dvec3 u = glm::normalize(glm::cross(helper, w));
  const glm::dvec3 v = glm::cross(w, u);  // u x v = w: counter-clockwise seen from w
  std::vector<Point> out;
  out.reserve(corners.size());
  for (const glm::dvec3& c : corners) out.emplace_back(glm::dot(c - origin, u), glm::dot(c - origin, v));
  return out;
}

// True when the fan from corner 0 covers the polygon exactly: the other
// corners sweep around corner 0 in one direction, less than a full turn.
bool fan_covers(const std::vector<Point>& p) {
  double area2 = 0.0;
  for (std::size_t i = 1; i + 1 < p.size(); ++i) area2 += turn(p[0], p[i], p[i + 1]);
  const double tolerance = area2 * kSliverFraction;
  double swept = 0.0;
  for (std::size_t i = 1; i + 1 < p.size(); ++i) {
    const Point a = p[i] - p[0], b = p[i + 1] - p[0];
    const double c = cross(a, b), d = glm::dot(a, b);
    // A sliver may turn back only a little; opposite corners (d < 0) would sweep -pi.
    if (c < 0.0 && (c < -tolerance || d <= 0.0)) return false;
    swept += std::atan2(c == 0.0 ? 0.0 : c, d);  // never -0.0: atan2(-0.0, d < 0) is -pi
  }
  return swept < 2.0 * std::numbers::pi - 1e-9;
}

std::vector<std::uint32_t> fan(std::size_t n) {
  std::vector<std::uint32_t> out;
  out.reserve(3 * (n - 2));
  for (std::uint32_t i = 1; i + 1 < n; ++i) out.insert(out.end(), {0u, i, i + 1});
  return out;
}

bool strictly_convex(const std::vector<Point>& p) {
  for (std::size_t i = 0; i < p.size(); ++i)
    if (!(turn(p[(i + p.size() - 1) % p.size()], p[i], p[(i + 1) % p.size()]) > 0.0)) return false;
  return true;
}

// A non-planar quad folds along the diagonal it is split on; the shorter one
// keeps the fold (and the triangles' spread) small. Ties keep the fan 0-2.
std::vector<std::uint32_t> split_convex_quad(const std::vector<glm::dvec3>& c) {
  const glm::dvec3 d02 = c[2] - c[0], d13 = c[3] - c[1];
  if (glm::dot(d13, d13) < glm::dot(d02, d02)) return {1, 2, 3, 1, 3, 0};  // a fan from corner 1
  return fan(4);
}

// Ear clipping over a doubly linked ring of corners.
std::vector<std::uint32_t> clip_ears(const std::vector<Point>& p) {
  const auto n = static_cast<std::uint32_t>(p.size());
  std::vector<std::uint32_t> prev(n), next(n), out;
  out.reserve(3 * (p.size() - 2));
  for (std::uint32_t i = 0; i < n; ++i) {
    prev[i] = (i + n - 1) % n;
    next[i] = (i + 1) % n;
  }
  const auto corner_turn = [&](std::uint32_t i) { return turn(p[prev[i]], p[i], p[next[i]]); };
  // Only a reflex (or straight) corner can lie inside an ear, and clipping never
  // makes a convex corner reflex, so this first list stays a superset.
  std::vector<std::uint32_t> reflex;
  for (std::uint32_t i = 0; i < n; ++i)
    if (corner_turn(i) <= 0.0) reflex.push_back(i);
  std::vector<char> clipped(n, 0);
  const auto is_ear = [&](std::uint32_t b, bool touching_ok) {
    const std::uint32_t a = prev[b], c = next[b];
    if (turn(p[a], p[b], p[c]) <= 0.0) return false;
    for (const std::uint32_t r : reflex) {
      if (clipped[r] || r == a || r == b || r == c || corner_turn(r) > 0.0) continue;
      if (p[r] == p[a] || p[r] == p[b] || p[r] == p[c]) continue;  // a shared corner is not inside
      const double s = turn(p[a], p[b], p[r]), t = turn(p[b], p[c], p[r]), u = turn(p[c], p[a], p[r]);
      if (touching_ok ? (s > 0.0 && t > 0.0 && u > 0.0) : (s >= 0.0 && t >= 0.0 && u >= 0.0))
        return false;
    }
    return true;
  };
  // Relaxation when a whole round finds no ear: 0 = strict ears, 1 = ears that
  // a corner touches (degenerate input), 2 = any corner (self-intersecting input).
  int relax = 0;
  std::uint32_t cur = 0, left = n, misses = 0;
  while (left > 3) {
    if (relax == 2 || is_ear(cur, relax == 1)) {
      out.insert(out.end(), {prev[cur], cur, next[cur]});
      clipped[cur] = 1;
      next[prev[cur]] = next[cur];
      prev[next[cur]] = prev[cur];
      cur = next[cur];
      --left;
      misses = 0;
      relax = 0;
    } else {
      cur = next[cur];
      if (++misses >= left) {
        misses = 0;
        ++relax;
      }
    }
  }
  out.insert(out.end(), {prev[cur], cur, next[cur]});
  return out;
}

}  // namespace

std::vector<std::uint32_t> triangulate_polygon(const std::vector<glm::dvec3>& corners) {
  if (corners.size() < 3) {
    std::fprintf(stderr, "wallsync: bug: triangulate_polygon() with %zu corners\n", corners.size());
    std::abort();
  }
  const std::vector<Point> p = project(corners);
  if (corners.size() == 4 && !p.empty() && strictly_convex(p)) return split_convex_quad(corners);
  // No area: any split is as good (and as empty) as another.
  if (p.empty() || fan_covers(p)) return fan(corners.size());
  return clip_ears(p);
}

}  // namespace wallsync::render
