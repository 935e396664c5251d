// Alpha-tested fences in GL: holes are cut in every pass, light shines
// through them onto the ground, and the shadow agrees with the ray-cast oracle.
//
// The fence casts through the shadow map, so (as in gl_shadow_fallback_test)
// the GL mask is read from the ground's final colour and compared with the
// oracle over every caster, with a 2 px band around oracle shadow edges left
// out and a 99 % bar. The fence's footprint is where the same fence, opaque,
// would shadow the ground: lit pixels there prove the holes.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include "render/fence.h"
#include "render/primitives.h"
#include "render/raycast_shadows.h"
#include "render/view_setup.h"
#include "tests/render/stencil_test_util.h"

namespace wallsync::render {
namespace {

constexpr int kW = 240, kH = 135;

// A 2 x 2 fence board (thin box) laid flat 1.2 above the ground: model x-y
// (the cut-out plane) becomes world x-z, so the holes face the light.
Scene fence_scene(glm::vec3 light) {
  Scene s = testing::ground_scene();
  testing::add_box(s, {2.2f, 0.3f, -1.6f},
                   glm::vec3(0.5f));  // a closed caster: volumes and the capture
  Mesh fence = make_box("fence", {2.0f, 2.0f, 0.05f});
  fence.alpha_tested = true;
  s.meshes.push_back(std::move(fence));
  s.add_instance(static_cast<std::uint32_t>(s.meshes.size() - 1),
                 glm::translate(glm::mat4(1.0f), glm::vec3(0.0f, 1.2f, -0.5f)) *
                     glm::rotate(glm::mat4(1.0f), glm::radians(-90.0f), glm::vec3(1, 0, 0)),
                 Material{glm::vec3(0.6f, 0.5f, 0.3f), glm::vec3(0.1f), 8.0f});
  assign_primitive_ids(s);
  testing::add_point_light(s, light);
  return s;
}

struct FenceCheck {
  long compared = 0, agree = 0, shadowed = 0;
  long footprint = 0;                                // ground pixels an opaque board would shadow
  long lit_in_footprint = 0;                         // of those, lit in GL
  long footprint_compared = 0, footprint_agree = 0;  // compared pixels inside the footprint
  double fraction() const { return compared == 0 ? 0.0 : double(agree) / double(compared); }
};

ShadowOracleImage oracle_for(const Scene& scene, const std::vector<Mesh>& meshes,
                             const config::Config& c, const StencilCapture& cap) {
  const ShadowCasters casters(meshes, scene.instances);
  const ViewSetup setup = tile_view_setup(c, config::TileId{0}, config::Eye::kCenter);
  const ShadowLight light = ShadowLight::point(glm::dvec3(scene.lights.at(0).position));
  return raycast_shadows(cap.depth, cap.width, cap.height, glm::dmat4(setup.view),
                         glm::dmat4(setup.projection), {light}, casters, {}, &cap.ids);
}

bool near_edge(const ShadowOracleImage& o, int x, int y) {
  for (int dy = -2; dy <= 2; ++dy)
    for (int dx = -2; dx <= 2; ++dx) {
      const int nx = x + dx, ny = y + dy;
      if (nx < 0 || ny < 0 || nx >= o.width || ny >= o.height) continue;
      if (o.lights[0].edge[std::size_t(ny) * std::size_t(o.width) + std::size_t(nx)]) return true;
    }
  return false;
}

FenceCheck check_fence(const Scene& scene, const config::Config& c, const Image& color,
                       const StencilCapture& cap) {
  const ShadowOracleImage oracle = oracle_for(scene, scene.meshes, c, cap);
  std::vector<Mesh> opaque = scene.meshes;
  for (Mesh& m : opaque) m.alpha_tested = false;
  const ShadowOracleImage solid = oracle_for(scene, opaque, c, cap);
  const std::uint32_t ground_first = scene.instances[0].first_primitive_id;
  const int ambient =
      int(std::lround(scene.ambient.r * scene.instances[0].material.diffuse.r * 255.0f));
  FenceCheck g;
  for (int y = 0; y < cap.height; ++y)
    for (int x = 0; x < cap.width; ++x) {
      const std::size_t i = std::size_t(y) * std::size_t(cap.width) + std::size_t(x);
      if (cap.ids[i] < ground_first || cap.ids[i] > ground_first + 1 || !oracle.surface[i])
        continue;
      const bool gl_dark = color.at(x, y).r < ambient + 12;
      // The footprint counts every ground pixel an opaque board would shadow
      // (off that shadow's edges): the holes' lit spots are small, and
      // dropping their edge bands would hide most of them.
      if (solid.lights[0].in_shadow[i] && !near_edge(solid, x, y)) {
        ++g.footprint;
        g.lit_in_footprint += gl_dark ? 0 : 1;
      }
      if (near_edge(oracle, x, y)) continue;
      ++g.compared;
      g.shadowed += oracle.lights[0].in_shadow[i];
      const bool same = gl_dark == (oracle.lights[0].in_shadow[i] != 0);
      g.agree += same ? 1 : 0;
      if (solid.lights[0].in_shadow[i]) {
        ++g.footprint_compared;
        g.footprint_agree += same ? 1 : 0;
      }
    }
  std::printf(
      "fence ground: %ld compared, %ld shadowed, agreement %.4f; footprint %ld, lit %ld; "
      "footprint compared %ld, agree %ld\n",
      g.compared, g.shadowed, g.fraction(), g.footprint, g.lit_in_footprint, g.footprint_compared,
      g.footprint_agree);
  return g;
}

void expect_fence_shadow(glm::vec3 light) {
  const config::Config c = testing::look_at_config({0, 4, 5}, {0.3, 0, -0.5}, 75, kW, kH);
  StencilOptions o;
  o.capture = true;
  testing::StencilRig rig = testing::make_rig(c, fence_scene(light), o);
  ASSERT_TRUE(rig.renderer);
  const Scene& scene = rig.renderer->scene();
  EXPECT_EQ(rig.pipeline->caster_path(scene.instances.size() - 1), CasterPath::kShadowMap);
  Result<FrameTiming> t = rig.renderer->render(0.0);
  ASSERT_TRUE(t.ok()) << t.error().to_string();
  rig.renderer->swap();
  const Image color = rig.renderer->read_front(0);
  const std::vector<StencilCapture> captures = rig.pipeline->take_captures();
  const StencilCapture* cap = testing::find_capture(captures, 0);
  ASSERT_TRUE(cap);
  const FenceCheck g = check_fence(scene, c, color, *cap);
  EXPECT_GT(g.compared, kW * kH / 4);
  EXPECT_GE(g.fraction(), 0.99);
  // Most ground is far from the board; the bar also holds inside its footprint,
  // where both the bars' shadow and the holes' light are.
  EXPECT_GT(g.shadowed, 150);
  EXPECT_GT(g.footprint_compared, 300);
  EXPECT_GE(double(g.footprint_agree), 0.99 * double(g.footprint_compared));
  // Holes are duty^2 = 36 % of the board: an opaque board would leave none lit.
  EXPECT_GT(g.footprint, 400);
  EXPECT_GT(g.lit_in_footprint, g.footprint / 8);
  EXPECT_LT(g.lit_in_footprint, g.footprint * 5 / 6);  // and the bars still shadow
}

TEST(GlFence, ShadowMatchesTheOracleAndHasLitSpotsWhereTheHolesAre) {
  expect_fence_shadow({0.3f, 4.0f, -2.0f});
}

TEST(GlFence, HolesStayOpenUnderASlantedLight) {
  expect_fence_shadow({2.0f, 3.2f, -1.8f});
}

TEST(GlFence, FragmentsInHolesAreDiscardedFromColourAndIds) {
  // Looking down on the board: through a hole the ground's ids show.
  const config::Config c = testing::look_at_config({0, 5, 0.3}, {0, 0, -0.5}, 60, 160, 160);
  StencilOptions o;
  o.capture = true;
  testing::StencilRig rig = testing::make_rig(c, fence_scene({0.4f, 3.6f, -0.2f}), o);
  ASSERT_TRUE(rig.renderer);
  ASSERT_TRUE(rig.renderer->render(0.0).ok());
  const std::vector<StencilCapture> captures = rig.pipeline->take_captures();
  const StencilCapture* cap = testing::find_capture(captures, 0);
  ASSERT_TRUE(cap);
  const Scene& scene = rig.renderer->scene();
  const std::uint32_t ground_first = scene.instances[0].first_primitive_id;
  const std::uint32_t fence_first = scene.instances.back().first_primitive_id;
  const ViewSetup setup = tile_view_setup(c, config::TileId{0}, config::Eye::kCenter);
  const glm::dmat4 inv_vp = glm::inverse(glm::dmat4(setup.projection) * glm::dmat4(setup.view));
  const glm::dmat4 inv_model = glm::inverse(glm::dmat4(scene.instances.back().model));
  long checked = 0, through = 0, wrong = 0;
  for (int y = 0; y < cap->height; ++y)
    for (int x = 0; x < cap->width; ++x) {
      // Where this pixel's centre ray meets the board's top face (world y = 1.225).
      const double xn = 2.0 * (x + 0.5) / cap->width - 1.0,
                   yn = 1.0 - 2.0 * (y + 0.5) / cap->height;
      glm::dvec4 a = inv_vp * glm::dvec4(xn, yn, -1.0, 1.0),
                 b = inv_vp * glm::dvec4(xn, yn, 0.5, 1.0);
      const glm::dvec3 p0 = glm::dvec3(a) / a.w, p1 = glm::dvec3(b) / b.w;
      const double s = (1.225 - p0.y) / (p1.y - p0.y);
      const glm::dvec3 m = glm::dvec3(inv_model * glm::dvec4(p0 + s * (p1 - p0), 1.0));
      if (std::abs(m.x) > 0.95 || std::abs(m.y) > 0.95) continue;
      const double fx = m.x * kFenceCellsPerUnit - std::floor(m.x * kFenceCellsPerUnit);
      const double fy = m.y * kFenceCellsPerUnit - std::floor(m.y * kFenceCellsPerUnit);
      const double margin = 0.05;
      if (std::abs(fx - kFenceHoleDuty) < margin || fx < margin || fx > 1 - margin ||
          std::abs(fy - kFenceHoleDuty) < margin || fy < margin || fy > 1 - margin)
        continue;  // too close to a hole's border to call
      const std::uint32_t id = cap->ids[std::size_t(y) * std::size_t(cap->width) + std::size_t(x)];
      const bool sees_fence = id >= fence_first;
      const bool sees_ground = id == ground_first || id == ground_first + 1;
      ++checked;
      through += sees_ground ? 1 : 0;
      wrong += (fence_hole(m) ? !sees_ground : !sees_fence) ? 1 : 0;
    }
  std::printf("fence from above: %ld checked, %ld through holes, %ld wrong\n", checked, through,
              wrong);
  EXPECT_GT(checked, 2000);
  EXPECT_GT(through, checked / 5);
  EXPECT_LT(through, checked * 4 / 5);
  EXPECT_EQ(wrong, 0);
}

}  // namespace
}  // namespace wallsync::render
