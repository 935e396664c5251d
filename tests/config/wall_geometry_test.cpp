// Grid layout, explicit canvases, eyes and config validation of the wall geometry.
#include "config/wall_geometry.h"

#include <cmath>

#include <gtest/gtest.h>

#include "tests/config/geometry_test_util.h"

namespace wallsync::config {
namespace {

using testing::GridSpec;
using testing::make_grid_config;

// Corners are sums of a handful of products of exact-ish decimals: 1e-12 m is
// a few thousand ulps at these magnitudes and far below any physical meaning.
constexpr double kTolM = 1e-12;

void expect_near(const glm::dvec3& a, const glm::dvec3& b, double tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

TEST(WallLayoutTest, GridNamesTilesRowMajorFromTheTop) {
  GridSpec s;
  s.rows = 2;
  s.columns = 3;
  const Config c = make_grid_config(s);
  ASSERT_EQ(c.wall.tiles.size(), 6u);
  const char* names[] = {"r0c0", "r0c1", "r0c2", "r1c0", "r1c1", "r1c2"};
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(c.wall.tiles[i].name, names[i]);
    EXPECT_EQ(c.wall.tiles[i].row, i / 3);
    EXPECT_EQ(c.wall.tiles[i].column, i % 3);
  }
  // Row 0 is the top row: higher in the room than row 1.
  EXPECT_GT(c.wall.tiles[0].pa.y, c.wall.tiles[3].pa.y);
  EXPECT_DOUBLE_EQ(c.wall.tiles[0].pa.y, c.wall.tiles[3].pc.y);  // no bezel: edges touch
}

TEST(WallLayoutTest, GridCornersAreTheActiveAreasAroundTheCenter) {
  GridSpec s;
  s.rows = 2;
  s.columns = 2;
  s.tile_width_m = 1.2;
  s.tile_height_m = 0.7;
  s.bezel_x_m = 0.02;
  s.bezel_y_m = 0.04;
  s.center_m = {0.5, 2.0, -1.0};
  const Config c = make_grid_config(s);
  // Total 2.42 m x 1.44 m; r0c1's active area spans x [0.01, 1.21], y [0.02, 0.72] around the
  // center.
  const TileConfig& t = c.wall.tiles[1];
  expect_near(t.pa, {0.51, 2.02, -1.0}, kTolM);
  expect_near(t.pb, {1.71, 2.02, -1.0}, kTolM);
  expect_near(t.pc, {0.51, 2.72, -1.0}, kTolM);
  const TileConfig& u = c.wall.tiles[2];  // r1c0
  expect_near(u.pa, {-0.71, 1.28, -1.0}, kTolM);
  expect_near(u.pc, {-0.71, 1.98, -1.0}, kTolM);
}

TEST(WallLayoutTest, CanvasIncludesBezelsRoundedToWholePixels) {
  GridSpec s;
  s.rows = 2;
  s.columns = 3;
  s.width_px = 1920;
  s.height_px = 1080;
  s.tile_width_m = 1.0;   // 1920 px/m
  s.tile_height_m = 0.5;  // 2160 px/m
  s.bezel_x_m = 0.0123;   // 23.616 px
  s.bezel_y_m = 0.0031;   // 6.696 px
  const Config c = make_grid_config(s);
  // Column origins: 0, 1920 + round(23.616) = 1944, 3840 + round(47.232) = 3887.
  EXPECT_EQ(c.wall.tiles[0].canvas_x_px, 0);
  EXPECT_EQ(c.wall.tiles[1].canvas_x_px, 1944);
  EXPECT_EQ(c.wall.tiles[2].canvas_x_px, 3887);
  // Row origins: 0, 1080 + round(6.696) = 1087.
  EXPECT_EQ(c.wall.tiles[3].canvas_y_px, 1087);
  EXPECT_EQ(c.wall.tiles[5].canvas_x_px, 3887);
  EXPECT_EQ(c.wall.canvas_width_px, 3887 + 1920);
  EXPECT_EQ(c.wall.canvas_height_px, 1087 + 1080);
  const PixelRect r = tile_pixel_rect(c, TileId{4});
  EXPECT_EQ(r.x, 1944);
  EXPECT_EQ(r.y, 1087);
  EXPECT_EQ(r.width, 1920);
  EXPECT_EQ(r.height, 1080);
}

TEST(WallLayoutTest, CanvasWithoutBezelsIsTheTilesSideBySide) {
  GridSpec s;
  s.rows = 3;
  s.columns = 4;
  s.width_px = 1366;
  s.height_px = 768;
  const Config c = make_grid_config(s);
  EXPECT_EQ(c.wall.canvas_width_px, 4 * 1366);
  EXPECT_EQ(c.wall.canvas_height_px, 3 * 768);
  EXPECT_EQ(c.wall.tiles[11].canvas_x_px, 3 * 1366);
  EXPECT_EQ(c.wall.tiles[11].canvas_y_px, 2 * 768);
}

TEST(WallLayoutTest, YawTurnsTheWallAboutTheVerticalAxis) {
  GridSpec s;
  s.tile_width_m = 2.0;
  s.tile_height_m = 1.0;
  s.center_m = {0.0, 1.0, 0.0};
  s.yaw_deg = 90.0;  // faces +x, its right axis is -z
  const Config c = make_grid_config(s);
  const TileConfig& t = c.wall.tiles[0];
  expect_near(t.pa, {0.0, 0.5, 1.0}, kTolM);
  expect_near(t.pb, {0.0, 0.5, -1.0}, kTolM);
  expect_near(t.pc, {0.0, 1.5, 1.0}, kTolM);
  const glm::dvec3 normal = glm::normalize(glm::cross(t.pb - t.pa, t.pc - t.pa));
  expect_near(normal, {1.0, 0.0, 0.0}, kTolM);
}

TEST(WallLayoutTest, PositivePitchTiltsTheTopTowardsTheViewer) {
  GridSpec s;
  s.tile_width_m = 2.0;
  s.tile_height_m = 1.0;
  s.center_m = {0.0, 1.0, 0.0};
  s.pitch_deg = 30.0;
  const Config c = make_grid_config(s);
  const TileConfig& t = c.wall.tiles[0];
  const double h = 0.5 * std::sin(glm::radians(30.0));
  const double v = 0.5 * std::cos(glm::radians(30.0));
  expect_near(t.pa, {-1.0, 1.0 - v, -h}, kTolM);
  expect_near(t.pb, {1.0, 1.0 - v, -h}, kTolM);
  expect_near(t.pc, {-1.0, 1.0 + v, h}, kTolM);
}

TEST(WallLayoutTest, ExplicitCanvasEnclosesEveryTileFromTheOrigin) {
  Config c;
  c.wall.is_grid = false;
  c.display.width_px = 1000;
  c.display.height_px = 800;
  TileConfig a;
  a.canvas_x_px = 0;
  a.canvas_y_px = 100;
  TileConfig b;
  b.canvas_x_px = 1500;
  b.canvas_y_px = 0;
  c.wall.tiles = {a, b};
  layout_canvas(c.wall, c.display);
  EXPECT_EQ(c.wall.canvas_width_px, 2500);
  EXPECT_EQ(c.wall.canvas_height_px, 900);
}

TEST(WallLayoutTest, StereoEyesSitHalfTheSeparationAlongTheRightAxis) {
  Config c;
  c.viewer.eye_m = {0.3, 1.6, 2.5};
  c.viewer.right = {0.0, 0.0, -1.0};
  c.display.eye_separation_m = 0.064;
  expect_near(eye_position(c, Eye::kCenter), {0.3, 1.6, 2.5}, 0.0);
  expect_near(eye_position(c, Eye::kLeft), {0.3, 1.6, 2.532}, kTolM);
  expect_near(eye_position(c, Eye::kRight), {0.3, 1.6, 2.468}, kTolM);
}

TEST(WallLayoutTest, ValidGridPassesValidation) {
  GridSpec s;
  s.rows = 2;
  s.columns = 2;
  Config c = make_grid_config(s);
  c.display.stereo = StereoMode::kQuad;
  EXPECT_TRUE(validate_views(c).ok());
}

TEST(WallLayoutTest, EyeBehindATileIsAnErrorNamingTheTile) {
  GridSpec s;
  s.eye_m = {0.0, 1.5, -2.0};  // the wall faces +z
  Config c = make_grid_config(s);
  c.wall.tiles[0].where = {"wall.toml", 12, 3};
  const Status st = validate_views(c);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().code, ErrorCode::kInvalidInput);
  EXPECT_EQ(st.error().where.line, 12);
  EXPECT_NE(st.error().message.find("tile 'r0c0'"), std::string::npos);
  EXPECT_NE(st.error().message.find("not in front of the screen"), std::string::npos);
  EXPECT_EQ(st.error().to_string().rfind("wall.toml:12:3: error: tile 'r0c0'", 0), 0u);
}

TEST(WallLayoutTest, OnlyTheStereoEyeInThePlaneIsReported) {
  GridSpec s;
  s.eye_m = {0.0, 1.5, 0.03};
  Config c = make_grid_config(s);
  c.viewer.right = {0.0, 0.0, 1.0};     // eyes at z = 0.0625 and z = -0.0025: behind
  EXPECT_TRUE(validate_views(c).ok());  // mono: only the centre eye counts
  c.display.stereo = StereoMode::kQuad;
  const Status st = validate_views(c);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("the left eye"), std::string::npos);
}

