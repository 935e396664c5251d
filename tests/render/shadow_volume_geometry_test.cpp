#include "render/shadow_volume_geometry.h"

#include <map>
#include <random>
#include <utility>

#include <glm/ext/matrix_clip_space.hpp>
#include <glm/ext/matrix_transform.hpp>
#include <gtest/gtest.h>

#include "render/raycast_shadows.h"
#include "tests/render/cpu_test_meshes.h"

namespace wallsync::render {
namespace {

using testing::indexed_cube;

MeshTopology topology_of(const Mesh& m) {
  auto t = build_topology(m);
  EXPECT_TRUE(t.ok());
  return std::move(t).value();
}

// Closed 2-cycle: each directed edge is matched by as many reverse ones. (An
// edge may carry more than two faces where silhouette loops touch a vertex.)
bool closed_in_homogeneous_space(const std::vector<std::uint32_t>& idx) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (std::size_t t = 0; t + 2 < idx.size(); t += 3)
    for (int s = 0; s < 3; ++s) ++directed[{idx[t + static_cast<std::size_t>(s)], idx[t + static_cast<std::size_t>((s + 1) % 3)]}];
  for (const auto& [edge, count] : directed) {
    auto rev = directed.find({edge.second, edge.first});
    if (rev == directed.end() || rev->second != count) return false;
  }
  return !directed.empty();
}

// Stricter: every directed edge exactly once (a 2-manifold volume).
bool manifold_in_homogeneous_space(const std::vector<std::uint32_t>& idx) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (std::size_t t = 0; t + 2 < idx.size(); t += 3)
    for (int s = 0; s < 3; ++s) ++directed[{idx[t + static_cast<std::size_t>(s)], idx[t + static_cast<std::size_t>((s + 1) % 3)]}];
  for (const auto& [edge, count] : directed)
    if (count != 1) return false;
  return closed_in_homogeneous_space(idx);
}

// Follows the silhouette from its first edge; true when it returns after using every edge once.
bool single_closed_loop(const std::vector<std::array<std::uint32_t, 2>>& edges) {
  std::map<std::uint32_t, std::uint32_t> next;
  for (const auto& e : edges)
    if (!next.emplace(e[0], e[1]).second) return false;  // two edges leave one vertex
  std::uint32_t v = edges.at(0)[0];
  for (std::size_t i = 0; i < edges.size(); ++i) {
    auto it = next.find(v);
    if (it == next.end()) return false;
    v = it->second;
  }
  return v == edges[0][0];
}

struct Case {
  const char* name;
  Mesh mesh;
  glm::dmat4 model;
  ShadowLight light;
};

std::vector<Case> cases() {
  const glm::dmat4 id(1.0);
  return {
      {"cube/point", indexed_cube(), id, ShadowLight::point({3.0, 4.0, 5.0})},
      {"cube/directional", indexed_cube(), id, ShadowLight::directional({-0.3, -1.0, -0.2})},
      {"cube/mirrored", indexed_cube(), glm::scale(id, glm::dvec3(-1.0, 1.0, 1.0)), ShadowLight::point({2.0, 3.0, 1.5})},
      {"torus/point", testing::torus(2.0f, 0.5f, 24, 12),
       glm::rotate(id, 0.4, glm::dvec3(1, 0, 0)), ShadowLight::point({0.5, 5.0, 0.3})},
      {"sphere/directional", testing::uv_sphere(1.0f, 16, 8), glm::translate(id, glm::dvec3(0.2, 0.0, -0.1)),
       ShadowLight::directional({0.1, -1.0, 0.05})},
  };
}

