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
#include <fstream>
#include <map>

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include "render/obj_loader.h"
#include "render/primitives.h"
#include "render/raycast_shadows.h"
#include "render/view_setup.h"
#include "tests/render/stencil_test_util.h"
#include "tests/render/test_configs.h"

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

// One OBJ object: a unit box standing on an 8 m floor, no normals. The
// open floor makes the whole mesh a map caster; the box's shared corners get
// averaged normals (obj_loader.h), which bend far from its flat faces.
constexpr const char* kBoxOnFloorObj = R"(o merged
v -0.5 0 -0.5
v 0.5 0 -0.5
v 0.5 0 0.5
v -0.5 0 0.5
v -0.5 1 -0.5
v 0.5 1 -0.5
v 0.5 1 0.5
v -0.5 1 0.5
v -4 0 -4
v 4 0 -4
v 4 0 4
v -4 0 4
f 1 2 3 4
f 5 8 7 6
f 4 3 7 8
f 1 5 6 2
f 2 6 7 3
f 1 4 8 5
f 9 12 11 10
)";

struct BoxOnFloor {
  Image color;
  std::vector<std::uint32_t> ids;
};

BoxOnFloor shoot_box_on_floor(const config::Config& c, Scene s, bool shadows) {
  s.lights.at(0).casts_shadows = shadows;
  testing::StencilRig rig = testing::make_rig(c, std::move(s));
  EXPECT_TRUE(rig.renderer);
  if (!rig.renderer) return {};
  EXPECT_EQ(rig.pipeline->caster_path(0), CasterPath::kShadowMap);
  EXPECT_TRUE(rig.renderer->render(0.0).ok());
  rig.renderer->swap();
  return {rig.renderer->read_front(0), rig.renderer->read_front_ids(0)};
}

