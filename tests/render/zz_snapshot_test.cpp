// TEMPORARY: before/after image snapshots (removed before finishing).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "render/builtin_scene.h"
#include "render/shading_pass.h"
#include "tests/render/stencil_test_util.h"
#include "tests/render/test_configs.h"

namespace wallsync::render {
namespace {

void snap(const std::string& name, const std::vector<std::uint8_t>& bytes) {
  const std::string path = "/tmp/snap/" + name + ".bin";
  const char* mode = std::getenv("SNAP_MODE");
  if (mode && std::string(mode) == "write") {
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    return;
  }
  std::ifstream in(path, std::ios::binary);
  std::vector<std::uint8_t> old((std::istreambuf_iterator<char>(in)), {});
  ASSERT_EQ(old.size(), bytes.size()) << name;
  long diff = 0;
  for (std::size_t i = 0; i < old.size(); ++i) diff += old[i] != bytes[i];
  EXPECT_EQ(diff, 0) << name;
  std::printf("%s: %ld bytes differ of %zu\n", name.c_str(), diff, old.size());
}

void shoot(const std::string& name, WallRenderer& r) {
  ASSERT_TRUE(r.render(0.0).ok());
  r.swap();
  for (std::size_t t = 0; t < r.tile_count(); ++t) {
    snap(name + std::to_string(t), r.read_front(t).rgba);
    const auto ids = r.read_front_ids(t);
    std::vector<std::uint8_t> b(ids.size() * 4);
    std::memcpy(b.data(), ids.data(), b.size());
    snap(name + "ids" + std::to_string(t), b);
  }
}

Scene mirror_scene(glm::vec3 center, glm::vec3 normal, int depth) {
  Scene s = testing::ground_scene();
  testing::add_box(s, {0.6f, 0.5f, -1.5f}, glm::vec3(0.8f));
  testing::add_sphere(s, {-0.8f, 0.6f, -1.0f}, 0.4f);
  testing::add_point_light(s, {1.5f, 4.0f, 0.5f});
  testing::add_box(s, {0.0f, 1.2f, -3.8f}, glm::vec3(1.0f));
  s.mirrors.push_back(Mirror{center, normal, {0.0f, 1.0f, 0.0f}, 4.0f, 2.4f});
  s.mirror_depth = depth;
  assign_primitive_ids(s);
  return s;
}

config::Config view() { return testing::look_at_config({0.3, 1.8, 2.5}, {0, 0.8, -3}, 75, 160, 90); }

TEST(GlZzSnapshot, Mirrors) {
  struct Case { const char* name; glm::vec3 c, n; int depth; };
  for (const Case& k : {Case{"back1", {0, 1.2f, -3}, {0, 0, -1}, 1}, Case{"back0", {0, 1.2f, -3}, {0, 0, -1}, 0},
                        Case{"edge1", {0.3f, 1.2f, -3}, {1, 0, 0}, 1}, Case{"front1", {0, 1.2f, -3}, {0, 0, 1}, 1}}) {
    testing::StencilRig rig = testing::make_rig(view(), mirror_scene(k.c, k.n, k.depth));
    ASSERT_TRUE(rig.renderer);
    shoot(std::string("st_") + k.name, *rig.renderer);
    Result<std::unique_ptr<WallRenderer>> d = WallRenderer::create(view(), mirror_scene(k.c, k.n, k.depth), {},
                                                                   {config::ContextKind::kHeadless, true, false});
    ASSERT_TRUE(d.ok());
    shoot(std::string("def_") + k.name, **d);
  }
}

Scene dark_scene(int lights) {
  Scene s = mirror_scene({0, 1.2f, -3}, {0, 0, 1}, 1);
  s.instances[0].casts_shadows = true;  // the open ground: a shadow-map caster
  if (lights >= 2) { testing::add_point_light(s, {-1.5f, 3.0f, 1.0f}, 0.0f); }
  if (lights >= 3) { testing::add_directional_light(s, {0.2f, -1.0f, 0.1f}); s.lights.back().color = glm::vec3(0.0f); }
  return s;
}

TEST(GlZzSnapshot, DarkLights) {
  for (int n = 1; n <= 3; n += 2) {
    testing::StencilRig rig = testing::make_rig(view(), dark_scene(n));
    ASSERT_TRUE(rig.renderer);
    shoot("dark_st", *rig.renderer);
    Result<std::unique_ptr<WallRenderer>> d = WallRenderer::create(view(), dark_scene(n), {},
                                                                   {config::ContextKind::kHeadless, true, false});
    ASSERT_TRUE(d.ok());
    shoot("dark_def", **d);
  }
  Result<Scene> cy = make_builtin_scene("courtyard");
  ASSERT_TRUE(cy.ok());
  testing::StencilRig rig = testing::make_rig(testing::load_example("local-2x2.toml", 96, 54), *cy);
  shoot("courtyard", *rig.renderer);
}

}  // namespace
}  // namespace wallsync::render
