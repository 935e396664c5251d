// The GLFW window path shows what the headless path renders, and places its
// windows as the config says. GlWindow* runs under `xvfb-run` (see
// CMakeLists.txt; Xvfb has one monitor and no window manager); without a
// display it is skipped.
#include "render/window_context.h"

#include <cstdlib>
#include <string>
#include <vector>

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

// --- where the config puts the windows (no display needed) ---

TEST(WindowDescsTest, GridTilesAreAtTheOriginPlusTheirCanvasPosition) {
  config::Config c = testing::load_example("local-2x2.toml", 160, 90);
  c.render.window_origin_x_px = 100;
  c.render.window_origin_y_px = -50;
  const Result<std::vector<WindowDesc>> d =
      window_descs(c, {config::TileId{0}, config::TileId{1}, config::TileId{2}, config::TileId{3}});
  ASSERT_TRUE(d.ok()) << d.error().to_string();
  ASSERT_EQ(d->size(), 4u);
  const int expected[4][2] = {{100, -50}, {260, -50}, {100, 40}, {260, 40}};
  for (std::size_t i = 0; i < 4; ++i) {
    const WindowDesc& w = (*d)[i];
    EXPECT_EQ(w.title, "wallsync " + c.wall.tiles[i].name);
    EXPECT_EQ(w.width, 160);
    EXPECT_EQ(w.height, 90);
    EXPECT_EQ(w.x, expected[i][0]) << w.title;
    EXPECT_EQ(w.y, expected[i][1]) << w.title;
    EXPECT_FALSE(w.fullscreen);
    EXPECT_EQ(w.monitor, 0);
  }
}

TEST(WindowDescsTest, TileOverridesWinOverTheRenderRule) {
  config::Config c = testing::load_example("cave-3wall.toml", 64, 64);
  c.render.fullscreen = true;
  c.render.monitor = 2;
  c.render.window_origin_x_px = 7;
  c.wall.tiles[1].has_window_px = true;
  c.wall.tiles[1].window_x_px = -1920;
  c.wall.tiles[1].window_y_px = 12;
  c.wall.tiles[2].monitor = 4;
  const Result<std::vector<WindowDesc>> d =
      window_descs(c, {config::TileId{0}, config::TileId{1}, config::TileId{2}});
  ASSERT_TRUE(d.ok()) << d.error().to_string();
  EXPECT_EQ((*d)[0].x, 7 + c.wall.tiles[0].canvas_x_px);
  EXPECT_EQ((*d)[1].x, -1920);
  EXPECT_EQ((*d)[1].y, 12);
  EXPECT_EQ((*d)[0].monitor, 2);
  EXPECT_EQ((*d)[1].monitor, 2);
  EXPECT_EQ((*d)[2].monitor, 4);
  for (const WindowDesc& w : *d) EXPECT_TRUE(w.fullscreen);
}

TEST(WindowDescsTest, APositionBeyondScreenCoordinatesIsOneLineNamingTheTile) {
  config::Config c = testing::load_example("local-2x2.toml", 160, 90);
  c.wall.tiles[3].canvas_x_px = std::int64_t{1} << 40;
  const Result<std::vector<WindowDesc>> d = window_descs(c, {config::TileId{3}});
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.error().code, ErrorCode::kInvalidInput);
  EXPECT_EQ(d.error().message,
            "tile 'r1c1' window position (1099511627776, 90) does not fit a screen coordinate");
}

// --- the windows themselves (under xvfb-run) ---

Result<std::unique_ptr<WallRenderer>> window_renderer(const config::Config& c,
                                                      std::vector<config::TileId> tiles) {
  Result<Scene> s = make_builtin_scene("courtyard");
  if (!s) return s.error();
  return WallRenderer::create(c, std::move(s).value(), std::move(tiles),
                              {config::ContextKind::kWindow, false, true});
}

