#include "render/wall_renderer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>

#include <gtest/gtest.h>

#include "render/builtin_scene.h"
#include "tests/render/test_configs.h"

namespace wallsync::render {
namespace {

Scene courtyard() {
  Result<Scene> s = make_builtin_scene("courtyard");
  if (!s) std::abort();
  return std::move(s).value();
}

std::unique_ptr<WallRenderer> make_renderer(const config::Config& c, Scene scene,
                                            WallRendererOptions options = {}) {
  Result<std::unique_ptr<WallRenderer>> r = WallRenderer::create(c, std::move(scene), {}, options);
  if (!r) {
    ADD_FAILURE() << r.error().to_string();
    return nullptr;
  }
  return std::move(r).value();
}

Rgba8 to_rgba8(glm::vec3 c) {
  const auto q = [](float v) { return static_cast<std::uint8_t>(std::lround(v * 255.0f)); };
  return {q(c.r), q(c.g), q(c.b), 255};
}

long count_differing(const Image& a, const Image& b) {
  long n = 0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) n += a.at(x, y) == b.at(x, y) ? 0 : 1;
  return n;
}

TEST(GlWallRenderer, ATileThatSeesNoGeometryShowsTheClearColour) {
  // A ceiling screen above the viewer: the courtyard has nothing that high.
  const config::Config c = testing::one_tile_config({-1, 4, -1}, {1, 4, -1}, {-1, 4, 1}, {0, 1.5, 0}, 64, 64);
  auto r = make_renderer(c, courtyard());
  ASSERT_TRUE(r);
  Result<FrameTiming> t = r->render(0.0);
  ASSERT_TRUE(t.ok()) << t.error().to_string();
  r->swap();
  EXPECT_EQ(t->views.at(0).instances_drawn, 0);
  const Image img = r->read_front(0);
  const Rgba8 clear = to_rgba8(r->scene().clear_color);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) ASSERT_EQ(img.at(x, y), clear) << x << "," << y;
}

TEST(GlWallRenderer, ACanvasBeyondTheFramebufferLimitIsAnErrorNotAnAbort) {
  config::Config c = testing::one_tile_config({-1, 0, -1}, {1, 0, -1}, {-1, 1, -1}, {0, 0.5, 1}, 64, 64);
  auto r = make_renderer(c, courtyard());
  ASSERT_TRUE(r);
  // A wall whose stitched canvas no framebuffer of this GL can hold.
  const int limit = max_framebuffer_size();
  r.reset();
  c.wall.canvas_width_px = static_cast<std::int64_t>(limit) + 1;
  auto wide = make_renderer(c, courtyard());
  ASSERT_TRUE(wide);
  Result<Image> canvas = wide->render_canvas(0.0);
  ASSERT_FALSE(canvas.ok());
  EXPECT_NE(canvas.error().message.find("framebuffer limit of " + std::to_string(limit)),
            std::string::npos)
      << canvas.error().message;
}

TEST(GlWallRenderer, AHeadPoseBehindTheScreenIsAnErrorNotAnAbort) {
  const config::Config c = testing::one_tile_config({-1, 0, -1}, {1, 0, -1}, {-1, 1, -1}, {0, 0.5, 1}, 32, 32);
  auto r = make_renderer(c, courtyard());
  ASSERT_TRUE(r);
  ASSERT_TRUE(r->render(0.0, glm::dvec3(0.1, 0.0, -0.5)).ok());  // still in front
  Result<FrameTiming> behind = r->render(0.0, glm::dvec3(0.0, 0.0, -3.0));
  ASSERT_FALSE(behind.ok());
  EXPECT_NE(behind.error().message.find("cannot be projected"), std::string::npos)
      << behind.error().message;
}

