// Pass culling of the stencil pipeline, asserted from the renderer's records
// (the passes each view ran), as a node reports them.
#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "render/builtin_scene.h"
#include "render/image.h"
#include "render/shading_pass.h"
#include "tests/render/stencil_test_util.h"
#include "tests/render/test_configs.h"

namespace wallsync::render {
namespace {

bool ran(const ViewRecord& v, const std::string& prefix) {
  return std::any_of(v.passes.begin(), v.passes.end(),
                     [&](const std::string& p) { return p.rfind(prefix, 0) == 0; });
}

Scene courtyard() {
  Result<Scene> s = make_builtin_scene("courtyard");
  if (!s) std::abort();
  return std::move(s).value();
}

FrameTiming render(testing::StencilRig& rig) {
  Result<FrameTiming> t = rig.renderer->render(0.0);
  EXPECT_TRUE(t.ok()) << (t.ok() ? "" : t.error().to_string());
  return t.ok() ? *t : FrameTiming{};
}

TEST(GlPassCulling, ASceneWithoutLightsRunsNoVolumeOrLitPass) {
  Scene s = courtyard();
  s.lights.clear();
  testing::StencilRig rig =
      testing::make_rig(testing::load_example("local-2x2.toml", 96, 54), std::move(s));
  ASSERT_TRUE(rig.renderer);
  const FrameTiming t = render(rig);
  ASSERT_EQ(t.views.size(), 4u);
  for (const ViewRecord& v : t.views) {
    EXPECT_TRUE(ran(v, "ambient")) << v.view;
    EXPECT_FALSE(ran(v, "shadow_volume")) << v.view;
    EXPECT_FALSE(ran(v, "shadow_map")) << v.view;
    EXPECT_FALSE(ran(v, "lit")) << v.view;
  }
}

TEST(GlPassCulling, ALightThatCastsNoShadowsRunsOnlyItsLitPass) {
  Scene s = courtyard();
  for (Light& l : s.lights) l.casts_shadows = false;
  testing::StencilRig rig =
      testing::make_rig(testing::load_example("local-2x2.toml", 96, 54), std::move(s));
  ASSERT_TRUE(rig.renderer);
  for (const ViewRecord& v : render(rig).views) {
    EXPECT_FALSE(ran(v, "shadow_volume")) << v.view;
    EXPECT_FALSE(ran(v, "shadow_map")) << v.view;
    EXPECT_TRUE(ran(v, "lit.0")) << v.view;
  }
}

TEST(GlPassCulling, ATileThatDoesNotSeeTheMirrorRunsNoMirrorPass) {
  // The courtyard mirror stands left of the wall (x = -2.2 m): only the left column sees it.
  testing::StencilRig rig =
      testing::make_rig(testing::load_example("local-2x2.toml", 96, 54), courtyard());
  ASSERT_TRUE(rig.renderer);
  int with = 0, without = 0, with_map = 0;
  for (const ViewRecord& v : render(rig).views) {
    const bool left = v.view.back() == '0';
    EXPECT_EQ(ran(v, "mirrors"), left) << v.view;
    (ran(v, "mirrors") ? with : without)++;
    EXPECT_TRUE(ran(v, "shadow_volume.0"))
        << v.view;                       // the closed occluders' shadows reach every tile
    with_map += ran(v, "shadow_map.0");  // the open ground plane casts through the map
  }
  // Only tiles that see below the horizon can see the ground's (downward) shadow region.
  EXPECT_GT(with_map, 0);
  EXPECT_LT(with_map, 4);
  EXPECT_EQ(with, 2);
  EXPECT_EQ(without, 2);
}

TEST(GlPassCulling, ALightWhoseShadowsMissTheTileSkipsItsVolumePass) {
  // A screen looking up at the sky: no caster's shadow can reach that frustum.
  const config::Config c = testing::look_at_config({0, 1.5, 0}, {0, 11.5, 0.5}, 60, 64, 36);
  Scene s = testing::ground_scene();
  testing::add_box(s, {0.0f, 0.5f, -2.0f}, glm::vec3(1.0f));
  testing::add_point_light(s, {0.0f, 6.0f, 0.0f});
  testing::StencilRig rig = testing::make_rig(c, std::move(s));
  ASSERT_TRUE(rig.renderer);
  const FrameTiming t = render(rig);
  ASSERT_EQ(t.views.size(), 1u);
  EXPECT_FALSE(ran(t.views[0], "shadow_volume.0"));
  EXPECT_TRUE(ran(t.views[0], "lit.0"));

  // Looking down at the box, the same light's volume pass runs.
  const config::Config down = testing::look_at_config({0, 3, 3}, {0, 0, -2}, 60, 64, 36);
  Scene s2 = testing::ground_scene();
  testing::add_box(s2, {0.0f, 0.5f, -2.0f}, glm::vec3(1.0f));
  testing::add_point_light(s2, {0.0f, 6.0f, 0.0f});
  testing::StencilRig rig2 = testing::make_rig(down, std::move(s2));
  ASSERT_TRUE(rig2.renderer);
  EXPECT_TRUE(ran(render(rig2).views.at(0), "shadow_volume.0"));
}

TEST(GlPassCulling, MonoRendersOneEyePerTileAndForcingRunsEveryPass) {
  const config::Config c = testing::load_example("local-2x2.toml", 96, 54);
  ASSERT_NE(c.display.stereo, config::StereoMode::kQuad);
  StencilOptions forced;
  forced.force_all_passes = true;
  testing::StencilRig culled = testing::make_rig(c, courtyard());
  testing::StencilRig all = testing::make_rig(c, courtyard(), forced);
  ASSERT_TRUE(culled.renderer && all.renderer);
  const FrameTiming a = render(culled), b = render(all);
  ASSERT_EQ(a.views.size(), 4u);
  for (const ViewRecord& v : a.views) EXPECT_EQ(v.eye, 0);
  std::size_t passes_culled = 0, passes_all = 0;
  for (const ViewRecord& v : a.views) passes_culled += v.passes.size();
  for (const ViewRecord& v : b.views) {
    passes_all += v.passes.size();
    EXPECT_TRUE(ran(v, "mirrors")) << v.view;
  }
  EXPECT_LT(passes_culled, passes_all);
}

// The view of tests/render/gl_mirror_test.cpp: a box and a sphere before a
// mirror at z = -3, a box behind it, and a light above the viewer.
config::Config mirror_view() {
  return testing::look_at_config({0.3, 1.8, 2.5}, {0, 0.8, -3}, 75, 160, 90);
}

Scene mirror_scene(glm::vec3 center, glm::vec3 normal, int depth) {
  Scene s = testing::ground_scene();
  testing::add_box(s, {0.6f, 0.5f, -1.5f}, glm::vec3(0.8f));
  testing::add_sphere(s, {-0.8f, 0.6f, -1.0f}, 0.4f);
  testing::add_box(s, {0.0f, 1.2f, -3.8f}, glm::vec3(1.0f));
  testing::add_point_light(s, {1.5f, 4.0f, 0.5f});
  s.mirrors.push_back(Mirror{center, normal, {0.0f, 1.0f, 0.0f}, 4.0f, 2.4f});
  s.mirror_depth = depth;
  assign_primitive_ids(s);
  return s;
}

struct Shot {
  FrameTiming timing;
  Image color;
  std::vector<std::uint32_t> ids;
  std::vector<StencilCapture> captures;
  std::vector<LightPassRecord> lights;
};

Shot shoot(testing::StencilRig& rig) {
  Shot s;
  s.timing = render(rig);
  s.lights = rig.pipeline->take_records();
  rig.renderer->swap();
  s.color = rig.renderer->read_front(0);
  s.ids = rig.renderer->read_front_ids(0);
  s.captures = rig.pipeline->take_captures();
  return s;
}

// The rig's graph with `pass` planned whatever its `needed` says: the plan
// as it was before that pass learnt to stay out.
void always_plan(testing::StencilRig& rig, const std::string& pass) {
  const PassGraph declared = rig.pipeline->graph();
  PassGraph g;
  for (PassDecl d : declared.passes()) {
    if (d.name == pass) d.needed = {};
    g.add(std::move(d));
  }
  rig.renderer->pass_graph() = std::move(g);
}

TEST(GlPassCulling, AMirrorSeenFromBehindOrEdgeOnRunsNoMirrorPassAndChangesNoPixel) {
  StencilOptions capturing;
  capturing.capture = true;
  StencilOptions forced = capturing;
  forced.force_all_passes = true;
  // Facing away from the viewer; then edge-on, its plane through the eye (x = 0.3).
  using Placement = std::pair<glm::vec3, glm::vec3>;  // centre, normal
  for (const auto& [center, normal] : {Placement{{0.0f, 1.2f, -3.0f}, {0, 0, -1}},
                                       Placement{{0.3f, 1.2f, -3.0f}, {1, 0, 0}}}) {
    const std::string what = normal.z < 0 ? "behind" : "edge-on";
    const Scene scene = mirror_scene(center, normal, 1);
    testing::StencilRig culled = testing::make_rig(mirror_view(), scene, capturing);
    testing::StencilRig planned = testing::make_rig(mirror_view(), scene, capturing);
    testing::StencilRig all = testing::make_rig(mirror_view(), scene, forced);
    ASSERT_TRUE(culled.renderer && planned.renderer && all.renderer);
    always_plan(planned, "mirrors");
    const Shot a = shoot(culled), b = shoot(planned), c = shoot(all);
    EXPECT_FALSE(ran(a.timing.views.at(0), "mirrors")) << what;
    EXPECT_TRUE(ran(b.timing.views.at(0), "mirrors")) << what;
    EXPECT_TRUE(ran(c.timing.views.at(0), "mirrors")) << what;  // forcing still forces it
    EXPECT_EQ(a.color.rgba, b.color.rgba) << what;
    EXPECT_EQ(a.ids, b.ids) << what;
    // Nothing is reflected, so the shadow counts may use all eight stencil bits.
    const StencilCapture* direct = testing::find_capture(a.captures, 0, 0);
    ASSERT_TRUE(direct);
    EXPECT_EQ(direct->count_mask, 0xFFu) << what;
    for (const StencilCapture& k : c.captures) EXPECT_EQ(k.mirror_level, 0) << what;
  }
}

TEST(GlPassCulling, WithoutReflectionsAMirrorSeenFromBehindIsStillDrawnAsASurface) {
  // mirror_depth 0: the mirrors pass draws plain surfaces, a mirror's back too.
  const Scene scene = mirror_scene({0.0f, 1.2f, -3.0f}, {0, 0, -1}, 0);
  const std::uint32_t first = mirror_first_primitive_id(scene, 0);
  testing::StencilRig rig = testing::make_rig(mirror_view(), scene);
  ASSERT_TRUE(rig.renderer);
  const Shot s = shoot(rig);
  EXPECT_TRUE(ran(s.timing.views.at(0), "mirrors"));
  const long mirror_pixels = std::count_if(s.ids.begin(), s.ids.end(), [&](std::uint32_t id) {
    return id == first || id == first + 1;
  });
  EXPECT_GT(mirror_pixels, 1000);
}

TEST(GlPassCulling, WithReflectionsAMirrorSeenFromBehindIsDrawnAsWithout) {
  // mirror_depth 1, seen from behind: nothing to reflect, so the mirrors pass
  // stays out, but the back is still an opaque surface hiding the box beyond it,
  // with its ids, as in the mirror_depth 0 rendering of the same view.
  const Scene reflecting = mirror_scene({0.0f, 1.2f, -3.0f}, {0, 0, -1}, 1);
  const Scene plain = mirror_scene({0.0f, 1.2f, -3.0f}, {0, 0, -1}, 0);
  Scene open = reflecting;
  open.mirrors.clear();
  testing::StencilRig a = testing::make_rig(mirror_view(), reflecting);
  testing::StencilRig b = testing::make_rig(mirror_view(), plain);
  testing::StencilRig c = testing::make_rig(mirror_view(), open);
  ASSERT_TRUE(a.renderer && b.renderer && c.renderer);
  const Shot with = shoot(a), without = shoot(b), none = shoot(c);
  EXPECT_FALSE(ran(with.timing.views.at(0), "mirrors"));
  EXPECT_TRUE(ran(with.timing.views.at(0), "mirror_backs"));

  const MeshInstance& beyond = reflecting.instances.at(3);  // the box at z = -3.8
  const std::uint32_t box_first = beyond.first_primitive_id;
  const auto box_last = box_first + static_cast<std::uint32_t>(
                                        reflecting.meshes.at(beyond.mesh).indices.size() / 3);
  const std::uint32_t mirror_first = mirror_first_primitive_id(reflecting, 0);
  const auto count = [](const std::vector<std::uint32_t>& ids, std::uint32_t lo, std::uint32_t hi) {
    return std::count_if(ids.begin(), ids.end(),
                         [&](std::uint32_t id) { return id >= lo && id < hi; });
  };
  EXPECT_GT(count(none.ids, box_first, box_last), 100);  // visible without the mirror
  EXPECT_EQ(count(with.ids, box_first, box_last), 0);    // the mirror covers all of it
  EXPECT_GT(count(with.ids, mirror_first, mirror_first + 2), 1000);
  EXPECT_EQ(with.ids, without.ids);

  ASSERT_EQ(with.color.width, without.color.width);
  ASSERT_EQ(with.color.height, without.color.height);
  long differing = 0;
  for (int y = 0; y < with.color.height; ++y)
    for (int x = 0; x < with.color.width; ++x)
      differing += channel_difference(with.color.at(x, y), without.color.at(x, y)) > 2;
  EXPECT_EQ(differing, 0);
}

TEST(GlPassCulling, ADarkLightRunsNoShadowOrLitPassAndChangesNoPixel) {
  // A mirror in view (the reflected world's lights too), the open ground
  // casting through the shadow map and the box through volumes.
  const auto scene = [](bool with_dark) {
    Scene s = mirror_scene({0.0f, 1.2f, -3.0f}, {0, 0, 1}, 1);
    s.instances[0].casts_shadows = true;
    if (!with_dark) return s;
    testing::add_point_light(s, {-1.5f, 3.0f, 1.0f}, 0.0f);  // intensity 0
    testing::add_directional_light(s, {0.2f, -1.0f, 0.1f});
    s.lights.back().color = glm::vec3(0.0f);  // colour [0, 0, 0]
    return s;
  };
  StencilOptions forced;
  forced.force_all_passes = true;
  testing::StencilRig dark = testing::make_rig(mirror_view(), scene(true));
  testing::StencilRig plain = testing::make_rig(mirror_view(), scene(false));
  testing::StencilRig all = testing::make_rig(mirror_view(), scene(true), forced);
  ASSERT_TRUE(dark.renderer && plain.renderer && all.renderer);
  const Shot a = shoot(dark), b = shoot(plain), c = shoot(all);
  const ViewRecord& v = a.timing.views.at(0);
  EXPECT_TRUE(ran(v, "lit.0"));
  EXPECT_TRUE(ran(v, "shadow_volume.0"));
  EXPECT_TRUE(ran(v, "mirrors"));
  for (const std::string light : {"1", "2"}) {
    EXPECT_FALSE(ran(v, "shadow_map." + light)) << light;
    EXPECT_FALSE(ran(v, "shadow_volume." + light)) << light;
    EXPECT_FALSE(ran(v, "lit." + light)) << light;
    EXPECT_TRUE(ran(c.timing.views.at(0), "lit." + light)) << light;  // forcing still forces it
  }
  // Nor are they drawn in the mirror.
  bool reflected = false;
  for (const LightPassRecord& r : a.lights) {
    EXPECT_EQ(r.light, 0u) << "mirror level " << r.mirror_level;
    reflected = reflected || r.mirror_level == 1;
  }
  EXPECT_TRUE(reflected);
  EXPECT_EQ(a.color.rgba, b.color.rgba);
}

}  // namespace
}  // namespace wallsync::render