TEST(ShadowVolumeTest, CubeLitOnThreeFacesHasSixSilhouetteEdgesInOneClosedLoop) {
  const MeshTopology topo = topology_of(indexed_cube());
  const ShadowVolume v = build_shadow_volume(topo, glm::dmat4(1.0), ShadowLight::point({3.0, 4.0, 5.0}));
  EXPECT_EQ(v.light_cap_triangles, 6u);
  EXPECT_EQ(v.dark_cap_triangles, 6u);
  EXPECT_EQ(v.silhouette.size(), 6u);
  EXPECT_EQ(v.side_triangles, 12u);
  EXPECT_EQ(v.indices.size(), 3 * (6u + 6u + 12u));
  EXPECT_TRUE(single_closed_loop(v.silhouette));
}

TEST(ShadowVolumeTest, CubeLitOnOneFaceHasAFourEdgeLoop) {
  const MeshTopology topo = topology_of(indexed_cube());
  const ShadowVolume v = build_shadow_volume(topo, glm::dmat4(1.0), ShadowLight::point({0.1, 6.0, -0.2}));
  EXPECT_EQ(v.light_cap_triangles, 2u);
  EXPECT_EQ(v.silhouette.size(), 4u);
  EXPECT_TRUE(single_closed_loop(v.silhouette));
  // The loop is the rim of the lit top face.
  for (const auto& e : v.silhouette) {
    EXPECT_DOUBLE_EQ(v.vertices[e[0]].y, 1.0);
    EXPECT_DOUBLE_EQ(v.vertices[e[1]].y, 1.0);
  }
}

TEST(ShadowVolumeTest, ExtrudedVerticesPointAwayFromTheLightAtInfinity) {
  const MeshTopology topo = topology_of(indexed_cube());
  const glm::dvec3 light(3.0, 4.0, 5.0);
  const ShadowVolume v = build_shadow_volume(topo, glm::dmat4(1.0), ShadowLight::point(light));
  const std::size_t n = topo.positions.size();
  ASSERT_EQ(v.vertices.size(), 2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(v.vertices[i].w, 1.0);
    EXPECT_EQ(v.vertices[i + n].w, 0.0);
    EXPECT_EQ(glm::dvec3(v.vertices[i + n]), topo.positions[i] - light);
  }
  const ShadowVolume d = build_shadow_volume(topo, glm::dmat4(1.0), ShadowLight::directional({0.0, -2.0, 0.0}));
  EXPECT_EQ(glm::dvec3(d.vertices[n]), glm::dvec3(0.0, -2.0, 0.0));
}

TEST(ShadowVolumeTest, VolumesAreClosedInHomogeneousSpaceAndFaceOutward) {
  for (const Case& c : cases()) {
    const MeshTopology topo = topology_of(c.mesh);
    const ShadowVolume v = build_shadow_volume(topo, c.model, c.light);
    EXPECT_TRUE(manifold_in_homogeneous_space(v.indices)) << c.name;
    EXPECT_TRUE(single_closed_loop(v.silhouette) || c.mesh.name == "torus") << c.name;
    // Made finite, the volume encloses a positive volume: its faces face out.
    const auto finite = testing::truncate_volume(v.vertices, 50.0);
    EXPECT_GT(testing::signed_volume(finite, v.indices), 0.0) << c.name;
    EXPECT_EQ(v.light_cap_triangles + v.dark_cap_triangles + v.side_triangles, v.indices.size() / 3) << c.name;
  }
}

TEST(ShadowVolumeTest, ModelSpaceVolumeTransformedByTheModelIsTheWorldSpaceVolume) {
  for (const Case& c : cases()) {
    const MeshTopology topo = topology_of(c.mesh);
    const ShadowVolume world = build_shadow_volume(topo, c.model, c.light);
    const ShadowVolume model = build_shadow_volume(topo, c.model, c.light, VolumeSpace::kModel);
    EXPECT_EQ(model.space, VolumeSpace::kModel);
    ASSERT_EQ(model.indices, world.indices) << c.name;
    ASSERT_EQ(model.vertices.size(), world.vertices.size());
    const std::size_t n = topo.positions.size();
    for (std::size_t i = 0; i < n; ++i)
      EXPECT_EQ(glm::dvec3(model.vertices[i]), topo.positions[i]);  // the mesh's own positions
    for (std::size_t i = 0; i < model.vertices.size(); ++i) {
      const glm::dvec4 moved = c.model * model.vertices[i];
      for (int k = 0; k < 4; ++k) EXPECT_NEAR(moved[k], world.vertices[i][k], 1e-9) << c.name << " " << i;
    }
  }
}

