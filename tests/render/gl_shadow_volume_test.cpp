// Stencil shadow volumes against the ray-cast oracle.
//
// Each case renders one tile with the stencil pipeline, reads depth and
// stencil back right after a light's volume pass (the pipeline's capture),
// and compares "stencil count != 0" with the oracle's in-shadow mask, pixel
// by pixel, on surface pixels away from the oracle's shadow edges (there one
// pixel of rasterization difference flips the answer). The bar is 99.5 %.
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

#include "render/primitives.h"
#include "render/view_setup.h"
#include "tests/render/stencil_test_util.h"

namespace wallsync::render {
namespace {

using testing::MaskAgreement;

constexpr double kAgreement = 0.995;
constexpr std::uint32_t kW = 160, kH = 90;

struct Frame {
  std::vector<StencilCapture> captures;
  std::vector<LightPassRecord> records;
  FrameTiming timing;
};

Frame render(testing::StencilRig& rig, double t = 0.0) {
  Frame f;
  Result<FrameTiming> timing = rig.renderer->render(t);
  EXPECT_TRUE(timing.ok()) << (timing.ok() ? "" : timing.error().to_string());
  if (timing.ok()) f.timing = *timing;
  f.captures = rig.pipeline->take_captures();
  f.records = rig.pipeline->take_records();
  return f;
}

MaskAgreement agreement(const testing::StencilRig& rig, const config::Config& c,
                        const StencilCapture& cap, const char* label) {
  const ViewSetup setup = tile_view_setup(c, config::TileId{0}, config::Eye::kCenter);
  const MaskAgreement a = testing::compare_with_oracle(cap, *rig.pipeline, rig.renderer->scene(),
                                                       0.0, setup.view, setup.projection);
  std::printf(
      "%s: light %zu %s: %ld surface, %ld edge, %ld compared, %ld shadowed, agreement %.4f"
      " (stencil only %ld, oracle only %ld, on casters %ld)\n",
      label, cap.light, cap.method == VolumeMethod::kZFail ? "z-fail" : "z-pass", a.surface,
      a.edges, a.compared, a.shadowed, a.fraction(), a.gl_only, a.oracle_only,
      a.disagree_on_casters);
  return a;
}

StencilOptions capturing(VolumeChoice method = VolumeChoice::kAuto) {
  StencilOptions o;
  o.capture = true;
  o.volume_method = method;
  return o;
}

// Three closed casters on a ground plane, lit from above and to the side.
Scene courtyard_like() {
  Scene s = testing::ground_scene();
  testing::add_box(s, {0.0f, 0.5f, 0.0f}, glm::vec3(1.0f));
  testing::add_sphere(s, {-1.6f, 0.8f, 0.6f}, 0.5f);
  testing::add_box(s, {1.5f, 1.2f, -0.6f}, {0.4f, 0.2f, 1.2f});
  testing::add_point_light(s, {2.5f, 3.5f, 2.0f});
  return s;
}

// Checks a non-vacuous comparison: enough pixels, shadow and light both present.
void expect_agrees(const MaskAgreement& a) {
  EXPECT_GT(a.compared, long(kW * kH) / 4);
  EXPECT_GT(a.shadowed, a.compared / 100);
  EXPECT_LT(a.shadowed, a.compared);
  EXPECT_GE(a.fraction(), kAgreement);
}

TEST(GlShadowVolume, CameraOutsideAllVolumesUsesZPassAndMatchesTheOracle) {
  const config::Config c = testing::look_at_config({0, 3, 6}, {0, 0.3, 0}, 70, kW, kH);
  for (const VolumeChoice m : {VolumeChoice::kAuto, VolumeChoice::kZFail}) {
    testing::StencilRig rig = testing::make_rig(c, courtyard_like(), capturing(m));
    ASSERT_TRUE(rig.renderer);
    const Frame f = render(rig);
    const StencilCapture* cap = testing::find_capture(f.captures, 0);
    ASSERT_TRUE(cap);
    // The safety test proves z-pass safe here: the near plane is far from every volume.
    EXPECT_EQ(cap->method, m == VolumeChoice::kAuto ? VolumeMethod::kZPass : VolumeMethod::kZFail);
    expect_agrees(agreement(rig, c, *cap, "outside"));
  }
}

// A roof over the camera: the eye is inside the roof's shadow volume.
Scene under_a_roof() {
  Scene s = testing::ground_scene();
  testing::add_box(s, {0.0f, 3.0f, 0.0f}, {4.0f, 0.2f, 4.0f});
  testing::add_box(s, {0.8f, 0.4f, -3.0f}, glm::vec3(0.8f));
  testing::add_point_light(s, {0.0f, 8.0f, 0.0f});
  return s;
}

TEST(GlShadowVolume, CameraInsideAVolumeZFailAgreesWhileZPassDoesNot) {
  const config::Config c = testing::look_at_config({0, 1.5, 1}, {0, 0, -3}, 80, kW, kH);
  testing::StencilRig zfail = testing::make_rig(c, under_a_roof(), capturing());
  testing::StencilRig zpass = testing::make_rig(c, under_a_roof(), capturing(VolumeChoice::kZPass));
  ASSERT_TRUE(zfail.renderer && zpass.renderer);
  const Frame a = render(zfail), b = render(zpass);
  const StencilCapture* fail_cap = testing::find_capture(a.captures, 0);
  const StencilCapture* pass_cap = testing::find_capture(b.captures, 0);
  ASSERT_TRUE(fail_cap && pass_cap);
  EXPECT_EQ(fail_cap->method, VolumeMethod::kZFail);  // the safety test refuses z-pass
  // The record of this tile and light: the method, and the volume pass's
  // samples passed (occlusion query) next to the pixels the light shaded.
  ASSERT_EQ(a.records.size(), 1u);
  EXPECT_EQ(a.records[0].view, "t");
  EXPECT_TRUE(a.records[0].volume_pass);
  EXPECT_EQ(a.records[0].method, VolumeMethod::kZFail);
  EXPECT_GT(a.records[0].volume_samples, 0u);
  EXPECT_GT(a.records[0].lit_samples, 0u);
  EXPECT_LT(a.records[0].lit_samples, std::uint64_t{kW} * kH);  // the roof's shadow is not lit
  expect_agrees(agreement(zfail, c, *fail_cap, "inside"));
  const MaskAgreement wrong = agreement(zpass, c, *pass_cap, "inside, forced z-pass");
  EXPECT_LT(wrong.fraction(), 0.8);  // z-pass counts from the eye, which starts inside: inverted
}

TEST(GlShadowVolume, NearPlaneCuttingAVolumeBoundaryStillMatches) {
  // The roof's side face reaches y = 1.5 at x = 2 + 1.5 * 2 / 5 = 2.6: the eye sits on it.
  const config::Config c = testing::look_at_config({2.6, 1.5, 1}, {2.6, 0, -3}, 80, kW, kH);
  testing::StencilRig rig = testing::make_rig(c, under_a_roof(), capturing());
  ASSERT_TRUE(rig.renderer);
  const Frame f = render(rig);
  const StencilCapture* cap = testing::find_capture(f.captures, 0);
  ASSERT_TRUE(cap);
  EXPECT_EQ(cap->method, VolumeMethod::kZFail);
  expect_agrees(agreement(rig, c, *cap, "near plane cut"));
}

constexpr float kTorusTilt = 1.2f;   // radians about x
constexpr float kLightLift = 0.05f;  // the light 5 cm off the ring's centre: inside its box

TEST(GlShadowVolume, LightInsideAnOccludersBoundingBox) {
  // The light floats in the hole of a torus: inside its box, outside the solid.
  Scene s = testing::ground_scene();
  s.meshes.push_back(make_torus("ring", 0.8f, 0.2f, 32, 16));
  s.add_instance(static_cast<std::uint32_t>(s.meshes.size() - 1),
                 glm::translate(glm::mat4(1.0f), glm::vec3(0.0f, 2.0f, 0.0f)) *
                     glm::rotate(glm::mat4(1.0f), kTorusTilt, glm::vec3(1, 0, 0)),
                 Material{});
  assign_primitive_ids(s);
  testing::add_point_light(s, {0.0f, 2.0f + kLightLift, 0.0f});
  // Twice the pixels: the attached-shadow terminator on the tube is a fixed
  // one-pixel band where the facet classification and the rays may differ.
  const config::Config c = testing::look_at_config({0, 4, 5}, {0, 0.5, 0}, 80, 2 * kW, 2 * kH);
  testing::StencilRig rig = testing::make_rig(c, std::move(s), capturing());
  ASSERT_TRUE(rig.renderer);
  const Frame f = render(rig);
  const StencilCapture* cap = testing::find_capture(f.captures, 0);
  ASSERT_TRUE(cap);
  expect_agrees(agreement(rig, c, *cap, "light in bbox"));
}

TEST(GlShadowVolume, GrazingLightCastsLongShadowsThatMatch) {
  Scene s = courtyard_like();
  s.lights.clear();
  testing::add_directional_light(s, {1.0f, -0.12f, 0.3f});
  const config::Config c = testing::look_at_config({0, 5, 6}, {1.5, 0, -1}, 80, 2 * kW, 2 * kH);
  testing::StencilRig rig = testing::make_rig(c, std::move(s), capturing());
  ASSERT_TRUE(rig.renderer);
  const Frame f = render(rig);
  const StencilCapture* cap = testing::find_capture(f.captures, 0);
  ASSERT_TRUE(cap);
  expect_agrees(agreement(rig, c, *cap, "grazing"));
}

TEST(GlShadowVolume, DirectionalLightMatches) {
  Scene s = courtyard_like();
  s.lights.clear();
  testing::add_directional_light(s, {-0.4f, -1.0f, -0.3f});
  const config::Config c = testing::look_at_config({0, 3, 6}, {0, 0.3, 0}, 70, kW, kH);
  for (const VolumeChoice m : {VolumeChoice::kAuto, VolumeChoice::kZFail}) {
    testing::StencilRig rig = testing::make_rig(c, s, capturing(m));
    ASSERT_TRUE(rig.renderer);
    const Frame f = render(rig);
    const StencilCapture* cap = testing::find_capture(f.captures, 0);
    ASSERT_TRUE(cap);
    expect_agrees(agreement(rig, c, *cap, "directional"));
  }
}

TEST(GlShadowVolume, ThreeHundredOverlappingVolumesWrapAroundCorrectly) {
  // 300 thin plates stacked above the view, lit straight down: every ground
  // pixel under them is inside 300 volumes (300 mod 256 = 44, not zero), and
  // lit pixels beside them see up to 300 entries and exits behind the ground.
  Scene s = testing::ground_scene();
  for (int i = 0; i < 300; ++i)
    testing::add_box(s, {0.3f, 3.0f + 0.01f * static_cast<float>(i), -0.5f}, {1.2f, 0.004f, 1.2f});
  testing::add_directional_light(s, {0.05f, -1.0f, 0.02f});
  const config::Config c = testing::look_at_config({0, 2.5, 3}, {0, 0, -0.5}, 70, kW, kH);
  for (const VolumeChoice m : {VolumeChoice::kZFail, VolumeChoice::kZPass}) {
    testing::StencilRig rig = testing::make_rig(c, s, capturing(m));
    ASSERT_TRUE(rig.renderer);
    const Frame f = render(rig);
    const StencilCapture* cap = testing::find_capture(f.captures, 0);
    ASSERT_TRUE(cap);
    expect_agrees(agreement(rig, c, *cap, "300 volumes"));
  }
}

TEST(GlShadowVolume, TwoAndThreeLightsEachMatchTheirOracle) {
  for (int lights = 2; lights <= 3; ++lights) {
    Scene s = courtyard_like();
    testing::add_point_light(s, {-3.0f, 5.0f, 2.0f}, 0.5f);
    if (lights == 3) testing::add_directional_light(s, {0.3f, -1.0f, -0.5f}, 0.4f);
    const config::Config c = testing::look_at_config({0, 3, 6}, {0, 0.3, 0}, 70, kW, kH);
    testing::StencilRig rig = testing::make_rig(c, std::move(s), capturing());
    ASSERT_TRUE(rig.renderer);
    const Frame f = render(rig);
    ASSERT_EQ(f.captures.size(), static_cast<std::size_t>(lights));
    for (int l = 0; l < lights; ++l) {
      const StencilCapture* cap = testing::find_capture(f.captures, static_cast<std::size_t>(l));
      ASSERT_TRUE(cap);
      expect_agrees(agreement(rig, c, *cap, lights == 2 ? "two lights" : "three lights"));
    }
    // Passes in the classic order: ambient, then per light volume then lit.
    const std::vector<std::string>& p = f.timing.views.at(0).passes;
    ASSERT_GE(p.size(), static_cast<std::size_t>(2 + 2 * lights));
    EXPECT_EQ(p[0], "clear");
    EXPECT_EQ(p[1], "ambient");
    for (int l = 0; l < lights; ++l) {
      EXPECT_EQ(p[static_cast<std::size_t>(2 + 2 * l)], "shadow_volume." + std::to_string(l));
      EXPECT_EQ(p[static_cast<std::size_t>(3 + 2 * l)], "lit." + std::to_string(l));
    }
  }
}

TEST(GlShadowVolume, HugeAndTinySceneScalesMatch) {
  for (const float scale : {1e5f, 1e-3f}) {
    Scene s = courtyard_like();
    scale_scene(s, scale);
    config::Config c = testing::look_at_config(glm::dvec3(0, 3, 6) * double(scale),
                                               glm::dvec3(0, 0.3, 0) * double(scale), 70, kW, kH);
    // look_at_config put the screen 1 m ahead; at these scales put it at the scaled distance.
    for (config::TileConfig& t : c.wall.tiles) {
      t.pa = c.viewer.eye_m + (t.pa - c.viewer.eye_m) * double(scale);
      t.pb = c.viewer.eye_m + (t.pb - c.viewer.eye_m) * double(scale);
      t.pc = c.viewer.eye_m + (t.pc - c.viewer.eye_m) * double(scale);
    }
    c.viewer.near_m *= double(scale);
    c.viewer.far_m *= double(scale);
    testing::StencilRig rig = testing::make_rig(c, std::move(s), capturing());
    ASSERT_TRUE(rig.renderer);
    const Frame f = render(rig);
    const StencilCapture* cap = testing::find_capture(f.captures, 0);
    ASSERT_TRUE(cap);
    expect_agrees(agreement(rig, c, *cap, scale > 1 ? "scale 1e5" : "scale 1e-3"));
  }
}

TEST(GlShadowVolume, OnePixelWideTallTileMatches) {
  const config::Config c = testing::look_at_config({-0.9, 3, 6}, {-0.9, 0.3, 0}, 0.02, 1, 4096);
  testing::StencilRig rig = testing::make_rig(c, courtyard_like(), capturing());
  ASSERT_TRUE(rig.renderer);
  const Frame f = render(rig);
  const StencilCapture* cap = testing::find_capture(f.captures, 0);
  ASSERT_TRUE(cap);
  ASSERT_EQ(cap->width, 1);
  ASSERT_EQ(cap->height, 4096);
  const MaskAgreement a = agreement(rig, c, *cap, "1x4096");
  EXPECT_GT(a.compared, 2000);
  EXPECT_GT(a.shadowed, 50);
  EXPECT_GE(a.fraction(), kAgreement);
}

}  // namespace
}  // namespace wallsync::render
