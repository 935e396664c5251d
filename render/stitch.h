// Assembles tile images into the wall canvas, bezel gaps included.
//
// Each tile image is copied to its canvas rectangle (config::tile_pixel_rect);
// everything else is the bezel colour. Sizes must match the config: a tile
// image of the wrong size is an Error naming the tile.
// Thread safety: pure functions.
#pragma once

#include <string>
#include <vector>

#include "config/config.h"
#include "config/result.h"
#include "render/image.h"

namespace wallsync::render {

// `tiles[i]` is the image of config tile i; `files[i]`, when given, the
// file it came from, which an error about that image names.
Result<Image> stitch_tiles(const config::Config& config, const std::vector<Image>& tiles,
                           Rgba8 bezel = {0, 0, 0, 255},
                           const std::vector<std::string>& files = {});

// Ok when `pattern` contains "{tile}"; otherwise a kInvalidInput Error saying
// it must (without it every tile would show the same image, quietly).
Status check_tile_pattern(const std::string& pattern);

// Reads one PNG per tile from `pattern` with "{tile}" replaced by the tile's
// name (e.g. "out/{tile}.png") and stitches them. Checks the pattern first
// (check_tile_pattern).
Result<Image> stitch_tile_files(const config::Config& config, const std::string& pattern,
                                Rgba8 bezel = {0, 0, 0, 255});

}  // namespace wallsync::render