TEST(WallLayoutTest, CollinearOrNonFiniteExplicitCornersAreErrors) {
  Config c;
  c.wall.is_grid = false;
  TileConfig t;
  t.name = "front";
  t.pa = {0, 0, 0};
  t.pb = {1, 0, 0};
  t.pc = {2, 0, 0};
  c.wall.tiles = {t};
  Status st = validate_views(c);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("collinear"), std::string::npos);
  c.wall.tiles[0].pc = {0, std::nan(""), 0};
  st = validate_views(c);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("not finite"), std::string::npos);
}

TEST(WallLayoutTest, BadNearFarIsAnError) {
  Config c = make_grid_config(GridSpec{});
  c.viewer.near_m = 10.0;
  c.viewer.far_m = 1.0;
  const Status st = validate_views(c);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("near"), std::string::npos);
}

TEST(WallLayoutDeathTest, FullWallViewOfAnExplicitWallIsABug) {
  Config c;
  c.wall.is_grid = false;
  EXPECT_DEATH(full_wall_view(c), "full_wall_view on an explicit-corner wall");
}

TEST(WallLayoutDeathTest, KooimaViewOfCollinearCornersIsABug) {
  EXPECT_DEATH(kooima_view({0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {0, 0, 1}, 0.1, 10.0), "collinear");
}

}  // namespace
}  // namespace wallsync::config
