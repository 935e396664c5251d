#include "render/builtin_scene.h"

#include <gtest/gtest.h>

#include "config/config.h"

namespace wallsync::render {
namespace {

// Config validation accepts exactly these names; each must build here, or a
// config that validates would fail only when a node starts.
TEST(BuiltinSceneTest, EveryNameConfigAcceptsBuildsAScene) {
  ASSERT_FALSE(config::builtin_scene_names().empty());
  for (const std::string& name : config::builtin_scene_names()) {
    Result<Scene> scene = make_builtin_scene(name);
    ASSERT_TRUE(scene.ok()) << name << ": " << scene.error().to_string();
    EXPECT_EQ(scene->name, name);
  }
}

TEST(BuiltinSceneTest, AnUnknownNameListsEveryKnownOne) {
  Result<Scene> scene = make_builtin_scene("atrium");
  ASSERT_FALSE(scene.ok());
  EXPECT_EQ(scene.error().code, ErrorCode::kInvalidInput);
  for (const std::string& name : config::builtin_scene_names())
    EXPECT_NE(scene.error().message.find(name), std::string::npos) << scene.error().message;
}

}  // namespace
}  // namespace wallsync::render