TEST(GlWallRenderer, TheScannedOutFrontBufferIsAlwaysACompleteFrame) {
  const config::Config c = testing::load_example("local-2x2.toml", 96, 54);
  auto r = make_renderer(c, courtyard());
  ASSERT_TRUE(r);
  ASSERT_TRUE(r->render(0.0).ok());
  r->swap();
  std::vector<Image> frame1;
  for (std::size_t i = 0; i < r->tile_count(); ++i) frame1.push_back(r->read_front(i));

  // While frame 2 is drawn, pass by pass, the display must keep showing frame 1.
  int observed = 0;
  bool saw_partial_back = false;
  const Rgba8 clear = to_rgba8(r->scene().clear_color);
  r->set_pass_observer([&](const ViewRecord& view, const std::string& pass) {
    for (std::size_t i = 0; i < r->tile_count(); ++i) {
      EXPECT_EQ(count_differing(r->read_front(i), frame1[i]), 0) << "tile " << i << " after " << pass;
      if (r->tile_name(i) == view.view && pass == "clear") {
        const Image back = r->read_back(i);
        saw_partial_back = saw_partial_back || back.at(back.width / 2, back.height - 1) == clear;
      }
    }
    ++observed;
  });
  Result<FrameTiming> t2 = r->render(4.0);
  ASSERT_TRUE(t2.ok());
  r->set_pass_observer({});
  EXPECT_GE(observed, 8);          // at least clear and surface in four tiles
  EXPECT_TRUE(saw_partial_back);   // the back buffer really was mid-frame
  for (std::size_t i = 0; i < r->tile_count(); ++i) EXPECT_EQ(count_differing(r->read_front(i), frame1[i]), 0);

  // After the swap the display shows frame 2, exactly as a fresh renderer draws it.
  r->swap();
  auto fresh = make_renderer(c, courtyard());
  ASSERT_TRUE(fresh && fresh->render(4.0).ok());
  fresh->swap();
  long changed = 0;
  for (std::size_t i = 0; i < r->tile_count(); ++i) {
    EXPECT_EQ(count_differing(r->read_front(i), fresh->read_front(i)), 0);
    changed += count_differing(r->read_front(i), frame1[i]);
  }
  EXPECT_GT(changed, 0);  // the scene moved between the frames
}

TEST(GlWallRenderer, RecordsPassesAndGpuTimesPerTile) {
  const config::Config c = testing::load_example("local-2x2.toml", 96, 54);
  auto r = make_renderer(c, courtyard());
  ASSERT_TRUE(r);
  Result<FrameTiming> t = r->render(0.0);
  ASSERT_TRUE(t.ok());
  ASSERT_EQ(t->views.size(), 4u);
  std::size_t passes = 0;
  for (const ViewRecord& v : t->views) {
    ASSERT_GE(v.passes.size(), 2u);
    EXPECT_EQ(v.passes[0], "clear");
    EXPECT_EQ(v.passes[1], "surface");
    passes += v.passes.size();
  }
  ASSERT_EQ(t->passes.size(), passes);
  double sum = 0.0;
  for (const GpuTime& p : t->passes) {
    EXPECT_GE(p.ms_gpu, 0.0);
    sum += p.ms_gpu;
  }
  EXPECT_DOUBLE_EQ(sum, t->ms_gpu);
  EXPECT_GT(t->ms_gpu, 0.0);
  EXPECT_GT(t->ms_render, 0.0);
}

TEST(GlWallRenderer, RunsTheMirrorPassOnlyInTilesThatSeeTheMirror) {
  // The courtyard mirror stands left of the wall (x = -2.2 m): the left column sees it.
  const config::Config c = testing::load_example("local-2x2.toml", 96, 54);
  auto r = make_renderer(c, courtyard());
  ASSERT_TRUE(r);
  Result<FrameTiming> t = r->render(0.0);
  ASSERT_TRUE(t.ok());
  const auto ran_mirror = [](const ViewRecord& v) {
    return std::find(v.passes.begin(), v.passes.end(), "mirror_surface") != v.passes.end();
  };
  int with = 0, without = 0;
  for (const ViewRecord& v : t->views) {
    if (v.view.back() == '0') EXPECT_TRUE(ran_mirror(v)) << v.view;
    else EXPECT_FALSE(ran_mirror(v)) << v.view;
    (ran_mirror(v) ? with : without)++;
  }
  EXPECT_EQ(with, 2);
  EXPECT_EQ(without, 2);
}

TEST(GlWallRenderer, DarkLightsChangeNothingInTheSurfaceShader) {
  // Eight dark lights first change nothing: they are left out of the sum.
  const config::Config c = testing::load_example("local-2x2.toml", 96, 54);
  Scene lit = courtyard();
  lit.lights.resize(1);
  Scene dark = lit;
  Light off = lit.lights[0];
  off.intensity = 0.0f;
  dark.lights.insert(dark.lights.begin(), 4, off);
  off = lit.lights[0];
  off.color = glm::vec3(0.0f);
  dark.lights.insert(dark.lights.begin(), 4, off);
  ASSERT_EQ(dark.lights.size(), 9u);
  auto a = make_renderer(c, std::move(lit));
  auto b = make_renderer(c, std::move(dark));
  ASSERT_TRUE(a && b);
  ASSERT_TRUE(a->render(0.0).ok() && b->render(0.0).ok());
  a->swap();
  b->swap();
  for (std::size_t t = 0; t < a->tile_count(); ++t)
    EXPECT_EQ(count_differing(a->read_front(t), b->read_front(t)), 0) << a->tile_name(t);
}

