// The fence cut-out and the ray-cast oracle's treatment of alpha-tested casters.
#include "render/fence.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>
#include <glm/ext/matrix_transform.hpp>

#include "render/primitives.h"
#include "render/raycast_shadows.h"

namespace wallsync::render {
namespace {

// Distance of one model coordinate from the nearest hole boundary, in cells.
double boundary_distance(double v) {
  const double f = v * kFenceCellsPerUnit - std::floor(v * kFenceCellsPerUnit);
  return std::min({f, std::abs(f - kFenceHoleDuty), 1.0 - f});
}

TEST(FenceTest, HolesCoverTheDutySquaredOfTheFenceAndIgnoreZ) {
  int holes = 0, total = 0;
  for (int i = 0; i < 400; ++i)
    for (int j = 0; j < 400; ++j) {
      const glm::dvec3 p(-2.0 + (i + 0.5) / 100.0, -2.0 + (j + 0.5) / 100.0, 0.0);
      holes += fence_hole(p) ? 1 : 0;
      ++total;
      EXPECT_EQ(fence_hole(p), fence_hole(p + glm::dvec3(0, 0, 3.7)));
    }
  EXPECT_NEAR(double(holes) / total, kFenceHoleDuty * kFenceHoleDuty, 0.01);
  EXPECT_TRUE(fence_hole({0.1 / kFenceCellsPerUnit, 0.1 / kFenceCellsPerUnit, 0}));
  EXPECT_FALSE(fence_hole({0.9 / kFenceCellsPerUnit, 0.1 / kFenceCellsPerUnit, 0}));
  EXPECT_FALSE(fence_hole({0.1 / kFenceCellsPerUnit, 0.9 / kFenceCellsPerUnit, 0}));
}

TEST(FenceTest, GlslSnippetCarriesTheSameConstantsAndFunction) {
  const std::string glsl = fence_hole_glsl();
  char cells[64], duty[64];
  std::snprintf(cells, sizeof cells, "%.9e", kFenceCellsPerUnit);
  std::snprintf(duty, sizeof duty, "%.9e", kFenceHoleDuty);
  EXPECT_NE(glsl.find(cells), std::string::npos) << glsl;
  EXPECT_NE(glsl.find(duty), std::string::npos) << glsl;
  EXPECT_NE(glsl.find("bool fence_hole(vec3 p)"), std::string::npos) << glsl;
}

// A 3 x 3 quad laid flat at y = 1 (model x-y plane -> world x-z plane), seen
// from below by rays straight up: a ray passes exactly where the model-space
// hit point is in a hole.
TEST(FenceTest, OracleRaysPassThroughHolesAndStopOnBars) {
  std::vector<Mesh> meshes{make_quad("fence", 3.0f, 3.0f)};
  meshes[0].alpha_tested = true;
  MeshInstance inst;
  inst.model = glm::translate(glm::mat4(1.0f), glm::vec3(0.3f, 1.0f, -0.2f)) *
               glm::rotate(glm::mat4(1.0f), glm::radians(-90.0f), glm::vec3(1, 0, 0));
  const ShadowCasters fence(meshes, {inst});
  std::vector<Mesh> solid_meshes = meshes;
  solid_meshes[0].alpha_tested = false;
  const ShadowCasters solid(solid_meshes, {inst});
  const ShadowLight up = ShadowLight::directional({0, -1, 0});
  const glm::dmat4 inv_model = glm::inverse(glm::dmat4(inst.model));

  int passed = 0, stopped = 0;
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) {
      const glm::dvec3 from(0.3 - 1.45 + i * 0.049, 0.0, -0.2 - 1.45 + j * 0.049);
      const glm::dvec3 m = glm::dvec3(inv_model * glm::dvec4(from.x, 1.0, from.z, 1.0));
      if (boundary_distance(m.x) < 1e-3 || boundary_distance(m.y) < 1e-3) continue;
      const bool blocked = fence.occluded(from, up, 0.0);
      EXPECT_EQ(blocked, !fence_hole(m)) << "at " << from.x << ", " << from.z;
      EXPECT_TRUE(solid.occluded(from, up, 0.0));
      (blocked ? stopped : passed) += 1;
    }
  EXPECT_GT(passed, 600);
  EXPECT_GT(stopped, 600);
}

TEST(FenceTest, AHoleLetsAPointLightThroughAtAnAngle) {
  std::vector<Mesh> meshes{make_quad("fence", 2.0f, 2.0f)};
  meshes[0].alpha_tested = true;
  const ShadowCasters fence(meshes, {MeshInstance{}});  // in the z = 0 plane
  const double cell = 1.0 / kFenceCellsPerUnit;         // model units
  const glm::dvec3 hole(0.5 * kFenceHoleDuty * cell, 0.5 * kFenceHoleDuty * cell, 0.0);
  const glm::dvec3 bar(0.5 * (kFenceHoleDuty + 1.0) * cell, hole.y, 0.0);  // mid-bar
  ASSERT_TRUE(fence_hole(hole));
  ASSERT_FALSE(fence_hole(bar));
  const ShadowLight light = ShadowLight::point({0.0, 0.0, 4.0});
  // Receivers behind the fence on the lines from the light through each point.
  const glm::dvec3 l(0.0, 0.0, 4.0);
  EXPECT_FALSE(fence.occluded(l + 2.0 * (hole - l), light, 0.0));
  EXPECT_TRUE(fence.occluded(l + 2.0 * (bar - l), light, 0.0));
}

}  // namespace
}  // namespace wallsync::render