TEST(ShadowVolumeTest, FloatVerticesKeepTheOrderAndTheInfiniteW) {
  const MeshTopology topo = topology_of(indexed_cube());
  const ShadowVolume v = build_shadow_volume(topo, glm::dmat4(1.0), ShadowLight::point({3.0, 4.0, 5.0}));
  const auto f = to_float_vertices(v);
  ASSERT_EQ(f.size(), v.vertices.size());
  EXPECT_EQ(f.back().w, 0.0f);
  EXPECT_FLOAT_EQ(f[0].x, static_cast<float>(v.vertices[0].x));
}

// Cross-checks the volume (winding number of its finite version) against the
// ray-cast oracle: a point is inside iff its segment to the light meets the caster.
TEST(ShadowVolumeTest, RandomPointIsInsideTheVolumeIffTheRayCastSaysShadowed) {
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> coord(-4.0, 4.0);
  for (const Case& c : cases()) {
    const MeshTopology topo = topology_of(c.mesh);
    const ShadowVolume v = build_shadow_volume(topo, c.model, c.light);
    const auto finite = testing::truncate_volume(v.vertices, 1e3);
    MeshInstance inst;
    inst.model = glm::mat4(c.model);
    const ShadowCasters casters({c.mesh}, {inst});
    int inside = 0, disagree = 0;
    for (int i = 0; i < 1200; ++i) {
      const glm::dvec3 p(coord(rng), coord(rng), coord(rng));
      const bool in_volume = std::abs(testing::winding_number(finite, v.indices, p)) > 0.5;
      const bool shadowed = casters.occluded(p, c.light, 0.0);
      inside += in_volume;
      disagree += in_volume != shadowed;
    }
    EXPECT_EQ(disagree, 0) << c.name;
    EXPECT_GT(inside, 20) << c.name;  // the test saw shadowed points
  }
}

// A camera below a cube lit from above sits in the cube's shadow.
struct ZPassScene {
  glm::dmat4 view;
  glm::dmat4 projection = glm::frustum(-0.1, 0.1, -0.06, 0.06, 0.1, 100.0);
};

ZPassScene camera_at(const glm::dvec3& eye, const glm::dvec3& target, const glm::dvec3& up) {
  return {glm::lookAt(eye, target, up)};
}

TEST(ShadowVolumeTest, HugeAndTinyScalesKeepVolumeAndRayCastInAgreement) {
  for (const double scale : {1e5, 1e-3}) {
    const glm::dmat4 model = glm::scale(glm::dmat4(1.0), glm::dvec3(scale));
    const Mesh torus = testing::torus(2.0f, 0.5f, 24, 12);
    const ShadowLight light = ShadowLight::point(glm::dvec3(0.5, 5.0, 0.3) * scale);
    const ShadowVolume v = build_shadow_volume(topology_of(torus), model, light);
    EXPECT_TRUE(manifold_in_homogeneous_space(v.indices));
    const auto finite = testing::truncate_volume(v.vertices, 1e3);
    MeshInstance inst;
    inst.model = glm::mat4(model);
    const ShadowCasters casters({torus}, {inst});
    std::mt19937 rng(99);
    std::uniform_real_distribution<double> coord(-4.0, 4.0);
    int inside = 0, disagree = 0;
    for (int i = 0; i < 400; ++i) {
      const glm::dvec3 p = glm::dvec3(coord(rng), coord(rng), coord(rng)) * scale;
      const bool in_volume = std::abs(testing::winding_number(finite, v.indices, p)) > 0.5;
      inside += in_volume;
      disagree += in_volume != casters.occluded(p, light, 0.0);
    }
    EXPECT_EQ(disagree, 0) << scale;
    EXPECT_GT(inside, 20) << scale;
    // The same z-pass decisions as at unit scale.
    const std::vector<CasterBounds> bounds{world_bounds(torus, model)};
    const ZPassScene above = camera_at(glm::dvec3(0.0, 0.0, 10.0) * scale, glm::dvec3(0.0), {0.0, 1.0, 0.0});
    const glm::dmat4 proj = glm::frustum(-0.1 * scale, 0.1 * scale, -0.06 * scale, 0.06 * scale, 0.1 * scale, 100.0 * scale);
    EXPECT_TRUE(z_pass_safe(near_plane_corners(above.view, proj), light, bounds)) << scale;
    const ZPassScene below = camera_at(glm::dvec3(2.0, -3.0, 0.0) * scale, glm::dvec3(5.0, -3.0, 0.0) * scale, {0.0, 1.0, 0.0});
    EXPECT_FALSE(z_pass_safe(near_plane_corners(below.view, proj), light, bounds)) << scale;
  }
}

