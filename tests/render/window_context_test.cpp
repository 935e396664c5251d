// The GLFW window path shows what the headless path renders. GlWindow* runs
// under `xvfb-run` (see CMakeLists.txt); without a display it is skipped.
#include "render/window_context.h"

#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "render/builtin_scene.h"
#include "render/wall_renderer.h"
#include "tests/render/test_configs.h"

namespace wallsync::render {
namespace {

TEST(GlWindow, WindowsShowTheSameImagesAsTheHeadlessPath) {
  if (std::getenv("DISPLAY") == nullptr) GTEST_SKIP() << "no DISPLAY: run under xvfb-run";
  const config::Config c = testing::load_example("local-2x2.toml", 160, 90);
  std::vector<Image> headless;
  {
    Result<Scene> s = make_builtin_scene("courtyard");
    Result<std::unique_ptr<WallRenderer>> r = WallRenderer::create(c, std::move(s).value(), {});
    ASSERT_TRUE(r.ok()) << r.error().to_string();
    ASSERT_TRUE((*r)->render(1.5).ok());
    (*r)->swap();
    for (std::size_t i = 0; i < (*r)->tile_count(); ++i) headless.push_back((*r)->read_front(i));
  }
  Result<Scene> s = make_builtin_scene("courtyard");
  Result<std::unique_ptr<WallRenderer>> w =
      WallRenderer::create(c, std::move(s).value(), {}, {config::ContextKind::kWindow, false, true});
  ASSERT_TRUE(w.ok()) << w.error().to_string();
  EXPECT_NE((*w)->context().description().find("GLFW"), std::string::npos);
  ASSERT_TRUE((*w)->render(1.5).ok());
  (*w)->swap();
  for (std::size_t i = 0; i < (*w)->tile_count(); ++i) {
    const Image& shown = (*w)->window_image(i);
    ASSERT_EQ(shown.width, 160);
    ASSERT_EQ(shown.height, 90);
    int max_diff = 0;
    for (int y = 0; y < 90; ++y)
      for (int x = 0; x < 160; ++x)
        max_diff = std::max(max_diff, channel_difference(shown.at(x, y), headless[i].at(x, y)));
    EXPECT_EQ(max_diff, 0) << "tile " << (*w)->tile_name(i);
  }
}

TEST(WindowContextTest, WithoutADisplayCreationFailsWithOneLine) {
  const char* saved = std::getenv("DISPLAY");
  const std::string keep = saved ? saved : "";
  unsetenv("DISPLAY");
  unsetenv("WAYLAND_DISPLAY");
  Result<std::unique_ptr<WindowContext>> w = WindowContext::create({{"t", 16, 16, 0, 0}});
  if (saved) setenv("DISPLAY", keep.c_str(), 1);
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.error().code, ErrorCode::kUnavailable);
  EXPECT_EQ(w.error().to_string().find('\n'), std::string::npos);
  EXPECT_NE(w.error().message.find("GLFW"), std::string::npos);
}

}  // namespace
}  // namespace wallsync::render
