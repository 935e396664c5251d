#include "render/stitch.h"

#include <gtest/gtest.h>

#include "config/wall_geometry.h"
#include "tests/render/test_configs.h"

namespace wallsync::render {
namespace {

config::Config two_by_one_with_bezel() {
  config::Config c;
  c.display.width_px = 4;
  c.display.height_px = 2;
  c.wall.is_grid = true;
  c.wall.rows = 1;
  c.wall.columns = 2;
  c.wall.tile_width_m = 1.0;
  c.wall.tile_height_m = 0.5;
  c.wall.bezel_x_m = 0.5;  // 2 px at 4 px/m
  config::layout_grid(c.wall, c.display);
  return c;
}

TEST(StitchTest, PlacesTilesAtTheirCanvasOriginsWithBezelGaps) {
  const config::Config c = two_by_one_with_bezel();
  ASSERT_EQ(c.wall.canvas_width_px, 10);
  ASSERT_EQ(c.wall.canvas_height_px, 2);
  const Image left(4, 2, {255, 0, 0, 255});
  Image right(4, 2, {0, 255, 0, 255});
  right.set(0, 1, {0, 0, 255, 255});  // bottom-left pixel marks orientation
  Result<Image> wall = stitch_tiles(c, {left, right}, {9, 9, 9, 255});
  ASSERT_TRUE(wall.ok()) << wall.error().to_string();
  EXPECT_EQ(wall->at(0, 0), (Rgba8{255, 0, 0, 255}));
  EXPECT_EQ(wall->at(3, 1), (Rgba8{255, 0, 0, 255}));
  EXPECT_EQ(wall->at(4, 0), (Rgba8{9, 9, 9, 255}));
  EXPECT_EQ(wall->at(5, 1), (Rgba8{9, 9, 9, 255}));
  EXPECT_EQ(wall->at(6, 1), (Rgba8{0, 0, 255, 255}));
  EXPECT_EQ(wall->at(9, 0), (Rgba8{0, 255, 0, 255}));
}

TEST(StitchTest, RefusesATileImageOfTheWrongSizeNamingTheTile) {
  const config::Config c = two_by_one_with_bezel();
  Result<Image> wall = stitch_tiles(c, {Image(4, 2), Image(3, 2)});
  ASSERT_FALSE(wall.ok());
  EXPECT_NE(wall.error().message.find("r0c1"), std::string::npos) << wall.error().message;
}

TEST(StitchTest, ReadsTileFilesByPattern) {
  const config::Config c = two_by_one_with_bezel();
  const std::string dir = testing::temp_dir();
  ASSERT_TRUE(write_png(Image(4, 2, {1, 2, 3, 255}), dir + "/r0c0.png").ok());
  ASSERT_TRUE(write_png(Image(4, 2, {4, 5, 6, 255}), dir + "/r0c1.png").ok());
  Result<Image> wall = stitch_tile_files(c, dir + "/{tile}.png");
  ASSERT_TRUE(wall.ok()) << wall.error().to_string();
  EXPECT_EQ(wall->at(9, 1), (Rgba8{4, 5, 6, 255}));
  Result<Image> missing = stitch_tile_files(c, dir + "/none-{tile}.png");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().where.file, dir + "/none-r0c0.png");
  // A tile file of the wrong size is named, not only its tile.
  ASSERT_TRUE(write_png(Image(3, 2, {4, 5, 6, 255}), dir + "/r0c1.png").ok());
  Result<Image> small = stitch_tile_files(c, dir + "/{tile}.png");
  ASSERT_FALSE(small.ok());
  EXPECT_EQ(small.error().to_string(),
            dir + "/r0c1.png: error: tile r0c1 image is 3x2, expected 4x2");
}

// Without {tile} every tile read the same file: a wall of one image, quietly.
TEST(StitchTest, APatternWithoutTileIsRefusedBeforeAnyFileIsRead) {
  const config::Config c = two_by_one_with_bezel();
  const std::string dir = testing::temp_dir();
  ASSERT_TRUE(write_png(Image(4, 2, {1, 2, 3, 255}), dir + "/r0c0.png").ok());
  Result<Image> wall = stitch_tile_files(c, dir + "/r0c0.png");
  ASSERT_FALSE(wall.ok());
  EXPECT_EQ(wall.error().code, ErrorCode::kInvalidInput);  // exit 2 in wallsync-node
  EXPECT_EQ(wall.error().to_string(), "error: tile image pattern '" + dir +
                                          "/r0c0.png' must contain {tile} (replaced by each tile's "
                                          "name, e.g. out/{tile}.png)");
  EXPECT_TRUE(check_tile_pattern("st/{tile}.png").ok());
  EXPECT_FALSE(check_tile_pattern("st/{tile.png").ok());
}

}  // namespace
}  // namespace wallsync::render
