#include "render/image.h"

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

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

TEST(ImageTest, WritePngReportsAFullDisk) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  Status s = write_png(Image(8, 8, {1, 2, 3, 255}), "/dev/full");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kIo);
  EXPECT_EQ(s.error().where.file, "/dev/full");
  EXPECT_NE(s.error().message.find(std::strerror(ENOSPC)), std::string::npos)
      << s.error().to_string();
}

// Noise does not compress, so its PNG is about 4 bytes per pixel.
Image noise(int w, int h) {
  Image img(w, h);
  std::uint32_t x = 12345;
  for (std::uint8_t& c : img.rgba) {
    x = x * 1664525u + 1013904223u;
    c = static_cast<std::uint8_t>(x >> 24);
  }
  return img;
}

TEST(ImageTest, AWriteThatFailsHalfwayKeepsThePreviousPngAndNoTemporaryFile) {
  const std::string dir = testing::temp_dir();
  const std::string path = dir + "/tile.png";
  const Image before(4, 4, {9, 8, 7, 255});
  ASSERT_TRUE(write_png(before, path).ok());
  // A file size limit makes write() fail with EFBIG part way, like a disk
  // filling up, and works even as root (unlike a read-only folder).
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  rlimit small = old;
  small.rlim_cur = 4096;
  void (*old_handler)(int) = std::signal(SIGXFSZ, SIG_IGN);
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  Status s = write_png(noise(64, 64), path);
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);

  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kIo);
  EXPECT_EQ(s.error().where.file, path);
  EXPECT_NE(s.error().message.find(std::strerror(EFBIG)), std::string::npos)
      << s.error().to_string();
  Result<Image> back = read_png(path);
  ASSERT_TRUE(back.ok()) << back.error().to_string();
  EXPECT_EQ(back->rgba, before.rgba);
  int entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    ++entries;
    EXPECT_EQ(e.path().filename(), "tile.png");
  }
  EXPECT_EQ(entries, 1);
}

TEST(ImageTest, ReplacingAPngKeepsItsPermissions) {
  const std::string path = testing::temp_dir() + "/tile.png";
  ASSERT_TRUE(write_png(Image(4, 4), path).ok());
  ASSERT_EQ(::chmod(path.c_str(), 0640), 0);
  ASSERT_TRUE(write_png(Image(2, 2), path).ok());
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0640u);
}

TEST(ImageTest, AWritablePngInAFolderThatIsNotIsOverwrittenInPlace) {
  const std::string top = testing::temp_dir();
  const std::string dir = top + "/locked";
  const std::string path = dir + "/tile.png";
  ASSERT_EQ(::mkdir(dir.c_str(), 0755), 0);
  ASSERT_TRUE(write_png(Image(4, 4), path).ok());
  // Root may create files anywhere: the write runs as "nobody", owner of both.
  const bool root = ::geteuid() == 0;
  if (root) {
    ASSERT_EQ(::chmod(top.c_str(), 0711), 0);  // "nobody" must reach the folder
    ASSERT_EQ(::chown(dir.c_str(), 65534, 65534), 0);
    ASSERT_EQ(::chown(path.c_str(), 65534, 65534), 0);
  }
  ASSERT_EQ(::chmod(dir.c_str(), 0555), 0);
  EXPECT_EXIT(
      {
        if (root && (::setgid(65534) != 0 || ::setuid(65534) != 0)) std::_Exit(3);
        const Status written = write_png(Image(2, 3, {1, 2, 3, 255}), path);
        if (!written.ok()) std::fprintf(stderr, "%s\n", written.error().to_string().c_str());
        std::_Exit(written.ok() ? 0 : 1);
      },
      ::testing::ExitedWithCode(0), "");
  ::chmod(dir.c_str(), 0755);
  const Result<Image> back = read_png(path);
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->height, 3);
}

