// The shadow-map fallback: open meshes, degenerate triangles and alpha-tested
// casters never get volumes, never crash, and still cast the right shadows.
//
// The fallback's shadows are not in the stencil, so the GL mask is read from
// the final colour of the ground: a ground pixel the light reaches is much
// brighter than the ambient-only colour. It is compared with the ray-cast
// oracle over every caster, away from shadow edges. A shadow map samples the
// casters at its texel grid, so its edges are blurrier than a volume's: the
// oracle edge band is widened to 2 px here and the bar is 99 %.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include "render/primitives.h"
#include "render/raycast_shadows.h"
#include "render/view_setup.h"
#include "tests/render/stencil_test_util.h"

namespace wallsync::render {
namespace {

constexpr int kW = 160, kH = 90;

// An open box: five faces of a cube, the bottom missing.
Mesh open_box() {
  Mesh m = make_box("open box", glm::vec3(1.0f));
  std::vector<std::uint32_t> kept;
  for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    const float y = m.positions[m.indices[t]].y + m.positions[m.indices[t + 1]].y +
                    m.positions[m.indices[t + 2]].y;
    if (y > -1.4f) kept.insert(kept.end(), {m.indices[t], m.indices[t + 1], m.indices[t + 2]});
  }
  m.indices = kept;
  return m;
}

// A closed box plus zero-area (collinear) and collapsed (repeated index) triangles.
Mesh box_with_degenerates() {
  Mesh m = make_box("degenerate box", glm::vec3(0.8f));
  const auto n = static_cast<std::uint32_t>(m.positions.size());
  m.positions.push_back({-0.4f, 0.4f, 0.4f});
  m.positions.push_back({0.0f, 0.4f, 0.4f});
  m.positions.push_back({0.4f, 0.4f, 0.4f});
  m.normals.insert(m.normals.end(), 3, glm::vec3(0, 1, 0));
  m.indices.insert(m.indices.end(), {n, n + 1, n + 2, 0, 0, 1, 2, 2, 2});
  return m;
}

struct Shot {
  Image color;
  const StencilCapture* capture = nullptr;
  std::vector<StencilCapture> captures;
};

struct GroundCheck {
  long compared = 0, agree = 0, shadowed = 0;
  double fraction() const { return compared == 0 ? 0.0 : double(agree) / double(compared); }
};

// GL: ground pixel darker than halfway between ambient and lit → in shadow.
GroundCheck check_ground(const testing::StencilRig& rig, const config::Config& c,
                         const Image& color, const StencilCapture& cap) {
  const Scene& scene = rig.renderer->scene();
  std::vector<MeshInstance> placed = scene.instances;
  const ShadowCasters casters(scene.meshes, placed);
  const ViewSetup setup = tile_view_setup(c, config::TileId{0}, config::Eye::kCenter);
  const Light& l = scene.lights.at(0);
  const ShadowLight light = l.kind == config::LightKind::kDirectional
                                ? ShadowLight::directional(glm::dvec3(l.direction))
                                : ShadowLight::point(glm::dvec3(l.position));
  const ShadowOracleImage oracle =
      raycast_shadows(cap.depth, cap.width, cap.height, glm::dmat4(setup.view),
                      glm::dmat4(setup.projection), {light}, casters, {}, &cap.ids);
  const std::uint32_t ground_first = scene.instances[0].first_primitive_id;
  const int ambient =
      int(std::lround(scene.ambient.r * scene.instances[0].material.diffuse.r * 255.0f));
  GroundCheck g;
  for (int y = 0; y < cap.height; ++y)
    for (int x = 0; x < cap.width; ++x) {
      const std::size_t i = std::size_t(y) * std::size_t(cap.width) + std::size_t(x);
      if (cap.ids[i] < ground_first || cap.ids[i] > ground_first + 1 || !oracle.surface[i])
        continue;
      bool near_edge = false;
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= cap.width || ny >= cap.height) continue;
          near_edge =
              near_edge ||
              oracle.lights[0].edge[std::size_t(ny) * std::size_t(cap.width) + std::size_t(nx)];
        }
      if (near_edge) continue;
      const bool gl_dark = color.at(x, y).r < ambient + 12;
      ++g.compared;
      g.shadowed += oracle.lights[0].in_shadow[i];
      g.agree += gl_dark == (oracle.lights[0].in_shadow[i] != 0) ? 1 : 0;
    }
  std::printf("ground: %ld compared, %ld shadowed, agreement %.4f\n", g.compared, g.shadowed,
              g.fraction());
  return g;
}

