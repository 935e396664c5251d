// RGBA8 images on the CPU: read-backs, PNG files, stitched wall canvases.
//
// Rows are stored top row first (PNG and canvas order; GL read-backs are
// flipped on the way in). Pixel (x, y) is at rgba[4 * (y * width + x)].
// PNG errors are values naming the file. Thread safety: plain values.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "config/result.h"

namespace wallsync::render {

struct Rgba8 {
  std::uint8_t r = 0, g = 0, b = 0, a = 255;
  friend bool operator==(Rgba8, Rgba8) = default;
};

struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;  // 4 * width * height

  Image() = default;
  Image(int w, int h, Rgba8 fill = {});
  Rgba8 at(int x, int y) const;
  void set(int x, int y, Rgba8 c);
  bool empty() const { return width == 0 || height == 0; }
};

// Sets every pixel's alpha to 255. Images for display are opaque, but blending
// (a mirror's tint) leaves the framebuffer's alpha below 255, which a PNG viewer
// would show as see-through.
void make_opaque(Image& image);

// Largest per-channel absolute difference (RGB; alpha ignored) at one pixel.
int channel_difference(Rgba8 a, Rgba8 b);

// Writes through a temporary file renamed over `path`, so a failed write (a
// full disk) is a kIo Error and never leaves a truncated PNG there. A path
// that is not a regular file (a device, FIFO or symlink) is written in place.
Status write_png(const Image& image, const std::string& path);
// Errors name the file: the OS's reason for a missing or unreadable one, "not
// a valid PNG file (<decoder's reason>)" for anything else.
Result<Image> read_png(const std::string& path);

}  // namespace wallsync::render
