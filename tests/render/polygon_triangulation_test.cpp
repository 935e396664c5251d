#include "render/polygon_triangulation.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <gtest/gtest.h>

namespace wallsync::render {
namespace {

using Polygon = std::vector<glm::dvec3>;

Polygon in_plane_z(const std::vector<glm::dvec2>& xy, double z = -1.0) {
  Polygon p;
  for (const glm::dvec2& c : xy) p.emplace_back(c.x, c.y, z);
  return p;
}

// The L and U of the black-box review, counter-clockwise seen from +z.
Polygon l_shape() {
  return in_plane_z({{-0.6, 1.2}, {0.6, 1.2}, {0.6, 1.35}, {-0.3, 1.35}, {-0.3, 1.75}, {-0.6, 1.75}});
}
Polygon u_shape() {
  return in_plane_z({{-0.6, 1.2}, {0.6, 1.2}, {0.6, 1.75}, {0.3, 1.75}, {0.3, 1.4}, {-0.3, 1.4},
                     {-0.3, 1.75}, {-0.6, 1.75}});
}

Polygon reversed(Polygon p) {
  std::reverse(p.begin(), p.end());
  return p;
}

// Twice the vector area of the polygon (its orientation and size).
glm::dvec3 area_vector(const Polygon& p) {
  glm::dvec3 n(0.0);
  for (std::size_t i = 1; i + 1 < p.size(); ++i) n += glm::cross(p[i] - p[0], p[i + 1] - p[0]);
  return n;
}

struct Split {
  std::size_t triangles = 0;
  double area = 0.0;        // sum of the triangles' areas
  int against_winding = 0;  // triangles facing the other way than the polygon
};

Split split(const Polygon& p) {
  const std::vector<std::uint32_t> t = triangulate_polygon(p);
  const glm::dvec3 facing = glm::normalize(area_vector(p));
  Split s;
  s.triangles = t.size() / 3;
  for (std::size_t i = 0; i + 2 < t.size(); i += 3) {
    const glm::dvec3 n = glm::cross(p[t[i + 1]] - p[t[i]], p[t[i + 2]] - p[t[i]]);
    s.area += 0.5 * glm::length(n);
    if (glm::dot(n, facing) < 0.0) ++s.against_winding;
  }
  return s;
}

bool inside_polygon(const Polygon& p, glm::dvec2 q) {
  bool in = false;
  for (std::size_t i = 0, j = p.size() - 1; i < p.size(); j = i++) {
    if ((p[i].y > q.y) != (p[j].y > q.y) &&
        q.x < (p[j].x - p[i].x) * (q.y - p[i].y) / (p[j].y - p[i].y) + p[i].x)
      in = !in;
  }
  return in;
}

// How many of the triangles cover q (boundaries excluded).
int cover_count(const Polygon& p, const std::vector<std::uint32_t>& t, glm::dvec2 q) {
  int n = 0;
  for (std::size_t i = 0; i + 2 < t.size(); i += 3) {
    const glm::dvec2 a(p[t[i]]), b(p[t[i + 1]]), c(p[t[i + 2]]);
    const auto side = [&](glm::dvec2 u, glm::dvec2 v) {
      return (v.x - u.x) * (q.y - u.y) - (v.y - u.y) * (q.x - u.x);
    };
    const double s = side(a, b), r = side(b, c), w = side(c, a);
    n += (s > 0 && r > 0 && w > 0) || (s < 0 && r < 0 && w < 0);
  }
  return n;
}

TEST(PolygonTriangulationTest, ConcaveLAndUShapesKeepTheirAreaInEitherWinding) {
  for (const Polygon& p : {l_shape(), reversed(l_shape())}) {
    const Split s = split(p);
    EXPECT_EQ(s.triangles, 4u);
    EXPECT_NEAR(s.area, 0.30, 1e-12);  // 1.2 x 0.15 + 0.3 x 0.4
    EXPECT_EQ(s.against_winding, 0);
  }
  for (const Polygon& p : {u_shape(), reversed(u_shape())}) {
    const Split s = split(p);
    EXPECT_EQ(s.triangles, 6u);
    EXPECT_NEAR(s.area, 0.45, 1e-12);  // 1.2 x 0.55 - 0.6 x 0.35
    EXPECT_EQ(s.against_winding, 0);
  }
}

TEST(PolygonTriangulationTest, EveryPointOfTheUIsCoveredOnceAndNothingOutside) {
  const Polygon p = u_shape();
  const std::vector<std::uint32_t> t = triangulate_polygon(p);
  int wrong = 0;
  for (double x = -0.7; x <= 0.7; x += 0.0123)
    for (double y = 1.1; y <= 1.85; y += 0.0117) {
      const int expected = inside_polygon(p, {x, y}) ? 1 : 0;
      wrong += cover_count(p, t, {x, y}) != expected;
    }
  EXPECT_EQ(wrong, 0);
}

TEST(PolygonTriangulationTest, ATiltedConcaveFaceIsSplitInItsOwnPlane) {
  // The L turned about x so that it stands nearly edge-on to the z axis.
  const double c = std::cos(1.4), s = std::sin(1.4);
  Polygon p;
  for (const glm::dvec3& v : l_shape()) p.emplace_back(v.x + 100.0, c * v.y - s * v.z, s * v.y + c * v.z);
  const Split split_l = split(p);
  EXPECT_NEAR(split_l.area, 0.30, 1e-9);
  EXPECT_EQ(split_l.against_winding, 0);
}

TEST(PolygonTriangulationTest, AConcaveQuadIsSplitAtItsReflexCorner) {
  // The shorter diagonal (1-3) lies outside this dart; the split must use 0-2.
  const Polygon dart = in_plane_z({{0, 0}, {3, -0.2}, {2.5, 0}, {3, 0.2}}, 0.0);
  const Split s = split(dart);
  EXPECT_EQ(s.triangles, 2u);
  EXPECT_NEAR(s.area, 0.5, 1e-12);
  EXPECT_EQ(s.against_winding, 0);
}

TEST(PolygonTriangulationTest, TrianglesAndConvexPolygonsAreFans) {
  EXPECT_EQ(triangulate_polygon(in_plane_z({{0, 0}, {1, 0}, {0, 1}})), (std::vector<std::uint32_t>{0, 1, 2}));
  EXPECT_EQ(triangulate_polygon(in_plane_z({{0, 0}, {1, 0}, {1, 1}, {0, 1}})),
            (std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3}));
}

TEST(PolygonTriangulationTest, AConvexQuadIsSplitAlongItsShorterDiagonal) {
  // Flat, with 1-3 the shorter diagonal; then a unit square with corner 2
  // lifted, where 1-3 is again shorter and the fold between the triangles smaller.
  const Polygon flat = in_plane_z({{0, 0}, {3, 0}, {3.5, 1}, {0.5, 1}}, 0.0);
  const Polygon bent = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0.5}, {0, 1, 0}};
  // Reversed, then started one corner on so that 1-3 is still the short one.
  const auto turned = [](Polygon p) {
    p = reversed(p);
    std::rotate(p.begin(), p.begin() + 1, p.end());
    return p;
  };
  for (const Polygon& p : {flat, bent, turned(flat), turned(bent)}) {
    const std::vector<std::uint32_t> t = triangulate_polygon(p);
    ASSERT_EQ(t.size(), 6u);
    // Both triangles hold corners 1 and 3, so the cut runs 1-3.
    for (std::size_t i = 0; i < 6; i += 3) {
      const auto holds = [&](std::uint32_t k) {
        return std::count(t.begin() + long(i), t.begin() + long(i) + 3, k) == 1;
      };
      EXPECT_TRUE(holds(1) && holds(3)) << t[i] << t[i + 1] << t[i + 2];
    }
    EXPECT_EQ(split(p).against_winding, 0);
  }
  // Where 0-2 is the shorter diagonal the fan stays.
  EXPECT_EQ(triangulate_polygon(in_plane_z({{0, 0}, {1, -1}, {2, 0}, {1, 3}})),
            (std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3}));
}