// Pixels where some channel differs by more than `tolerance` steps.
long count_differing_by_more_than(const Image& a, const Image& b, int tolerance) {
  long n = 0;
  for (std::size_t i = 0; i + 3 < a.rgba.size() && i + 3 < b.rgba.size(); i += 4) {
    bool differs = false;
    for (std::size_t k = 0; k < 3; ++k)
      differs = differs || std::abs(int(a.rgba[i + k]) - int(b.rgba[i + k])) > tolerance;
    n += differs ? 1 : 0;
  }
  return n;
}

TEST(GlWallRenderer, TheSurfaceShaderSumsEveryLightNotOnlyTheFirstEight) {
  // It used to hold eight: the ninth light and those after it lit nothing.
  const config::Config c = testing::load_example("local-2x2.toml", 96, 54);
  Scene many = courtyard();
  many.lights.resize(1);
  Light dim = many.lights[0];
  dim.kind = config::LightKind::kPoint;
  dim.intensity = 0.07f;
  for (int i = 0; i < 11; ++i) {
    const float a = 0.57f * float(i);
    dim.position = glm::vec3(6.0f * std::cos(a), 2.0f + 0.3f * float(i), 6.0f * std::sin(a));
    many.lights.push_back(dim);
  }
  Scene reversed = many;
  std::reverse(reversed.lights.begin(), reversed.lights.end());
  Scene first_eight = many;
  first_eight.lights.resize(8);
  auto a = make_renderer(c, std::move(many));
  auto b = make_renderer(c, std::move(reversed));
  auto e = make_renderer(c, std::move(first_eight));
  ASSERT_TRUE(a && b && e);
  ASSERT_TRUE(a->render(0.0).ok() && b->render(0.0).ok() && e->render(0.0).ok());
  a->swap();
  b->swap();
  e->swap();
  long by_last_four = 0, pixels = 0;
  for (std::size_t t = 0; t < a->tile_count(); ++t) {
    // Summed in another order, a channel may round one step apart.
    EXPECT_EQ(count_differing_by_more_than(a->read_front(t), b->read_front(t), 1), 0)
        << a->tile_name(t);
    by_last_four += count_differing_by_more_than(a->read_front(t), e->read_front(t), 1);
    pixels += long(a->read_front(t).rgba.size() / 4);
  }
  std::printf("pixels the last four of twelve lights change: %ld\n", by_last_four);
  EXPECT_GT(by_last_four, pixels / 10);
}

TEST(GlWallRenderer, EveryNodeDrawsTheSameSceneForTheSameSceneTime) {
  const config::Config c = testing::load_example("local-2x2.toml", 96, 54);
  auto a = make_renderer(c, courtyard());
  auto b = make_renderer(c, courtyard());
  ASSERT_TRUE(a && b);
  ASSERT_TRUE(b->render(99.0).ok());  // b has drawn another frame before: no hidden state
  ASSERT_TRUE(a->render(2.5).ok() && b->render(2.5).ok());
  a->swap();
  b->swap();
  for (std::size_t i = 0; i < a->tile_count(); ++i)
    EXPECT_EQ(count_differing(a->read_front(i), b->read_front(i)), 0);
}

TEST(GlWallRenderer, WritesPrimitiveIdsThatNameTheSceneTriangles) {
  const config::Config c = testing::load_example("local-2x2.toml", 96, 54);
  auto r = make_renderer(c, courtyard(), {config::ContextKind::kHeadless, true, false});
  ASSERT_TRUE(r);
  ASSERT_TRUE(r->render(0.0).ok());
  r->swap();
  std::uint32_t max_id = 1;
  for (const MeshInstance& inst : r->scene().instances)
    max_id = std::max<std::uint32_t>(max_id, inst.first_primitive_id +
                                                 std::uint32_t(r->scene().meshes[inst.mesh].indices.size() / 3));
  std::set<std::uint32_t> seen;
  for (std::uint32_t id : r->read_front_ids(2)) {
    seen.insert(id);
    EXPECT_LT(id, max_id + 2 * r->scene().mirrors.size());
  }
  EXPECT_GT(seen.size(), 10u);
}

}  // namespace
}  // namespace wallsync::render