TEST(ShadowVolumeTest, PointLightInsideAClosedCasterShadowsWhatItsRaysReachThroughTheSurface) {
  struct Inside {
    const char* name;
    Mesh mesh;
    glm::dvec3 light;
  };
  // In a cube everything outside is dark; in a torus tube also the far side of the tube.
  for (const Inside& c : {Inside{"cube", indexed_cube(), {0.2, 0.1, -0.3}},
                          Inside{"torus", testing::torus(2.0f, 0.5f, 24, 12), {2.0, 0.1, 0.05}}}) {
    const MeshTopology topo = topology_of(c.mesh);
    const ShadowLight light = ShadowLight::point(c.light);
    const ShadowVolume v = build_shadow_volume(topo, glm::dmat4(1.0), light);
    EXPECT_TRUE(v.light_inside) << c.name;
    EXPECT_TRUE(manifold_in_homogeneous_space(v.indices)) << c.name;
    const auto finite = testing::truncate_volume(v.vertices, 1e3);
    EXPECT_GT(testing::signed_volume(finite, v.indices), 0.0) << c.name;
    const ShadowCasters casters({c.mesh}, {MeshInstance{}});
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> coord(-4.0, 4.0);
    int lit = 0, disagree = 0;
    for (int i = 0; i < 800; ++i) {
      const glm::dvec3 p(coord(rng), coord(rng) * 0.3, coord(rng));
      const bool in_volume = std::abs(testing::winding_number(finite, v.indices, p)) > 0.5;
      const bool shadowed = casters.occluded(p, light, 0.0);
      lit += !shadowed;
      disagree += in_volume != shadowed;
    }
    EXPECT_EQ(disagree, 0) << c.name;
    EXPECT_GT(lit, 5) << c.name;  // some samples fell inside, next to the light
  }
  // The same light outside is the ordinary case.
  EXPECT_FALSE(build_shadow_volume(topology_of(indexed_cube()), glm::dmat4(1.0), ShadowLight::point({0.2, 3.0, -0.3})).light_inside);
}

TEST(ShadowVolumeTest, ZeroAreaTriangleInTheCasterKeepsTheVolumeClosedAndExact) {
  Mesh cube = indexed_cube();
  cube.indices.erase(cube.indices.begin() + 18, cube.indices.begin() + 24);
  cube.positions.push_back({-1.0f, 1.0f, 0.0f});
  cube.indices.insert(cube.indices.end(), {2, 8, 3, 8, 6, 7, 8, 7, 3, 2, 6, 8});
  cube.indices.insert(cube.indices.end(), {0, 0, 1});
  const MeshTopology topo = topology_of(cube);
  const ShadowLight light = ShadowLight::point({-3.0, 4.0, 0.5});
  const ShadowVolume v = build_shadow_volume(topo, glm::dmat4(1.0), light);
  EXPECT_TRUE(closed_in_homogeneous_space(v.indices));
  const auto finite = testing::truncate_volume(v.vertices, 1e3);
  const ShadowCasters casters({cube}, {MeshInstance{}});
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> coord(-4.0, 4.0);
  int disagree = 0;
  for (int i = 0; i < 300; ++i) {
    const glm::dvec3 p(coord(rng), coord(rng), coord(rng));
    disagree += (std::abs(testing::winding_number(finite, v.indices, p)) > 0.5) != casters.occluded(p, light, 0.0);
  }
  EXPECT_EQ(disagree, 0);
}

