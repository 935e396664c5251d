#include "render/image.h"

#include <algorithm>
#include <cstdlib>

#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image_write.h>
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#include <stb/stb_image.h>

namespace wallsync::render {

Image::Image(int w, int h, Rgba8 fill) : width(w), height(h), rgba(4 * std::size_t(w) * h) {
  for (std::size_t i = 0; i < rgba.size(); i += 4) {
    rgba[i] = fill.r;
    rgba[i + 1] = fill.g;
    rgba[i + 2] = fill.b;
    rgba[i + 3] = fill.a;
  }
}

Rgba8 Image::at(int x, int y) const {
  const std::size_t i = 4 * (std::size_t(y) * width + x);
  return {rgba[i], rgba[i + 1], rgba[i + 2], rgba[i + 3]};
}

void Image::set(int x, int y, Rgba8 c) {
  const std::size_t i = 4 * (std::size_t(y) * width + x);
  rgba[i] = c.r;
  rgba[i + 1] = c.g;
  rgba[i + 2] = c.b;
  rgba[i + 3] = c.a;
}

int channel_difference(Rgba8 a, Rgba8 b) {
  return std::max({std::abs(a.r - b.r), std::abs(a.g - b.g), std::abs(a.b - b.b)});
}

Status write_png(const Image& image, const std::string& path) {
  if (image.empty()) return make_error(ErrorCode::kInvalidInput, "empty image", {path, 0, 0});
  if (stbi_write_png(path.c_str(), image.width, image.height, 4, image.rgba.data(),
                     image.width * 4) == 0) {
    return make_error(ErrorCode::kIo, "cannot write PNG file", {path, 0, 0});
  }
  return {};
}

Result<Image> read_png(const std::string& path) {
  int w = 0, h = 0, channels = 0;
  stbi_uc* data = stbi_load(path.c_str(), &w, &h, &channels, 4);
  if (data == nullptr) {
    const char* why = stbi_failure_reason();
    return make_error(ErrorCode::kInvalidInput,
                      std::string("cannot read PNG file: ") + (why ? why : "unknown reason"),
                      {path, 0, 0});
  }
  Image out;
  out.width = w;
  out.height = h;
  out.rgba.assign(data, data + 4 * std::size_t(w) * h);
  stbi_image_free(data);
  return out;
}

}  // namespace wallsync::render