TEST(GlWindow, WindowedWindowsOpenWhereTheConfigPlacesThem) {
  if (std::getenv("DISPLAY") == nullptr) GTEST_SKIP() << "no DISPLAY: run under xvfb-run";
  {
    // A window manager may place windows itself; then there is nothing to check.
    Result<std::unique_ptr<WindowContext>> probe =
        WindowContext::create({{"probe", 16, 16, 37, 23}});
    ASSERT_TRUE(probe.ok()) << probe.error().to_string();
    const ScreenRect at = (*probe)->window_rect(0);
    if (at.x != 37 || at.y != 23) {
      GTEST_SKIP() << "the window system put a window asked for at (37, 23) at (" << at.x << ", "
                   << at.y << "): a window manager overrides positions here";
    }
  }
  config::Config c = testing::load_example("local-2x2.toml", 160, 90);
  c.render.window_origin_x_px = 100;
  c.render.window_origin_y_px = 50;
  Result<std::unique_ptr<WallRenderer>> r = window_renderer(c, {});
  ASSERT_TRUE(r.ok()) << r.error().to_string();
  auto& windows = dynamic_cast<WindowContext&>((*r)->context());
  ASSERT_EQ(windows.window_count(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    const config::TileConfig& t = c.wall.tiles[i];
    const ScreenRect rect = windows.window_rect(i);
    const int want_x = 100 + static_cast<int>(t.canvas_x_px);
    const int want_y = 50 + static_cast<int>(t.canvas_y_px);
    EXPECT_EQ(rect.x, want_x) << t.name;
    EXPECT_EQ(rect.y, want_y) << t.name;
    EXPECT_EQ(rect.width, 160) << t.name;
    EXPECT_EQ(rect.height, 90) << t.name;
  }
}

TEST(GlWindow, FullscreenWindowCoversItsMonitorAndShowsTheTileScaled) {
  if (std::getenv("DISPLAY") == nullptr) GTEST_SKIP() << "no DISPLAY: run under xvfb-run";
  config::Config c = testing::load_example("local-2x2.toml", 160, 90);
  c.render.fullscreen = true;
  c.render.monitor = 0;
  Result<std::unique_ptr<WallRenderer>> r = window_renderer(c, {config::TileId{0}});
  ASSERT_TRUE(r.ok()) << r.error().to_string();
  auto& windows = dynamic_cast<WindowContext&>((*r)->context());
  const std::vector<ScreenRect> monitors = windows.monitors();
  ASSERT_FALSE(monitors.empty());
  ASSERT_GT(monitors[0].width, 0);
  const ScreenRect rect = windows.window_rect(0);
  EXPECT_EQ(rect.x, monitors[0].x);
  EXPECT_EQ(rect.y, monitors[0].y);
  EXPECT_EQ(rect.width, monitors[0].width);
  EXPECT_EQ(rect.height, monitors[0].height);
  ASSERT_TRUE((*r)->render(1.5).ok());
  (*r)->swap();
  const Image& shown = (*r)->window_image(0);
  ASSERT_EQ(shown.width, monitors[0].width);
  ASSERT_EQ(shown.height, monitors[0].height);
  // Nearest-neighbour scaling: the window's centre shows the tile's centre.
  const Image tile = (*r)->read_front(0);
  EXPECT_EQ(channel_difference(shown.at(shown.width / 2, shown.height / 2),
                               tile.at(tile.width / 2, tile.height / 2)),
            0);
}

TEST(GlWindow, AMonitorThatDoesNotExistIsOneLineNamingItAndTheMonitorCount) {
  if (std::getenv("DISPLAY") == nullptr) GTEST_SKIP() << "no DISPLAY: run under xvfb-run";
  config::Config c = testing::load_example("local-2x2.toml", 160, 90);
  c.render.fullscreen = true;
  c.wall.tiles[1].monitor = 5;
  Result<std::unique_ptr<WallRenderer>> r =
      window_renderer(c, {config::TileId{0}, config::TileId{1}});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidInput);
  // Xvfb has exactly one monitor.
  EXPECT_EQ(r.error().to_string(),
            "error: GLFW window context: window 'wallsync r0c1' is fullscreen on monitor 5, but "
            "the display has 1 monitor (index 0)");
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