TEST(ImageTest, WritePngIntoAMissingFolderNamesTheOsError) {
  Status s = write_png(Image(2, 2), "/nonexistent/x.png");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kIo);
  EXPECT_EQ(
      s.error().to_string(),
      std::string("/nonexistent/x.png: error: cannot write PNG file: ") + std::strerror(ENOENT));
}

TEST(ImageTest, ReadingAMissingPngNamesTheFileAndTheOsError) {
  Result<Image> r = read_png("/nonexistent/x.png");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().where.file, "/nonexistent/x.png");
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidInput);
  EXPECT_EQ(r.error().to_string(),
            std::string("/nonexistent/x.png: error: cannot open PNG file: ") + std::strerror(ENOENT));
}

TEST(ImageTest, ReadingADirectoryAsAPngGivesTheOsError) {
  const std::string dir = testing::temp_dir();
  Result<Image> r = read_png(dir);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().to_string(), dir + ": error: cannot read PNG file: " + std::strerror(EISDIR));
}

TEST(ImageTest, ReadingAnUnreadablePngGivesTheOsError) {
  const std::string top = testing::temp_dir();
  const std::string path = top + "/locked.png";
  ASSERT_TRUE(write_png(Image(2, 2), path).ok());
  ASSERT_EQ(::chmod(path.c_str(), 0), 0);
  ASSERT_EQ(::chmod(top.c_str(), 0711), 0);  // "nobody" must reach the file
  // Root reads any file: the read runs as "nobody", who may not.
  EXPECT_EXIT(
      {
        if (::geteuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0)) std::_Exit(3);
        const Result<Image> r = read_png(path);
        const std::string expected = path + ": error: cannot open PNG file: " + std::strerror(EACCES);
        if (r.ok() || r.error().to_string() != expected)
          std::fprintf(stderr, "%s\n", r.ok() ? "read it" : r.error().to_string().c_str());
        std::_Exit(!r.ok() && r.error().to_string() == expected ? 0 : 1);
      },
      ::testing::ExitedWithCode(0), "");
}

// The decoder's own words ("bad png sig", "bad dist") mean little alone.
TEST(ImageTest, AFileThatIsNotAPngSaysSoWithTheDecodersReason) {
  const std::string text = testing::temp_dir() + "/text.png";
  std::FILE* f = std::fopen(text.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  std::fputs("hello, not a picture\n", f);
  std::fclose(f);
  Result<Image> a = read_png(text);
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.error().where.file, text);
  EXPECT_EQ(a.error().message.rfind("not a valid PNG file (", 0), 0u) << a.error().to_string();
  EXPECT_EQ(a.error().message.back(), ')');

  // A real PNG cut short: the header is fine, the pixels are not there.
  const std::string cut = testing::temp_dir() + "/cut.png";
  ASSERT_TRUE(write_png(noise(32, 32), cut).ok());
  std::filesystem::resize_file(cut, 200);
  Result<Image> b = read_png(cut);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error().where.file, cut);
  EXPECT_EQ(b.error().message.rfind("not a valid PNG file (", 0), 0u) << b.error().to_string();
}

TEST(ImageTest, MakeOpaqueSetsEveryAlphaAndKeepsTheColour) {
  Image img(3, 2, {10, 20, 30, 214});
  img.set(1, 1, {1, 2, 3, 0});
  make_opaque(img);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x) EXPECT_EQ(img.at(x, y).a, 255);
  EXPECT_EQ(img.at(1, 1), (Rgba8{1, 2, 3, 255}));
  EXPECT_EQ(img.at(0, 0), (Rgba8{10, 20, 30, 255}));
}

TEST(ImageTest, ChannelDifferenceIsTheLargestRgbDifference) {
  EXPECT_EQ(channel_difference({10, 20, 30, 255}, {12, 10, 31, 0}), 10);
  EXPECT_EQ(channel_difference({1, 2, 3, 4}, {1, 2, 3, 200}), 0);
}

}  // namespace
}  // namespace wallsync::render