TEST(ShadowVolumeTest, ZPassIsUnsafeWhenTheNearPlaneIsInsideAVolume) {
  const MeshTopology topo = topology_of(indexed_cube());
  const std::vector<CasterBounds> bounds{world_bounds(indexed_cube(), glm::dmat4(1.0))};
  for (const ShadowLight& light : {ShadowLight::point({0.0, 10.0, 0.0}), ShadowLight::directional({0.0, -1.0, 0.0})}) {
    const ZPassScene cam = camera_at({0.0, -3.0, 0.0}, {3.0, -3.0, 0.0}, {0.0, 1.0, 0.0});
    const auto corners = near_plane_corners(cam.view, cam.projection);
    // The scenario is real: the near rectangle lies inside the volume.
    const ShadowVolume v = build_shadow_volume(topo, glm::dmat4(1.0), light);
    const auto finite = testing::truncate_volume(v.vertices, 1e3);
    for (const auto& c : corners) EXPECT_GT(std::abs(testing::winding_number(finite, v.indices, c)), 0.5);
    EXPECT_FALSE(z_pass_safe(corners, light, bounds));
  }
}

TEST(ShadowVolumeTest, ZPassIsSafeWhenTheNearPlaneIsClearOfEveryVolume) {
  const std::vector<CasterBounds> bounds{world_bounds(indexed_cube(), glm::dmat4(1.0))};
  const ZPassScene cam = camera_at({0.0, 0.0, 10.0}, {0.0, 0.0, 0.0}, {0.0, 1.0, 0.0});
  const auto corners = near_plane_corners(cam.view, cam.projection);
  EXPECT_NEAR(corners[0].z, 9.9, 1e-9);
  EXPECT_TRUE(z_pass_safe(corners, ShadowLight::point({0.0, 10.0, 0.0}), bounds));
  EXPECT_TRUE(z_pass_safe(corners, ShadowLight::directional({0.0, -1.0, 0.0}), bounds));
  // Light behind the cube as seen from the camera: the eye is in the shadow.
  EXPECT_FALSE(z_pass_safe(corners, ShadowLight::point({0.0, 0.0, -10.0}), bounds));
  EXPECT_FALSE(z_pass_safe(corners, ShadowLight::directional({0.0, 0.0, 1.0}), bounds));
  EXPECT_TRUE(z_pass_safe(corners, ShadowLight::point({0.0, 10.0, 0.0}), {}));
}

TEST(ShadowVolumeTest, LightWhoseShadowsLieBehindTheCameraCanBeSkippedForTheTile) {
  const std::vector<CasterBounds> bounds{world_bounds(indexed_cube(), glm::dmat4(1.0))};
  const ShadowLight light = ShadowLight::point({0.0, 10.0, 0.0});
  // Looking up at the sky from beside the cube: the shadow goes down, away from the view.
  const ZPassScene up = camera_at({5.0, 0.0, 0.0}, {5.0, 10.0, 0.0}, {1.0, 0.0, 0.0});
  EXPECT_FALSE(shadows_may_touch_frustum(up.view, up.projection, light, bounds));
  // Looking down at the ground below the cube: the shadow is in view.
  const ZPassScene down = camera_at({0.5, -2.0, 6.0}, {0.0, -5.0, 0.0}, {0.0, 1.0, 0.0});
  EXPECT_TRUE(shadows_may_touch_frustum(down.view, down.projection, light, bounds));
  // Same with an infinite far plane.
  const glm::dmat4 inf = glm::infinitePerspective(1.0, 1.6, 0.1);
  EXPECT_TRUE(shadows_may_touch_frustum(down.view, inf, light, bounds));
  EXPECT_FALSE(shadows_may_touch_frustum(up.view, inf, light, bounds));
}