Shot shoot(testing::StencilRig& rig) {
  Shot s;
  Result<FrameTiming> t = rig.renderer->render(0.0);
  EXPECT_TRUE(t.ok()) << (t.ok() ? "" : t.error().to_string());
  rig.renderer->swap();
  s.color = rig.renderer->read_front(0);
  s.captures = rig.pipeline->take_captures();
  return s;
}

Scene scene_with(Mesh caster, glm::vec3 at, bool alpha_tested = false) {
  Scene s = testing::ground_scene();
  testing::add_box(s, {2.0f, 0.3f, -1.0f},
                   glm::vec3(0.6f));  // a closed caster: volumes and the capture
  caster.alpha_tested = alpha_tested;
  s.meshes.push_back(std::move(caster));
  s.add_instance(static_cast<std::uint32_t>(s.meshes.size() - 1),
                 glm::translate(glm::mat4(1.0f), at),
                 Material{glm::vec3(0.3f, 0.7f, 0.3f), glm::vec3(0.1f), 8.0f});
  assign_primitive_ids(s);
  testing::add_point_light(s, {2.5f, 3.5f, -1.5f});
  return s;
}

void expect_fallback_shadows(Scene scene, CasterPath expected_path) {
  const config::Config c = testing::look_at_config({0, 4, 5}, {0.5, 0, -0.5}, 75, kW, kH);
  StencilOptions o;
  o.capture = true;
  testing::StencilRig rig = testing::make_rig(c, std::move(scene), o);
  ASSERT_TRUE(rig.renderer);
  const std::size_t last = rig.renderer->scene().instances.size() - 1;
  EXPECT_EQ(rig.pipeline->caster_path(last), expected_path);
  EXPECT_EQ(rig.pipeline->caster_path(1), CasterPath::kVolume);
  Shot s = shoot(rig);
  const StencilCapture* cap = testing::find_capture(s.captures, 0);
  ASSERT_TRUE(cap);
  const GroundCheck g = check_ground(rig, c, s.color, *cap);
  EXPECT_GT(g.compared, kW * kH / 4);
  EXPECT_GT(g.shadowed, g.compared / 50);
  EXPECT_GE(g.fraction(), 0.99);
}

TEST(GlShadowFallback, AnOpenMeshCastsThroughTheShadowMap) {
  expect_fallback_shadows(scene_with(open_box(), {-0.8f, 1.2f, 0.0f}), CasterPath::kShadowMap);
}

TEST(GlShadowFallback, AnOpenMeshUnderADirectionalLightCastsThroughTheFlatMap) {
  Scene s = scene_with(open_box(), {-0.8f, 1.2f, 0.0f});
  s.lights.clear();
  testing::add_directional_light(s, {-1.2f, -1.0f, 0.8f});
  expect_fallback_shadows(std::move(s), CasterPath::kShadowMap);
}

TEST(GlShadowFallback, DegenerateTrianglesNeverCrashAndStillShadow) {
  // The zero-area triangle adds a third face to two of the box's edges: not a
  // 2-manifold, so the box falls back to the map.
  Scene s = scene_with(box_with_degenerates(), {-0.8f, 1.0f, 0.0f});
  expect_fallback_shadows(std::move(s), CasterPath::kShadowMap);
}

TEST(GlShadowFallback, AnAlphaTestedCasterUsesTheShadowMap) {
  expect_fallback_shadows(
      scene_with(make_box("fence", {0.1f, 1.0f, 1.2f}), {-0.8f, 1.0f, 0.0f}, true),
      CasterPath::kShadowMap);
}

TEST(GlShadowFallback, AMeshOfOnlyCollapsedTrianglesRendersWithoutShadowsOrErrors) {
  Mesh m;
  m.name = "dust";
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.normals.assign(3, glm::vec3(0, 0, 1));
  m.indices = {0, 0, 1, 2, 2, 2, 1, 1, 1};
  Scene s = scene_with(std::move(m), {0.0f, 1.0f, 0.0f});
  const config::Config c = testing::look_at_config({0, 4, 5}, {0.5, 0, -0.5}, 75, kW, kH);
  testing::StencilRig rig = testing::make_rig(c, std::move(s));
  ASSERT_TRUE(rig.renderer);
  EXPECT_FALSE(rig.pipeline->mesh_problems().back().empty());
  Result<FrameTiming> t = rig.renderer->render(0.0);
  ASSERT_TRUE(t.ok()) << t.error().to_string();
}

}  // namespace
}  // namespace wallsync::render
