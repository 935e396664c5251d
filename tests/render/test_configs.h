// Configs and comparisons shared by the render tests.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "config/config.h"
#include "config/result.h"
#include "render/image.h"

namespace wallsync::render {
class WallRenderer;
}

namespace wallsync::render::testing {

// Loads config/examples/<name> and shrinks every tile to width × height
// pixels (canvas positions scaled with it), so the GL tests stay fast.
config::Config load_example(const std::string& name, std::uint32_t width, std::uint32_t height);

// A one-tile wall with explicit corners; used for views the examples lack.
config::Config one_tile_config(const glm::dvec3& pa, const glm::dvec3& pb, const glm::dvec3& pc,
                               const glm::dvec3& eye, std::uint32_t width, std::uint32_t height);

struct Comparison {
  long compared = 0;        // pixels compared (inside tiles, away from edges)
  long near_edge = 0;       // pixels skipped: within 1 px of a primitive edge
  long mismatched = 0;      // compared pixels whose colours differ by more than the tolerance
  int max_difference = 0;   // largest channel difference among compared pixels
};

// Compares `a` and `b` inside the canvas rectangles of the config's tiles.
// A pixel is near an edge when any pixel of its 3×3 neighbourhood has a
// different primitive id in `ids_a` or in `ids_b` than its own.
Comparison compare_away_from_edges(const config::Config& config, const Image& a, const Image& b,
                                   const std::vector<std::uint32_t>& ids_a,
                                   const std::vector<std::uint32_t>& ids_b, int tolerance);

// One eye of the stitching proof: the renderer's front buffers of every tile
// (with primitive ids) stitched into the canvas, against render_canvas() at
// `scene_time_s`, compared away from edges. Requires: the renderer was made
// with ids and has swapped a frame rendered at `scene_time_s`.
struct StitchProof {
  Comparison comparison;
  std::vector<std::uint32_t> reference_ids;
};
Result<StitchProof> compare_stitched_tiles(WallRenderer& renderer, const config::Config& config,
                                           double scene_time_s, int eye, int tolerance);

// A fresh folder under TMPDIR, removed with everything in it when the test
// program exits (a failed test's too: its messages name the files it used).
std::string temp_dir();

}  // namespace wallsync::render::testing
