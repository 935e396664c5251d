// Window placement keys: [render] fullscreen, monitor, window_origin_px and
// the per-tile window_px / monitor overrides of explicit tiles; each error
// with its exact location.
#include <string>

#include <gtest/gtest.h>

#include "config/config_loader.h"
#include "tests/config/config_loader_test_util.h"

namespace wallsync::config {
namespace {

using testing_util::error_of;
using testing_util::kBase;
using testing_util::replace_line;

// kBase ends at line 18; the [render] table starts at line 19, its keys at 20.
std::string with_render(const std::string& keys) {
  return std::string(kBase) + "[render]\n" + keys;
}

// Two explicit tiles; lines 16 and 22 hold per-tile extras (comments by default).
std::string explicit_wall(const std::string& extra0 = "# -", const std::string& extra1 = "# -") {
  return replace_line(replace_line(kBase, 9, ""), 10, R"(
[[wall.tile]]
name = "r0c0"
lower_left = [-1.0, 0.0, -1.0]
lower_right = [1.0, 0.0, -1.0]
upper_left = [-1.0, 2.0, -1.0]
)" + extra0 + R"(
[[wall.tile]]
name = "r0c1"
lower_left = [1.0, 0.0, -1.0]
lower_right = [1.0, 0.0, 1.0]
upper_left = [1.0, 2.0, -1.0]
)" + extra1);
}

TEST(ConfigWindowTest, WithoutPlacementKeysWindowsAreWindowedAtTheCanvasOnMonitorZero) {
  const Result<Config> cfg = parse_config(kBase, "t.toml");
  ASSERT_TRUE(cfg.ok()) << cfg.error().to_string();
  EXPECT_FALSE(cfg->render.fullscreen);
  EXPECT_EQ(cfg->render.monitor, 0);
  EXPECT_EQ(cfg->render.window_origin_x_px, 0);
  EXPECT_EQ(cfg->render.window_origin_y_px, 0);
  for (const TileConfig& tile : cfg->wall.tiles) {
    EXPECT_FALSE(tile.has_window_px) << tile.name;
    EXPECT_EQ(tile.monitor, -1) << tile.name;
  }
}

TEST(ConfigWindowTest, RenderPlacementKeysAreRead) {
  const Result<Config> cfg =
      parse_config(with_render("context = \"window\"\nfullscreen = true\nmonitor = 2\n"
                               "window_origin_px = [-1920, 100]\n"),
                   "t.toml");
  ASSERT_TRUE(cfg.ok()) << cfg.error().to_string();
  EXPECT_EQ(cfg->render.context, ContextKind::kWindow);
  EXPECT_TRUE(cfg->render.fullscreen);
  EXPECT_EQ(cfg->render.monitor, 2);
  EXPECT_EQ(cfg->render.window_origin_x_px, -1920);
  EXPECT_EQ(cfg->render.window_origin_y_px, 100);
}

TEST(ConfigWindowTest, ExplicitTilesKeepTheirWindowOverrides) {
  const Result<Config> cfg =
      parse_config(explicit_wall("window_px = [3840, -20]", "monitor = 1"), "t.toml");
  ASSERT_TRUE(cfg.ok()) << cfg.error().to_string();
  ASSERT_EQ(cfg->wall.tiles.size(), 2u);
  const TileConfig& a = cfg->wall.tiles[0];
  EXPECT_TRUE(a.has_window_px);
  EXPECT_EQ(a.window_x_px, 3840);
  EXPECT_EQ(a.window_y_px, -20);
  EXPECT_EQ(a.monitor, -1);
  const TileConfig& b = cfg->wall.tiles[1];
  EXPECT_FALSE(b.has_window_px);
  EXPECT_EQ(b.monitor, 1);
}

TEST(ConfigWindowTest, MonitorOutOfRangeIsAnErrorAtTheValue) {
  EXPECT_EQ(error_of(with_render("monitor = 64\n")),
            "t.toml:20:11: error: render.monitor = 64 is out of range, expected an integer in "
            "[0, 63]");
  EXPECT_EQ(error_of(with_render("monitor = -1\n")),
            "t.toml:20:11: error: render.monitor = -1 is out of range, expected an integer in "
            "[0, 63]");
  EXPECT_EQ(error_of(explicit_wall("# -", "monitor = 99")),
            "t.toml:22:11: error: wall.tile[1].monitor = 99 is out of range, expected an "
            "integer in [0, 63]");
}

TEST(ConfigWindowTest, WrongTypesAreErrorsAtTheValue) {
  EXPECT_EQ(error_of(with_render("fullscreen = 1\n")),
            "t.toml:20:14: error: render.fullscreen has type integer, expected true or false");
  EXPECT_EQ(error_of(with_render("monitor = \"HDMI-1\"\n")),
            "t.toml:20:11: error: render.monitor has type string, expected an integer in [0, 63]");
  EXPECT_EQ(
      error_of(with_render("window_origin_px = \"0,0\"\n")),
      "t.toml:20:20: error: render.window_origin_px has type string, expected [a, b], each an "
      "integer in [-32767, 32767] px");
}

TEST(ConfigWindowTest, WindowPositionsMustBeTwoScreenCoordinates) {
  EXPECT_EQ(error_of(with_render("window_origin_px = [0]\n")),
            "t.toml:20:20: error: render.window_origin_px has 1 elements, expected [a, b], each "
            "an integer in [-32767, 32767] px");
  EXPECT_EQ(error_of(with_render("window_origin_px = [0, 40000]\n")),
            "t.toml:20:24: error: render.window_origin_px[1] = 40000 is out of range, expected "
            "an integer in [-32767, 32767] px");
  EXPECT_EQ(error_of(explicit_wall("window_px = [1.5, 0]")),
            "t.toml:16:14: error: wall.tile[0].window_px[0] has type float, expected "
            "an integer in [-32767, 32767] px");
}

TEST(ConfigWindowTest, MisspelledPlacementKeysGetSuggestions) {
  EXPECT_EQ(error_of(with_render("window_orign_px = [0, 0]\n")),
            "t.toml:20:1: error: unknown key 'render.window_orign_px' (did you mean "
            "'window_origin_px'?), expected one of backend, context, save_every_frames, "
            "fullscreen, monitor, window_origin_px");
  EXPECT_EQ(error_of(with_render("full_screen = true\n")),
            "t.toml:20:1: error: unknown key 'render.full_screen' (did you mean 'fullscreen'?), "
            "expected one of backend, context, save_every_frames, fullscreen, monitor, "
            "window_origin_px");
  EXPECT_EQ(error_of(explicit_wall("window_pz = [0, 0]")),
            "t.toml:16:1: error: unknown key 'wall.tile[0].window_pz' (did you mean "
            "'window_px'?), expected one of name, lower_left, lower_right, upper_left, "
            "canvas_px, window_px, monitor");
}

}  // namespace
}  // namespace wallsync::config
