#include "render/convex_separation.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>

namespace wallsync::render {
namespace {

// A direction whose dot with the axis is below this (relative) counts as
// perpendicular: axes built as cross(d, e) are perpendicular to d up to rounding.
constexpr double kPerpendicular = 1e-12;
// A gap must exceed this fraction of the projected extents to separate.
constexpr double kGap = 1e-9;

struct Interval {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
};

Interval project(const ConvexSet& s, const glm::dvec3& axis) {
  Interval r;
  for (const auto& p : s.points) {
    const double v = glm::dot(p, axis);
    r.lo = std::min(r.lo, v);
    r.hi = std::max(r.hi, v);
  }
  const double axis_len = glm::length(axis);
  for (const auto& d : s.directions) {
    const double v = glm::dot(d, axis);
    if (std::abs(v) <= kPerpendicular * glm::length(d) * axis_len) continue;
    if (v > 0) r.hi = std::numeric_limits<double>::infinity();
    else r.lo = -std::numeric_limits<double>::infinity();
  }
  return r;
}

void add_edges(const ConvexSet& s, std::vector<glm::dvec3>& edges) {
  for (std::size_t i = 0; i < s.points.size(); ++i)
    for (std::size_t j = i + 1; j < s.points.size(); ++j) edges.push_back(s.points[j] - s.points[i]);
  for (const auto& d : s.directions) edges.push_back(d);
}

// Scale-free magnitude of the finite part of an interval pair, for the gap tolerance.
double magnitude(const Interval& a, const Interval& b) {
  double m = 0.0;
  for (double v : {a.lo, a.hi, b.lo, b.hi})
    if (std::isfinite(v)) m = std::max(m, std::abs(v));
  return m;
}

bool separates(const ConvexSet& a, const ConvexSet& b, const glm::dvec3& axis) {
  const Interval ia = project(a, axis), ib = project(b, axis);
  const double tol = kGap * magnitude(ia, ib);
  return ia.hi + tol < ib.lo || ib.hi + tol < ia.lo;
}

}  // namespace

bool convex_sets_disjoint(const ConvexSet& a, const ConvexSet& b) {
  if (a.points.empty() || b.points.empty()) return true;
  std::vector<glm::dvec3> edges;
  add_edges(a, edges);
  add_edges(b, edges);
  // Degenerate sets (a point, a segment): also try the edge directions and the
  // vector between the sets themselves.
  edges.push_back(b.points[0] - a.points[0]);
  if (separates(a, b, b.points[0] - a.points[0])) return true;
  for (std::size_t i = 0; i < edges.size(); ++i) {
    for (std::size_t j = i + 1; j < edges.size(); ++j) {
      const glm::dvec3 axis = glm::cross(edges[i], edges[j]);
      const double scale = glm::length(edges[i]) * glm::length(edges[j]);
      if (!(glm::length(axis) > 1e-12 * scale)) continue;  // parallel edges
      if (separates(a, b, axis)) return true;
    }
  }
  return false;
}

}  // namespace wallsync::render
