// The GL primitive-ID image against the Warnock oracle.
//
// The stencil pipeline's ambient pass writes every visible triangle's id
// (depth LESS, back faces culled). Warnock's subdivision in double precision
// gives the id the GL fill rule must give at each pixel centre, and flags the
// pixels whose answer hangs on rounding: a centre within edge_epsilon_px of
// an edge of a candidate polygon, or two depths within depth_epsilon. Away
// from those the ids must be equal; at those they may differ. Both counts
// are asserted: zero mismatches outside the flagged pixels, and a flagged
// set that is small but not empty (the oracle does look at edges).
#include <cstdio>

#include <algorithm>

#include <gtest/gtest.h>

#include "render/builtin_scene.h"
#include "render/view_setup.h"
#include "render/warnock.h"
#include "tests/render/stencil_test_util.h"
#include "tests/render/test_configs.h"

namespace wallsync::render {
namespace {

TEST(GlWarnockVsGl, GlIdsEqualWarnockIdsExceptAtFlaggedPixels) {
  Result<Scene> made = make_builtin_scene("courtyard");
  ASSERT_TRUE(made.ok());
  Scene scene = std::move(made).value();
  scene.mirrors.clear();  // the oracle knows triangles, not reflections
  const config::Config c = testing::load_example("local-2x2.toml", 200, 120);
  testing::StencilRig rig = testing::make_rig(c, scene);
  ASSERT_TRUE(rig.renderer);
  const double t = 1.5;
  ASSERT_TRUE(rig.renderer->render(t).ok());
  rig.renderer->swap();
  std::vector<MeshInstance> placed = scene.instances;
  for (std::size_t i = 0; i < placed.size(); ++i) placed[i].model = scene.model_at(i, t);
  // Flagged pixels are where the two rasterisers may break ties differently:
  // a pixel centre within ε of an edge, or two depths within ε. Both kinds are
  // counted, with how many of them GL resolves differently.
  long total_pixels = 0, edge = 0, edge_mismatch = 0, depth = 0, depth_mismatch = 0;
  for (std::size_t tile = 0; tile < rig.renderer->tile_count(); ++tile) {
    const ViewSetup setup = tile_view_setup(c, rig.renderer->tile_id(tile), config::Eye::kCenter);
    const std::vector<std::uint32_t> gl = rig.renderer->read_front_ids(tile);
    WarnockOptions o;
    o.raster.cull_back_faces = true;
    const WarnockResult w = warnock_id_image(
        scene.meshes, placed, glm::dmat4(setup.projection * setup.view), 200, 120, o);
    ASSERT_EQ(gl.size(), w.image.ids.size());
    long mismatched = 0;
    for (std::size_t i = 0; i < gl.size(); ++i) {
      const bool differ = gl[i] != w.image.ids[i];
      const std::uint8_t why = w.image.ambiguous[i];
      if (why & kAmbiguousEdge) {
        ++edge;
        edge_mismatch += differ;
      }
      if (why & kAmbiguousDepth) {
        ++depth;
        depth_mismatch += differ;
      }
      if (why == 0) mismatched += differ;
    }
    std::printf("tile %zu: %zu pixels, %ld differ away from flagged pixels\n", tile, gl.size(),
                mismatched);
    EXPECT_EQ(mismatched, 0) << "tile " << tile;
    total_pixels += static_cast<long>(gl.size());
  }
  std::printf("near an edge: %ld (%ld differ); equal depths: %ld (%ld differ)\n", edge,
              edge_mismatch, depth, depth_mismatch);
  EXPECT_GT(edge, 0);                       // edges exist and are flagged
  EXPECT_LT(edge + depth, total_pixels / 5);  // but most pixels are decided
  // Even where ties are possible the two mostly agree, so a broken fill rule shows up.
  EXPECT_LE(edge_mismatch * 10, edge);
  EXPECT_LE(depth_mismatch * 10, std::max(depth, 10L));
}

}  // namespace
}  // namespace wallsync::render
