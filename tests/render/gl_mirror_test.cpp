// Stencil-masked planar mirrors: the reflection appears only inside the
// mirror, shadows seen in the mirror are right, the stencil level bits and
// the shadow counts stay apart, recursion stops at mirror_depth, and a mirror
// seen in a reflection from behind, or from the front in the deepest one, is
// the plain surface it is in the main view.
#include <algorithm>
#include <cstdio>
#include <initializer_list>
#include <vector>

#include <gtest/gtest.h>

#include "render/primitives.h"
#include "render/shading_pass.h"
#include "render/view_setup.h"
#include "tests/render/stencil_test_util.h"

namespace wallsync::render {
namespace {

constexpr std::uint32_t kW = 160, kH = 90;

// A mirror standing at z = -3 facing +z, a box and a sphere in front of it,
// a light above the viewer: the viewer sees the objects' shadows both
// directly and in the mirror.
Scene mirror_scene(int depth) {
  Scene s = testing::ground_scene();
  testing::add_box(s, {0.6f, 0.5f, -1.5f}, glm::vec3(0.8f));
  testing::add_sphere(s, {-0.8f, 0.6f, -1.0f}, 0.4f);
  testing::add_point_light(s, {1.5f, 4.0f, 0.5f});
  s.mirrors.push_back(
      Mirror{{0.0f, 1.2f, -3.0f}, {0.0f, 0.0f, 1.0f}, {0.0f, 1.0f, 0.0f}, 4.0f, 2.4f});
  s.mirror_depth = depth;
  assign_primitive_ids(s);
  return s;
}

config::Config mirror_view(std::uint32_t scale = 1) {
  return testing::look_at_config({0.3, 1.8, 2.5}, {0, 0.8, -3}, 75, scale * kW, scale * kH);
}

struct Shot {
  FrameTiming timing;
  std::vector<StencilCapture> captures;
  Image color;
};

Shot shoot(testing::StencilRig& rig) {
  Shot s;
  Result<FrameTiming> t = rig.renderer->render(0.0);
  EXPECT_TRUE(t.ok()) << (t.ok() ? "" : t.error().to_string());
  if (t.ok()) s.timing = *t;
  rig.renderer->swap();
  s.color = rig.renderer->read_front(0);
  s.captures = rig.pipeline->take_captures();
  return s;
}

std::vector<std::uint8_t> level_region(const StencilCapture& c, int level) {
  std::vector<std::uint8_t> r(c.stencil.size());
  for (std::size_t i = 0; i < r.size(); ++i)
    r[i] = ((c.stencil[i] & kMirrorLevelMask) >> kMirrorLevelShift) ==
           static_cast<std::uint32_t>(level);
  return r;
}

TEST(GlMirror, ShadowsSeenInTheMirrorMatchTheOracle) {
  StencilOptions o;
  o.capture = true;
  // Twice the pixels: the mirror covers a fifth of the view.
  const config::Config c = mirror_view(2);
  testing::StencilRig rig = testing::make_rig(c, mirror_scene(1), o);
  ASSERT_TRUE(rig.renderer);
  const Shot s = shoot(rig);
  const ViewSetup setup = tile_view_setup(c, config::TileId{0}, config::Eye::kCenter);
  const Scene& scene = rig.renderer->scene();

  // Direct view, counted in the low six bits because a mirror is in view.
  const StencilCapture* direct = testing::find_capture(s.captures, 0, 0);
  ASSERT_TRUE(direct);
  EXPECT_EQ(direct->count_mask, kMirrorCountMask);
  const testing::MaskAgreement a = testing::compare_with_oracle(*direct, *rig.pipeline, scene, 0.0,
                                                                setup.view, setup.projection);
  std::printf("direct: %ld compared, %ld shadowed, agreement %.4f\n", a.compared, a.shadowed,
              a.fraction());
  EXPECT_GT(a.shadowed, 100);
  EXPECT_GE(a.fraction(), 0.995);

  // In the mirror: the reflected world's depth seen by the eye is the real
  // world seen through view * reflection; only level-1 pixels count.
  const StencilCapture* mirrored = testing::find_capture(s.captures, 0, 1);
  ASSERT_TRUE(mirrored);
  const std::vector<std::uint8_t> region = level_region(*mirrored, 1);
  long in_mirror = 0;
  for (std::uint8_t v : region) in_mirror += v;
  EXPECT_GT(in_mirror, long(4 * kW * kH) / 8);
  const glm::mat4 reflect = reflection_matrix(scene.mirrors[0].center, scene.mirrors[0].normal);
  const testing::MaskAgreement m = testing::compare_with_oracle(
      *mirrored, *rig.pipeline, scene, 0.0, setup.view * reflect, setup.projection, &region);
  std::printf(
      "mirror: %ld in mirror, %ld compared, %ld shadowed, agreement %.4f (stencil only %ld, oracle "
      "only %ld, on casters %ld)\n",
      in_mirror, m.compared, m.shadowed, m.fraction(), m.gl_only, m.oracle_only,
      m.disagree_on_casters);
  EXPECT_GT(m.compared, in_mirror / 4);  // the rest shows the sky above the reflected horizon
  EXPECT_GT(m.shadowed, 20);
  EXPECT_GE(m.fraction(), 0.995);

  const std::vector<std::string>& passes = s.timing.views.at(0).passes;
  EXPECT_EQ(passes.back(), "mirrors");
}

TEST(GlMirror, TheReflectionAppearsOnlyInsideTheMirror) {
  const config::Config c = mirror_view();
  testing::StencilRig with = testing::make_rig(c, mirror_scene(1));
  testing::StencilRig plain = testing::make_rig(c, mirror_scene(0));  // depth 0: an opaque surface
  ASSERT_TRUE(with.renderer && plain.renderer);
  StencilOptions o;
  o.capture = true;
  testing::StencilRig probe = testing::make_rig(c, mirror_scene(1), o);
  ASSERT_TRUE(probe.renderer);
  const Shot a = shoot(with), b = shoot(plain), p = shoot(probe);
  const StencilCapture* lvl = testing::find_capture(p.captures, 0, 1);
  ASSERT_TRUE(lvl);
  const std::vector<std::uint8_t> region = level_region(*lvl, 1);
  long inside_changed = 0, outside_changed = 0, inside = 0;
  for (int y = 0; y < a.color.height; ++y)
    for (int x = 0; x < a.color.width; ++x) {
      const std::size_t i = std::size_t(y) * std::size_t(a.color.width) + std::size_t(x);
      const bool differs = channel_difference(a.color.at(x, y), b.color.at(x, y)) > 2;
      if (region[i]) {
        ++inside;
        inside_changed += differs;
      } else {
        outside_changed += differs;
      }
    }
  std::printf("inside %ld, changed inside %ld, changed outside %ld\n", inside, inside_changed,
              outside_changed);
  EXPECT_GT(inside_changed, inside / 4);  // the reflected box, sphere and ground show
  EXPECT_LE(outside_changed, 0);          // nothing leaks out of the stencil mask
}

TEST(GlMirror, WhatLiesBehindTheMirrorIsClippedFromItsReflection) {
  // A box behind the mirror: its reflection would float in front of the
  // mirror plane, in the viewer's line of sight, without the clip plane.
  Scene s = mirror_scene(1);
  testing::add_box(s, {0.0f, 1.2f, -3.8f}, glm::vec3(1.0f));
  const std::size_t hidden = s.instances.size() - 1;
  StencilOptions o;
  o.capture = true;
  testing::StencilRig rig = testing::make_rig(mirror_view(), std::move(s), o);
  ASSERT_TRUE(rig.renderer);
  const Shot shot = shoot(rig);
  const StencilCapture* lvl = testing::find_capture(shot.captures, 0, 1);
  ASSERT_TRUE(lvl);
  const MeshInstance& box = rig.renderer->scene().instances[hidden];
  const std::uint32_t first = box.first_primitive_id, last = first + 12;
  const std::vector<std::uint8_t> region = level_region(*lvl, 1);
  long in_mirror = 0, box_pixels = 0;
  for (std::size_t i = 0; i < region.size(); ++i) {
    if (!region[i]) continue;
    ++in_mirror;
    box_pixels += lvl->ids[i] >= first && lvl->ids[i] < last;
  }
  EXPECT_GT(in_mirror, 500);
  EXPECT_EQ(box_pixels, 0);
}

TEST(GlMirror, FacingMirrorsRecurseToTheConfiguredDepth) {
  for (int depth = 1; depth <= 3; ++depth) {
    Scene s = mirror_scene(depth);
    // A second mirror behind the viewer, facing the first.
    s.mirrors.push_back(
        Mirror{{0.0f, 1.2f, 4.0f}, {0.0f, 0.0f, -1.0f}, {0.0f, 1.0f, 0.0f}, 6.0f, 3.0f});
    assign_primitive_ids(s);
    StencilOptions o;
    o.capture = true;
    testing::StencilRig rig = testing::make_rig(mirror_view(), std::move(s), o);
    ASSERT_TRUE(rig.renderer);
    const Shot shot = shoot(rig);
    int deepest = 0;
    for (const StencilCapture& c : shot.captures) deepest = std::max(deepest, c.mirror_level);
    EXPECT_EQ(deepest, depth) << "mirror_depth " << depth;
  }
}

// A second mirror behind the viewer with its back to the first: the first
// mirror shows that back, which hides a box standing behind it.
Mirror back_turned_mirror() {
  return Mirror{{0.0f, 1.5f, 4.0f}, {0.0f, 0.0f, 1.0f}, {0.0f, 1.0f, 0.0f}, 6.0f, 3.0f};
}

// What the back of `m` must look like: a two-sided quad of the plain mirror
// surface's material where `m` stands, casting nothing.
void add_plain_stand_in(Scene& s, const Mirror& m) {
  Mesh quad = make_quad("stand-in", 1.0f, 1.0f);
  const auto n = static_cast<std::uint32_t>(quad.positions.size());
  for (std::uint32_t v = 0; v < n; ++v) {
    quad.positions.push_back(quad.positions[v]);
    quad.normals.push_back(-quad.normals[v]);
  }
  const std::vector<std::uint32_t> front = quad.indices;
  for (std::size_t t = 0; t + 2 < front.size(); t += 3)
    quad.indices.insert(quad.indices.end(), {front[t] + n, front[t + 2] + n, front[t + 1] + n});
  s.meshes.push_back(std::move(quad));
  s.add_instance(static_cast<std::uint32_t>(s.meshes.size() - 1), mirror_model(m),
                 kMirrorSurfaceMaterial);
  s.instances.back().casts_shadows = false;
  assign_primitive_ids(s);
}

long pixels_differing(const Image& a, const Image& b) {
  long n = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) n += channel_difference(a.at(x, y), b.at(x, y)) > 2;
  return n;
}

struct StandInComparison {
  long covered = 0;  // pixels the stand-in changes against a scene without `m`
  long wrong = 0;    // pixels where the scene with mirror `m` differs from the stand-in's
};

// `open` rendered with mirror `m` added, with a plain stand-in for it
// instead, and with neither.
StandInComparison compare_with_plain_stand_in(const Scene& open, const Mirror& m) {
  Scene with = open;
  with.mirrors.push_back(m);
  assign_primitive_ids(with);
  Scene plain = open;
  add_plain_stand_in(plain, m);
  testing::StencilRig a = testing::make_rig(mirror_view(), std::move(with));
  testing::StencilRig b = testing::make_rig(mirror_view(), std::move(plain));
  testing::StencilRig c = testing::make_rig(mirror_view(), open);
  if (!a.renderer || !b.renderer || !c.renderer) {
    ADD_FAILURE() << "no renderer";
    return {};
  }
  const Shot mirrored = shoot(a), expected = shoot(b), uncovered = shoot(c);
  if (mirrored.color.rgba.size() != expected.color.rgba.size()) {
    ADD_FAILURE() << "image sizes differ";
    return {};
  }
  return {pixels_differing(uncovered.color, expected.color),
          pixels_differing(mirrored.color, expected.color)};
}

TEST(GlMirror, AMirrorSeenFromBehindInAReflectionIsDrawnAsItsPlainSurface) {
  for (int depth = 1; depth <= 2; ++depth) {
    Scene open = mirror_scene(depth);
    testing::add_box(open, {0.0f, 1.2f, 5.0f}, glm::vec3(1.0f));  // behind the second mirror
    const StandInComparison r = compare_with_plain_stand_in(open, back_turned_mirror());
    std::printf("mirror_depth %d: the back covers %ld pixels, %ld differ from the plain quad\n",
                depth, r.covered, r.wrong);
    // The back covers the box (and the sky) in the reflection ...
    EXPECT_GT(r.covered, long(kW * kH) / 50) << "mirror_depth " << depth;
    // ... and looks there as the plain surface does: one light pass more than
    // the surface program's sum may round one step apart.
    EXPECT_LE(r.wrong, long(kW * kH) / 1000) << "mirror_depth " << depth;
  }
}

// The second mirror turned to face the first: mirror_depth 1 shows it in the
// first, a reflection with no level left to reflect in it.
Mirror facing_mirror() {
  return Mirror{{0.0f, 1.5f, 4.0f}, {0.0f, 0.0f, -1.0f}, {0.0f, 1.0f, 0.0f}, 6.0f, 3.0f};
}

// A periscope for mirror_depth 2: the first mirror shows one behind the
// viewer, turned 45 degrees towards +x, which shows a third one off to the
// side (`side_mirror`) that neither the viewer nor the first mirror sees.
Mirror periscope_mirror() {
  return Mirror{{0.0f, 1.2f, 4.0f}, {1.0f, 0.0f, -1.0f}, {0.0f, 1.0f, 0.0f}, 4.0f, 3.0f};
}
Mirror side_mirror() {
  return Mirror{{5.0f, 1.5f, 4.0f}, {-1.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, 3.0f, 3.0f};
}

TEST(GlMirror, AMirrorFacingTheEyeInTheDeepestReflectionIsDrawnAsItsPlainSurface) {
  struct Case {
    int depth;
    std::vector<Mirror> between;  // mirrors the deepest reflection is seen through, after the first
    Mirror deepest;               // the mirror that reflection shows from its front
    glm::vec3 behind;             // a box behind it, which must not show through
  };
  const Case cases[] = {
      {1, {}, facing_mirror(), {0.0f, 1.2f, 5.0f}},
      {2, {periscope_mirror()}, side_mirror(), {6.5f, 1.2f, 4.0f}},
  };
  for (const Case& c : cases) {
    Scene open = mirror_scene(c.depth);
    testing::add_box(open, c.behind, glm::vec3(1.0f));
    for (const Mirror& m : c.between) open.mirrors.push_back(m);
    assign_primitive_ids(open);
    const StandInComparison r = compare_with_plain_stand_in(open, c.deepest);
    std::printf("mirror_depth %d: the front covers %ld pixels, %ld differ from the plain quad\n",
                c.depth, r.covered, r.wrong);
    EXPECT_GT(r.covered, long(kW * kH) / 100) << "mirror_depth " << c.depth;
    EXPECT_LE(r.wrong, long(kW * kH) / 1000) << "mirror_depth " << c.depth;
  }
}

// The mirror's tint is blended with alpha 0.2, which left alpha 214 in the
// framebuffer and so in every saved PNG: a viewer showed the mirror see-through.
TEST(GlMirror, ReadBackImagesAreOpaque) {
  const config::Config c = mirror_view();
  testing::StencilRig rig = testing::make_rig(c, mirror_scene(1));
  ASSERT_TRUE(rig.renderer);
  const Shot shot = shoot(rig);
  Result<Image> canvas = rig.renderer->render_canvas(0.0, config::Eye::kCenter);
  ASSERT_TRUE(canvas.ok()) << canvas.error().to_string();
  for (const Image* img : std::initializer_list<const Image*>{&shot.color, &canvas.value()}) {
    ASSERT_FALSE(img->empty());
    long see_through = 0;
    for (std::size_t i = 3; i < img->rgba.size(); i += 4) see_through += img->rgba[i] != 255;
    EXPECT_EQ(see_through, 0);
  }
}

}  // namespace
}  // namespace wallsync::render