// A circle of 100000 corners written with six decimals (std::to_string)
// wobbles by rounding: it must still take the linear fan, not ear clipping.
TEST(PolygonTriangulationTest, AHugeRoundedCircleKeepsItsArea) {
  constexpr int kCorners = 100000;
  Polygon p;
  for (int i = 0; i < kCorners; ++i) {
    const double a = 2.0 * std::numbers::pi * i / kCorners;
    p.emplace_back(std::stod(std::to_string(std::cos(a))), std::stod(std::to_string(std::sin(a))), 0.0);
  }
  const Split s = split(p);
  EXPECT_EQ(s.triangles, std::size_t(kCorners - 2));
  EXPECT_NEAR(s.area, std::numbers::pi, 1e-6);
}

TEST(PolygonTriangulationTest, DegenerateAndSelfIntersectingPolygonsStillGiveNMinus2Triangles) {
  // All corners on one line: no plane to project onto.
  EXPECT_EQ(triangulate_polygon(in_plane_z({{0, 0}, {1, 0}, {2, 0}, {3, 0}, {4, 0}})).size(), 9u);
  // A bow tie crosses itself: no triangulation is right, but it must end.
  EXPECT_EQ(triangulate_polygon(in_plane_z({{0, 0}, {2, 2}, {2, 0}, {0, 2}, {-1, 1}})).size(), 9u);
  // A repeated corner (a polygon that touches itself).
  EXPECT_EQ(triangulate_polygon(in_plane_z({{0, 0}, {2, 0}, {2, 2}, {1, 1}, {0, 2}, {1, 1}})).size(), 12u);
}

}  // namespace
}  // namespace wallsync::render