TEST(ShadowVolumeTest, ScissorEnclosesTheVisibleShadowAndIsEmptyWhenItIsOutOfView) {
  const Mesh cube = indexed_cube();
  const std::vector<CasterBounds> bounds{world_bounds(cube, glm::dmat4(1.0))};
  const ShadowLight light = ShadowLight::point({1.0, 10.0, 0.5});
  const int w = 200, h = 120;
  const ZPassScene cam = camera_at({0.0, 4.0, 12.0}, {-6.0, -3.0, 0.0}, {0.0, 1.0, 0.0});
  const ScissorRect r = shadow_scissor(cam.view, cam.projection, w, h, light, bounds);
  ASSERT_FALSE(r.empty());
  EXPECT_LT(r.width * r.height, w * h);  // tighter than the tile
  // Shadowed points on the ground plane y = -3 that are in view fall inside the rectangle.
  const ShadowCasters casters({cube}, {MeshInstance{}});
  const glm::dmat4 vp = cam.projection * cam.view;
  int checked = 0;
  for (double x = -8.0; x <= 8.0; x += 0.25)
    for (double z = -8.0; z <= 8.0; z += 0.25) {
      const glm::dvec3 g(x, -3.0, z);
      if (!casters.occluded(g, light, 0.0)) continue;
      const glm::dvec4 c = vp * glm::dvec4(g, 1.0);
      const double px = (c.x / c.w + 1.0) * 0.5 * w, py = (c.y / c.w + 1.0) * 0.5 * h;
      if (c.w <= 0 || px < 0 || px >= w || py < 0 || py >= h) continue;
      ++checked;
      EXPECT_GE(px, r.x);
      EXPECT_LE(px, r.x + r.width);
      EXPECT_GE(py, r.y);
      EXPECT_LE(py, r.y + r.height);
    }
  EXPECT_GT(checked, 20);
  // Looking up, away from every shadow: nothing to clear.
  const ZPassScene up = camera_at({5.0, 0.0, 0.0}, {5.0, 10.0, 0.0}, {1.0, 0.0, 0.0});
  EXPECT_TRUE(shadow_scissor(up.view, up.projection, w, h, ShadowLight::point({0.0, 10.0, 0.0}), bounds).empty());
  // Standing in the shadow: part of it is behind the eye, so the whole tile.
  const ZPassScene below = camera_at({0.0, -3.0, 0.0}, {3.0, -3.0, 0.0}, {0.0, 1.0, 0.0});
  const ScissorRect all = shadow_scissor(below.view, below.projection, w, h, ShadowLight::point({0.0, 10.0, 0.0}), bounds);
  EXPECT_EQ(all.width, w);
  EXPECT_EQ(all.height, h);
}

TEST(ShadowVolumeTest, MirroredModelFlipsFacingConsistently) {
  const MeshTopology topo = topology_of(indexed_cube());
  const ShadowLight light = ShadowLight::point({0.1, 6.0, -0.2});
  const auto plain = faces_lit(topo, glm::dmat4(1.0), light);
  // Mirroring in y swaps the top and bottom faces: the bottom triangles (4, 5) now face the light.
  const auto mirrored = faces_lit(topo, glm::scale(glm::dmat4(1.0), glm::dvec3(1.0, -1.0, 1.0)), light);
  EXPECT_TRUE(plain[6] && plain[7]);
  EXPECT_TRUE(mirrored[4] && mirrored[5]);
  EXPECT_FALSE(mirrored[6] || mirrored[7]);
}

}  // namespace
}  // namespace wallsync::render
