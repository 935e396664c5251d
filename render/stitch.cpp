#include "render/stitch.h"

#include <algorithm>
#include <cstring>

#include "config/wall_geometry.h"

namespace wallsync::render {

Result<Image> stitch_tiles(const config::Config& config, const std::vector<Image>& tiles,
                           Rgba8 bezel, const std::vector<std::string>& files) {
  if (tiles.size() != config.wall.tiles.size()) {
    return make_error(ErrorCode::kInvalidInput, std::to_string(tiles.size()) +
                                                    " tile images for a wall of " +
                                                    std::to_string(config.wall.tiles.size()) + " tiles");
  }
  Image canvas(static_cast<int>(config.wall.canvas_width_px), static_cast<int>(config.wall.canvas_height_px),
               bezel);
  for (std::uint32_t i = 0; i < tiles.size(); ++i) {
    const config::PixelRect r = config::tile_pixel_rect(config, config::TileId{i});
    const Image& img = tiles[i];
    const std::string& name = config.wall.tiles[i].name;
    const SourceLocation from =
        i < files.size() ? SourceLocation{files[i], 0, 0} : SourceLocation{};
    if (img.width != r.width || img.height != r.height) {
      return make_error(ErrorCode::kInvalidInput,
                        "tile " + name + " image is " + std::to_string(img.width) + "x" +
                            std::to_string(img.height) + ", expected " + std::to_string(r.width) +
                            "x" + std::to_string(r.height),
                        from);
    }
    if (r.x < 0 || r.y < 0 || r.x + r.width > canvas.width || r.y + r.height > canvas.height) {
      return make_error(ErrorCode::kInvalidInput, "tile " + name + " lies outside the canvas");
    }
    for (int y = 0; y < img.height; ++y) {
      std::memcpy(&canvas.rgba[4 * (std::size_t(r.y + y) * canvas.width + r.x)],
                  &img.rgba[4 * std::size_t(y) * img.width], 4 * std::size_t(img.width));
    }
  }
  return canvas;
}

Status check_tile_pattern(const std::string& pattern) {
  if (pattern.find("{tile}") != std::string::npos) return {};
  return make_error(ErrorCode::kInvalidInput,
                    "tile image pattern '" + pattern +
                        "' must contain {tile} (replaced by each tile's name, e.g. out/{tile}.png)");
}

Result<Image> stitch_tile_files(const config::Config& config, const std::string& pattern, Rgba8 bezel) {
  if (Status s = check_tile_pattern(pattern); !s) return s.error();
  std::vector<Image> images;
  std::vector<std::string> files;
  for (const config::TileConfig& t : config.wall.tiles) {
    std::string path = pattern;
    for (std::size_t at; (at = path.find("{tile}")) != std::string::npos;) path.replace(at, 6, t.name);
    Result<Image> img = read_png(path);
    if (!img) return img.error();
    images.push_back(std::move(img).value());
    files.push_back(path);
  }
  return stitch_tiles(config, images, bezel, files);
}

}  // namespace wallsync::render
