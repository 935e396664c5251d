#include "render/image.h"

#include <gtest/gtest.h>

#include "tests/render/test_configs.h"

namespace wallsync::render {
namespace {

TEST(ImageTest, PngRoundTripKeepsEveryPixel) {
  Image img(5, 3);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 5; ++x) img.set(x, y, {std::uint8_t(x * 40), std::uint8_t(y * 90), 7, 255});
  const std::string path = testing::temp_dir() + "/a.png";
  ASSERT_TRUE(write_png(img, path).ok());
  Result<Image> back = read_png(path);
  ASSERT_TRUE(back.ok()) << back.error().to_string();
  EXPECT_EQ(back->width, 5);
  EXPECT_EQ(back->height, 3);
  EXPECT_EQ(back->rgba, img.rgba);
}

TEST(ImageTest, ReadingAMissingPngNamesTheFile) {
  Result<Image> r = read_png("/nonexistent/x.png");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().where.file, "/nonexistent/x.png");
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidInput);
}

TEST(ImageTest, ChannelDifferenceIsTheLargestRgbDifference) {
  EXPECT_EQ(channel_difference({10, 20, 30, 255}, {12, 10, 31, 0}), 10);
  EXPECT_EQ(channel_difference({1, 2, 3, 4}, {1, 2, 3, 200}), 0);
}

}  // namespace
}  // namespace wallsync::render