// Where the segment from `p` to `light` runs through the unit box of
// kBoxOnFloorObj grown by `grow` metres (negative: shrunk), if anywhere.
bool crosses_box(glm::vec3 p, glm::vec3 light, float grow) {
  const glm::vec3 lo = glm::vec3(-0.5f, 0.0f, -0.5f) - grow,
                  hi = glm::vec3(0.5f, 1.0f, 0.5f) + grow;
  float t0 = 0.0f, t1 = 1.0f;
  for (int a = 0; a < 3; ++a) {
    const float d = light[a] - p[a];
    if (std::abs(d) < 1e-9f) {
      if (p[a] < lo[a] || p[a] > hi[a]) return false;
      continue;
    }
    float ta = (lo[a] - p[a]) / d, tb = (hi[a] - p[a]) / d;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 < t1;
}

// Without normals the box's corners get averaged normals, which tilt a face's
// shading normal towards the light near its edges; a bias taken from them
// was too small where the face itself meets the light at a grazing angle.
TEST(GlShadowFallback, AMapCastersLitFacesHaveNoAcneAndItsShadowStillTouchesIt) {
  const std::string path = testing::temp_dir() + "/box_on_floor.obj";
  std::ofstream(path) << kBoxOnFloorObj;
  Result<Scene> loaded = load_obj_scene(path);
  ASSERT_TRUE(loaded.ok()) << loaded.error().to_string();
  ASSERT_EQ(loaded->meshes.size(), 1u);
  constexpr int kBigW = 320, kBigH = 180;
  const config::Config c =
      testing::look_at_config({-2.0, 3.0, 3.0}, {0, 0.2, -0.3}, 60, kBigW, kBigH);
  const ViewSetup setup = tile_view_setup(c, config::TileId{0}, config::Eye::kCenter);
  const Mesh& mesh = loaded->meshes[0];
  const std::uint32_t first = loaded->instances[0].first_primitive_id;
  // Per primitive id: which face of the box (0-5), or the floor (6).
  std::map<std::uint32_t, int> face_of;
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3)
    face_of[first + std::uint32_t(t / 3)] = std::min(int(t / 6), 6);

  for (const glm::vec3 light : {glm::vec3(4.0f, 1.2f, 3.0f), glm::vec3(-4.0f, 1.2f, -1.0f)}) {
    Scene scene = *loaded;
    scene.lights.at(0).position = light;
    const BoxOnFloor lit = shoot_box_on_floor(c, scene, true);
    const BoxOnFloor open = shoot_box_on_floor(c, scene, false);  // nothing blocks the light
    ASSERT_EQ(lit.ids.size(), std::size_t(kBigW) * kBigH);
    std::vector<bool> face_lit(7, false);  // by the face's own normal
    for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
      const glm::vec3 a = mesh.positions[mesh.indices[t]], b = mesh.positions[mesh.indices[t + 1]],
                      d = mesh.positions[mesh.indices[t + 2]];
      const glm::vec3 n = glm::cross(b - a, d - a);
      face_lit[std::size_t(face_of[first + std::uint32_t(t / 3)])] =
          glm::dot(n, light - (a + b + d) / 3.0f) > 0.0f;
    }
    const auto face_at = [&](int x, int y) {
      const auto it = face_of.find(lit.ids[std::size_t(y) * kBigW + std::size_t(x)]);
      return it == face_of.end() ? -1 : it->second;
    };
    const auto darker = [&](int x, int y) {
      const Rgba8 p = lit.color.at(x, y), r = open.color.at(x, y);
      return std::max({int(r.r) - p.r, int(r.g) - p.g, int(r.b) - p.b});
    };
    long face_pixels = 0, speckled = 0, floor_shadow = 0;
    for (int y = 1; y + 1 < kBigH; ++y)
      for (int x = 1; x + 1 < kBigW; ++x) {
        const int face = face_at(x, y);
        if (face == 6) floor_shadow += darker(x, y) > 30;
        if (face < 0 || face == 6 || !face_lit[std::size_t(face)]) continue;
        bool inner = true;  // away from the face's outline
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) inner = inner && face_at(x + dx, y + dy) == face;
        if (!inner) continue;
        ++face_pixels;
        speckled += darker(x, y) > 6;
      }
    std::printf(
        "light (%.1f, %.1f, %.1f): lit faces %ld pixels, %ld speckled; floor %ld in shadow\n",
        light.x, light.y, light.z, face_pixels, speckled, floor_shadow);
    EXPECT_GT(face_pixels, 3000);
    EXPECT_LE(speckled, face_pixels / 200);
    EXPECT_GT(floor_shadow, 2000);

    // Floor points 4 cm out from the box's sides: dark where the box stands
    // between them and the light (the shadow still touches it), lit where not.
    int shadowed = 0, unshadowed = 0;
    for (int side = 0; side < 4; ++side)
      for (const float u : {-0.3f, -0.1f, 0.1f, 0.3f}) {
        const float out = side % 2 == 0 ? -0.54f : 0.54f;
        const glm::vec3 p = side < 2 ? glm::vec3(out, 0.0f, u) : glm::vec3(u, 0.0f, out);
        const glm::vec4 clip = setup.projection * setup.view * glm::vec4(p, 1.0f);
        const int x = int((clip.x / clip.w * 0.5f + 0.5f) * float(kBigW));
        const int y = int((0.5f - clip.y / clip.w * 0.5f) * float(kBigH));
        if (x < 0 || y < 0 || x >= kBigW || y >= kBigH || face_at(x, y) != 6) continue;  // hidden
        if (crosses_box(p, light, -0.01f)) {
          ++shadowed;
          EXPECT_GT(darker(x, y), 30) << "floor at " << p.x << ", " << p.z;
        } else if (!crosses_box(p, light, 0.01f)) {
          ++unshadowed;
          EXPECT_LE(darker(x, y), 6) << "floor at " << p.x << ", " << p.z;
        }
      }
    EXPECT_GE(shadowed, 3);
    EXPECT_GE(unshadowed, 3);
  }
}

}  // namespace
}  // namespace wallsync::render
