// Pass culling of the stencil pipeline, asserted from the renderer's records
// (the passes each view ran), as a node reports them.
#include <algorithm>
#include <string>

#include <gtest/gtest.h>

#include "render/builtin_scene.h"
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

}  // namespace
}  // namespace wallsync::render
