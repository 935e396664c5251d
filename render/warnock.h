// Warnock's area-subdivision visibility, in double precision: an independent
// oracle for the GL primitive-ID image of a tile.
//
// A region (a rectangle of pixels, sampled at their centres) is resolved when
//   - no polygon comes within edge_epsilon_px of its centres: background (id 0);
//   - one polygon does: that polygon is point-sampled over the region;
//   - one polygon surrounds every centre by more than edge_epsilon_px and its
//     depth plane is in front of every other candidate's by more than
//     depth_epsilon at the region's corners (depth differences are affine, so
//     the corners bound the whole region): that polygon fills it.
// Otherwise it is split into four (two for one-pixel-wide regions) down to
// single pixels, which are point-sampled (cpu_raster.h: fill rule, nearest
// depth, ambiguous flags). With the margins above, every resolved pixel gets
// exactly the id and flag the brute-force reference gives it.
// With max_depth >= 0, a region at that subdivision depth that is not resolved
// takes the id of the nearest polygon at its centre point: an approximate
// image (flags there are 0; counted in approximate_pixels).
// Image conventions (y down, depth, fill rule, GL flip): see cpu_raster.h.
// Thread safety: pure functions on values.
#pragma once

#include <cstddef>
#include <vector>

#include "render/cpu_raster.h"

namespace wallsync::render {

struct WarnockOptions {
  RasterOptions raster;
  int max_depth = -1;  // subdivision depth limit; < 0: down to single pixels (exact)
};

struct WarnockStats {
  std::size_t regions = 0;             // regions visited
  std::size_t leaf_pixels = 0;         // pixels sampled one by one
  std::size_t approximate_pixels = 0;  // pixels filled at the depth limit
  int deepest = 0;                     // deepest subdivision level reached
};

struct WarnockResult {
  IdImage image;
  WarnockStats stats;
};

WarnockResult warnock_id_image(const std::vector<ScreenPolygon>& polygons, int width, int height,
                               const WarnockOptions& options = {});

// Convenience: project_scene then warnock_id_image.
WarnockResult warnock_id_image(const std::vector<Mesh>& meshes, const std::vector<MeshInstance>& instances,
                               const glm::dmat4& view_projection, int width, int height,
                               const WarnockOptions& options = {});

// Subdivision depth that reaches single pixels: ceil(log2(max(width, height))).
int full_depth(int width, int height);

// Pixels whose ids differ, counting only where `exact` is not ambiguous.
// Requires: same size.
std::size_t count_mismatches(const IdImage& exact, const IdImage& other);
// Same against raw ids, e.g. a GL read-back already passed through flip_rows.
std::size_t count_mismatches(const IdImage& exact, const std::vector<std::uint32_t>& ids_top_first);

}  // namespace wallsync::render
