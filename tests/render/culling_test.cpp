#include "render/culling.h"

#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

#include "render/builtin_scene.h"
#include "render/pass_graph.h"

namespace wallsync::render {
namespace {

Frustum looking_down_minus_z() {
  const glm::mat4 proj = glm::perspective(glm::radians(60.0f), 1.0f, 0.1f, 100.0f);
  return frustum_from_matrix(proj);  // eye at the origin
}

TEST(CullingTest, KeepsBoxesInsideAndStraddlingTheFrustum) {
  const Frustum f = looking_down_minus_z();
  EXPECT_TRUE(intersects(f, {{-1, -1, -6}, {1, 1, -4}}));
  EXPECT_TRUE(intersects(f, {{-50, -1, -6}, {50, 1, -4}}));  // wider than the frustum
  EXPECT_TRUE(intersects(f, {{-1, -1, -1}, {1, 1, 1}}));     // around the eye
}

TEST(CullingTest, DropsBoxesBehindBesideAndBeyond) {
  const Frustum f = looking_down_minus_z();
  EXPECT_FALSE(intersects(f, {{-1, -1, 2}, {1, 1, 4}}));       // behind the eye
  EXPECT_FALSE(intersects(f, {{20, -1, -6}, {22, 1, -4}}));    // right of it
  EXPECT_FALSE(intersects(f, {{-1, -1, -300}, {1, 1, -200}}));  // past the far plane
}

TEST(CullingTest, TransformedBoundsEncloseTheMovedMesh) {
  const Aabb local{{-1, -1, -1}, {1, 1, 1}};
  const glm::mat4 m = glm::translate(glm::mat4(1.0f), glm::vec3(5, 0, 0)) *
                      glm::rotate(glm::mat4(1.0f), glm::radians(45.0f), glm::vec3(0, 1, 0));
  const Aabb w = transform_bounds(local, m);
  EXPECT_NEAR(w.max.x, 5.0f + std::sqrt(2.0f), 1e-5f);
  EXPECT_NEAR(w.min.y, -1.0f, 1e-6f);
}

TEST(CullingTest, ViewStateCountsOnlyWhatTheViewSees) {
  Result<Scene> scene = make_builtin_scene("courtyard");
  ASSERT_TRUE(scene.ok());
  const FrameState frame = make_frame_state(*scene, 0.0);
  ViewSetup up;  // looking straight up from below the ground: only the ground plane's box is near
  up.view = glm::lookAt(glm::vec3(0, 50, 0), glm::vec3(0, 100, 0), glm::vec3(0, 0, 1));
  up.projection = glm::perspective(glm::radians(30.0f), 1.0f, 0.1f, 40.0f);
  const ViewState v = make_view_state(frame, up);
  EXPECT_EQ(v.instances_visible, 0);
  EXPECT_EQ(v.mirrors_visible, 0);
}

TEST(CullingTest, ViewStateCountsTheVisibleMirrorsWhoseFrontFacesTheEye) {
  Scene scene;
  const auto add = [&](glm::vec3 center, glm::vec3 normal) {
    scene.mirrors.push_back(Mirror{center, normal, {0, 1, 0}, 2.0f, 2.0f});
  };
  add({0, 0, -5}, {0, 0, 1});   // faces the eye
  add({2, 0, -5}, {0, 0, -1});  // turned away
  add({0, 0, -8}, {1, 0, 0});   // edge-on: the eye lies in its plane
  add({0, 0, 5}, {0, 0, -1});   // faces the eye, but behind it
  const FrameState frame = make_frame_state(scene, 0.0);
  ViewSetup setup;
  // Eye at the origin, looking down -z.
  setup.projection = glm::perspective(glm::radians(60.0f), 1.0f, 0.1f, 100.0f);
  const ViewState v = make_view_state(frame, setup);
  EXPECT_EQ(v.mirrors_visible, 3);
  EXPECT_EQ(v.mirrors_facing, 1);
  EXPECT_EQ(v.mirror_facing, (std::vector<std::uint8_t>{1, 0, 0, 1}));
}

TEST(CullingTest, FrameStateIsAPureFunctionOfSceneTime) {
  Result<Scene> scene = make_builtin_scene("courtyard");
  ASSERT_TRUE(scene.ok());
  const FrameState a = make_frame_state(*scene, 12.5), b = make_frame_state(*scene, 12.5);
  const FrameState c = make_frame_state(*scene, 13.0);
  ASSERT_EQ(a.models.size(), scene->instances.size());
  bool any_moved = false;
  for (std::size_t i = 0; i < a.models.size(); ++i) {
    EXPECT_EQ(a.models[i], b.models[i]);
    any_moved = any_moved || a.models[i] != c.models[i];
  }
  EXPECT_TRUE(any_moved);
}

}  // namespace
}  // namespace wallsync::render
