#include "render/convex_separation.h"

#include <gtest/gtest.h>

namespace wallsync::render {
namespace {

ConvexSet box(glm::dvec3 lo, glm::dvec3 hi) {
  ConvexSet s;
  for (int i = 0; i < 8; ++i) s.points.push_back({(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z});
  return s;
}

TEST(ConvexSeparationTest, SeparatedBoxesAreDisjointAndOverlappingOnesAreNot) {
  EXPECT_TRUE(convex_sets_disjoint(box({0, 0, 0}, {1, 1, 1}), box({2, 0, 0}, {3, 1, 1})));
  EXPECT_FALSE(convex_sets_disjoint(box({0, 0, 0}, {1, 1, 1}), box({0.5, 0.5, 0.5}, {3, 1, 1})));
  EXPECT_FALSE(convex_sets_disjoint(box({0, 0, 0}, {1, 1, 1}), box({1, 0, 0}, {2, 1, 1})));  // touching
}

TEST(ConvexSeparationTest, OnlyACrossProductAxisSeparatesSkewEdges) {
  // Two tetrahedra whose closest features are two skew edges; no face normal of
  // either separates... the edge-edge cross product must be among the axes.
  ConvexSet a{{{-1, 0, 0}, {1, 0, 0}, {0, -1, -1}, {0, 1, -1}}, {}};
  ConvexSet b{{{0, -1, 0.1}, {0, 1, 0.1}, {-1, 0, 1.1}, {1, 0, 1.1}}, {}};
  EXPECT_TRUE(convex_sets_disjoint(a, b));
  b.points = {{0, -1, -0.1}, {0, 1, -0.1}, {-1, 0, 0.9}, {1, 0, 0.9}};
  EXPECT_FALSE(convex_sets_disjoint(a, b));
}

TEST(ConvexSeparationTest, RecessionDirectionsMakeASetReachFarAway) {
  ConvexSet ray{{{0, 0, 0}}, {{1, 0, 0}}};
  EXPECT_FALSE(convex_sets_disjoint(ray, box({100, -1, -1}, {101, 1, 1})));
  EXPECT_TRUE(convex_sets_disjoint(ray, box({-101, -1, -1}, {-100, 1, 1})));
  ConvexSet prism{{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}, {{0, 0, 1}}};
  EXPECT_FALSE(convex_sets_disjoint(prism, box({0.4, 0.4, 50}, {0.6, 0.6, 51})));
  EXPECT_TRUE(convex_sets_disjoint(prism, box({1.5, 0.4, 50}, {2.0, 0.6, 51})));
}

}  // namespace
}  // namespace wallsync::render
