#include "render/raycast_shadows.h"

#include <algorithm>
#include <cmath>

#include <glm/ext/matrix_clip_space.hpp>
#include <glm/ext/matrix_transform.hpp>
#include <gtest/gtest.h>

#include "render/cpu_raster.h"
#include "tests/render/cpu_test_meshes.h"

namespace wallsync::render {
namespace {

Mesh one_triangle(glm::vec3 a, glm::vec3 b, glm::vec3 c) {
  Mesh m;
  m.positions = {a, b, c};
  m.indices = {0, 1, 2};
  m.normals.assign(3, glm::vec3(0.0f));
  return m;
}

TEST(RayCastShadowsTest, TriangleBetweenPointAndLightOccludesOnlyThatSegment) {
  const ShadowCasters casters({one_triangle({-1, 1, -1}, {1, 1, -1}, {0, 1, 1})}, {MeshInstance{}});
  EXPECT_EQ(casters.triangle_count(), 1u);
  const ShadowLight above = ShadowLight::point({0, 5, 0});
  EXPECT_TRUE(casters.occluded({0, 0, 0}, above, 0.0));
  EXPECT_FALSE(casters.occluded({3, 0, 0}, above, 0.0));                     // beside
  EXPECT_FALSE(casters.occluded({0, 0, 0}, ShadowLight::point({0, 0.5, 0}), 0.0));  // light below the triangle
  EXPECT_FALSE(casters.occluded({0, 0, 0}, above, 0.0, 1));                  // its own triangle is skipped
  EXPECT_FALSE(casters.occluded({0, 0, 0}, above, 1.5));                      // hit closer than t_min
  EXPECT_TRUE(casters.occluded({0, 0, 0}, ShadowLight::directional({0, -1, 0}), 0.0));
  EXPECT_FALSE(casters.occluded({0, 0, 0}, ShadowLight::directional({0, 1, 0}), 0.0));
}

TEST(RayCastShadowsTest, InstancesThatCastNoShadowsAreLeftOut) {
  std::vector<MeshInstance> instances(2);
  instances[1].casts_shadows = false;
  instances[1].model = glm::translate(glm::mat4(1.0f), glm::vec3(3, 0, 0));
  const std::vector<Mesh> meshes{one_triangle({-1, 1, -1}, {1, 1, -1}, {0, 1, 1})};
  const ShadowCasters casters(meshes, instances);
  EXPECT_EQ(casters.triangle_count(), 1u);
  EXPECT_FALSE(casters.occluded({3, 0, 0}, ShadowLight::point({3, 5, 0}), 0.0));
  const ShadowCasters all(meshes, instances, {1, 1});
  EXPECT_TRUE(all.occluded({3, 0, 0}, ShadowLight::point({3, 5, 0}), 0.0));
}

TEST(RayCastShadowsTest, BvhAgreesWithBruteForceOverManyTriangles) {
  // A torus of 1152 triangles against a brute-force loop over them.
  const Mesh t = testing::torus(2.0f, 0.5f, 48, 12);
  const ShadowCasters casters({t}, {MeshInstance{}});
  const ShadowLight light = ShadowLight::point({0.3, 6.0, 0.2});
  int agree = 0, shadowed = 0;
  for (int i = 0; i < 400; ++i) {
    const glm::dvec3 p(-4.0 + 8.0 * ((i * 37) % 400) / 400.0, -2.0, -4.0 + 8.0 * ((i * 91) % 400) / 400.0);
    bool brute = false;
    for (std::size_t k = 0; k < t.indices.size() && !brute; k += 3) {
      const ShadowCasters single({one_triangle(t.positions[t.indices[k]], t.positions[t.indices[k + 1]],
                                               t.positions[t.indices[k + 2]])},
                                 {MeshInstance{}});
      brute = single.occluded(p, light, 0.0);
    }
    agree += brute == casters.occluded(p, light, 0.0);
    shadowed += brute;
  }
  EXPECT_EQ(agree, 400);
  EXPECT_GT(shadowed, 40);
}

// Ground (ids 1, 2) and a cube on posts (ids 3..14), light up and to the back left.
struct ShadowScene {
  std::vector<Mesh> meshes;
  std::vector<MeshInstance> instances;
  ShadowLight light = ShadowLight::point({-3.0, 8.0, -2.0});
  glm::dmat4 view = glm::lookAt(glm::dvec3(1.0, 6.0, 9.0), glm::dvec3(0.0, 0.5, 0.0), glm::dvec3(0, 1, 0));
  explicit ShadowScene(double scale = 1.0) {
    Mesh ground;
    ground.positions = {{-20, 0, -20}, {-20, 0, 20}, {20, 0, 20}, {20, 0, -20}};
    ground.indices = {0, 1, 2, 0, 2, 3};
    ground.normals.assign(4, glm::vec3(0, 1, 0));
    meshes = {ground, testing::indexed_cube()};
    instances.resize(2);
    instances[1].mesh = 1;
    instances[1].model = glm::translate(glm::mat4(1.0f), glm::vec3(0, 2, 0));
    instances[1].first_primitive_id = 3;
    if (scale != 1.0) {
      // Everything scaled about the origin: geometry, light and camera.
      const auto f = static_cast<float>(scale);
      for (auto& inst : instances) inst.model = glm::scale(glm::mat4(1.0f), glm::vec3(f)) * inst.model;
      light.position *= scale;
      view = glm::lookAt(glm::dvec3(1.0, 6.0, 9.0) * scale, glm::dvec3(0.0, 0.5, 0.0) * scale, glm::dvec3(0, 1, 0));
    }
  }
  // Segment from a ground point to the light meets the box [-1,1] x [1,3] x [-1,1] (slab test).
  bool ground_shadowed(const glm::dvec3& g) const {
    const glm::dvec3 d = light.position - g, lo(-1, 1, -1), hi(1, 3, 1);
    double t0 = 0, t1 = 1;
    for (int k = 0; k < 3; ++k) {
      double a = (lo[k] - g[k]) / d[k], b = (hi[k] - g[k]) / d[k];
      if (a > b) std::swap(a, b);
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
    }
    return t0 <= t1;
  }
};

// What GL would hand back: 24-bit depth.
std::vector<float> quantized(const std::vector<float>& depth) {
  std::vector<float> out(depth.size());
  for (std::size_t i = 0; i < depth.size(); ++i)
    out[i] = static_cast<float>(std::round(double(depth[i]) * 16777215.0) / 16777215.0);
  return out;
}

TEST(RayCastShadowsTest, CubeShadowOnTheGroundMatchesTheAnalyticShadowAwayFromEdges) {
  const ShadowScene s;
  const int w = 200, h = 120;
  const glm::dmat4 proj = glm::perspective(0.8, double(w) / h, 0.1, 100.0);
  const IdImage img = reference_id_image(project_scene(s.meshes, s.instances, proj * s.view, w, h), w, h);
  const ShadowCasters casters(s.meshes, s.instances);
  const auto depth = quantized(img.depth);
  for (const bool with_ids : {true, false}) {
    const ShadowOracleImage out =
        raycast_shadows(depth, w, h, s.view, proj, {s.light}, casters, {}, with_ids ? &img.ids : nullptr);
    const LightShadowMask& m = out.lights.at(0);
    const glm::dmat4 inv = glm::inverse(proj * s.view);
    std::size_t ground = 0, ground_shadowed = 0, wrong = 0, top = 0, top_shadowed = 0, front = 0, front_lit = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const std::size_t i = static_cast<std::size_t>(y * w + x);
        const std::uint32_t id = img.ids[i];
        if (id == 0 || img.ambiguous[i] || m.edge[i]) continue;
        if (id <= 2) {
          // The pixel's ground point, exactly: intersect its centre ray with y = 0.
          const glm::dvec4 a = inv * glm::dvec4(2.0 * (x + 0.5) / w - 1.0, 1.0 - 2.0 * (y + 0.5) / h, -1.0, 1.0);
          const glm::dvec4 b = inv * glm::dvec4(2.0 * (x + 0.5) / w - 1.0, 1.0 - 2.0 * (y + 0.5) / h, 1.0, 1.0);
          const glm::dvec3 pa = glm::dvec3(a) / a.w, pb = glm::dvec3(b) / b.w;
          const glm::dvec3 g = pa + (pb - pa) * (pa.y / (pa.y - pb.y));
          const bool expected = s.ground_shadowed(g);
          ++ground;
          ground_shadowed += expected;
          wrong += expected != (m.in_shadow[i] != 0);
        } else if (id == 9 || id == 10) {  // top face: facing the light, no acne
          ++top;
          top_shadowed += m.in_shadow[i];
        } else if (id == 13 || id == 14) {  // +z face: turned away, shadowed by the cube itself
          ++front;
          front_lit += !m.in_shadow[i];
        }
      }
    EXPECT_GT(ground_shadowed, 200u) << with_ids;
    EXPECT_EQ(wrong, 0u) << with_ids;
    EXPECT_GT(top, 100u);
    EXPECT_EQ(top_shadowed, 0u) << with_ids;
    EXPECT_GT(front, 100u);
    EXPECT_EQ(front_lit, 0u) << with_ids;
    EXPECT_GT(m.edges, 20u);
  }
}

TEST(RayCastShadowsTest, InfiniteFarProjectionGivesTheSameMask) {
  const ShadowScene s;
  const int w = 160, h = 100;
  const glm::dmat4 finite = glm::perspective(0.8, double(w) / h, 0.1, 100.0);
  const glm::dmat4 infinite = glm::infinitePerspective(0.8, double(w) / h, 0.1);
  const ShadowCasters casters(s.meshes, s.instances);
  auto mask = [&](const glm::dmat4& proj) {
    const IdImage img = reference_id_image(project_scene(s.meshes, s.instances, proj * s.view, w, h), w, h);
    return raycast_shadows(quantized(img.depth), w, h, s.view, proj, {s.light}, casters, {}, &img.ids);
  };
  const ShadowOracleImage a = mask(finite), b = mask(infinite);
  std::size_t compared = 0, differ = 0;
  for (std::size_t i = 0; i < a.surface.size(); ++i) {
    if (!a.surface[i] || !b.surface[i] || a.lights[0].edge[i] || b.lights[0].edge[i]) continue;
    ++compared;
    differ += a.lights[0].in_shadow[i] != b.lights[0].in_shadow[i];
  }
  EXPECT_GT(compared, 10000u);
  EXPECT_EQ(differ, 0u);
  EXPECT_GT(a.lights[0].shadowed, 500u);
}

TEST(RayCastShadowsTest, HugeAndTinySceneScalesGiveTheSameMask) {
  const int w = 160, h = 100;
  auto mask = [&](double scale) {
    const ShadowScene s(scale);
    const glm::dmat4 proj = glm::perspective(0.8, double(w) / h, 0.1 * scale, 100.0 * scale);
    const IdImage img = reference_id_image(project_scene(s.meshes, s.instances, proj * s.view, w, h), w, h);
    const ShadowCasters casters(s.meshes, s.instances);
    // Without ids: the depth-derived offset alone has to scale.
    return raycast_shadows(quantized(img.depth), w, h, s.view, proj, {s.light}, casters);
  };
  const ShadowOracleImage unit = mask(1.0);
  for (const double scale : {1e5, 1e-3}) {
    const ShadowOracleImage other = mask(scale);
    std::size_t compared = 0, differ = 0;
    for (std::size_t i = 0; i < unit.surface.size(); ++i) {
      if (!unit.surface[i] || !other.surface[i] || unit.lights[0].edge[i] || other.lights[0].edge[i]) continue;
      ++compared;
      differ += unit.lights[0].in_shadow[i] != other.lights[0].in_shadow[i];
    }
    EXPECT_GT(compared, 10000u) << scale;
    EXPECT_EQ(differ, 0u) << scale;
    EXPECT_NEAR(static_cast<double>(other.lights[0].shadowed), static_cast<double>(unit.lights[0].shadowed),
                0.01 * static_cast<double>(unit.lights[0].shadowed)) << scale;
  }
}

TEST(RayCastShadowsTest, MaskComparisonCountsOnlySurfacePixelsOffEdges) {
  const ShadowScene s;
  const int w = 120, h = 80;
  const glm::dmat4 proj = glm::perspective(0.8, double(w) / h, 0.1, 100.0);
  const IdImage img = reference_id_image(project_scene(s.meshes, s.instances, proj * s.view, w, h), w, h);
  const ShadowOracleImage out =
      raycast_shadows(img.depth, w, h, s.view, proj, {s.light}, ShadowCasters(s.meshes, s.instances));
  const MaskComparison same = compare_shadow_mask(out, 0, out.lights[0].in_shadow, &img.ambiguous);
  EXPECT_EQ(same.agree, same.compared);
  EXPECT_EQ(same.compared + same.excluded,
            static_cast<std::size_t>(std::count(out.surface.begin(), out.surface.end(), 1)));
  EXPECT_GE(same.excluded, out.lights[0].edges);
  // A mask that says "lit" everywhere disagrees exactly on the shadowed pixels off edges.
  const std::vector<std::uint8_t> lit(out.surface.size(), 0);
  const MaskComparison none = compare_shadow_mask(out, 0, lit);
  std::size_t shadowed_off_edges = 0;
  for (std::size_t i = 0; i < lit.size(); ++i)
    shadowed_off_edges += out.surface[i] && !out.lights[0].edge[i] && out.lights[0].in_shadow[i];
  EXPECT_EQ(none.compared - none.agree, shadowed_off_edges);
  EXPECT_GT(shadowed_off_edges, 100u);
  EXPECT_LT(none.agreement(), 1.0);
}

TEST(RayCastShadowsTest, BackgroundIsNeverInShadowAndEveryEdgePixelHasAChangingNeighbour) {
  const ShadowScene s;
  const int w = 120, h = 80;
  const glm::dmat4 proj = glm::perspective(0.8, double(w) / h, 0.1, 100.0);
  std::vector<float> depth(static_cast<std::size_t>(w * h), 1.0f);
  const ShadowCasters casters(s.meshes, s.instances);
  const ShadowOracleImage empty = raycast_shadows(depth, w, h, s.view, proj, {s.light}, casters);
  EXPECT_EQ(empty.lights[0].shadowed, 0u);
  EXPECT_EQ(empty.lights[0].edges, 0u);
  const IdImage img = reference_id_image(project_scene(s.meshes, s.instances, proj * s.view, w, h), w, h);
  const ShadowOracleImage out = raycast_shadows(img.depth, w, h, s.view, proj,
                                                {s.light, ShadowLight::directional({0.2, -1.0, 0.1})}, casters);
  ASSERT_EQ(out.lights.size(), 2u);
  for (const LightShadowMask& m : out.lights) {
    EXPECT_GT(m.edges, 0u);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const std::size_t i = static_cast<std::size_t>(y * w + x);
        if (!m.edge[i]) continue;
        bool changes = false;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int nx = x + dx, ny = y + dy;
            if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
            const std::size_t j = static_cast<std::size_t>(ny * w + nx);
            changes |= out.surface[j] && m.in_shadow[j] != m.in_shadow[i];
          }
        EXPECT_TRUE(changes);
      }
  }
}

}  // namespace
}  // namespace wallsync::render
