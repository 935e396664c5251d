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
  long total_flagged = 0, total_flag_mismatch = 0, total_pixels = 0;
  for (std::size_t tile = 0; tile < rig.renderer->tile_count(); ++tile) {
    const ViewSetup setup = tile_view_setup(c, rig.renderer->tile_id(tile), config::Eye::kCenter);
    const std::vector<std::uint32_t> gl = rig.renderer->read_front_ids(tile);
    WarnockOptions o;
    o.raster.cull_back_faces = true;
    const WarnockResult w = warnock_id_image(
        scene.meshes, placed, glm::dmat4(setup.projection * setup.view), 200, 120, o);
    ASSERT_EQ(gl.size(), w.image.ids.size());
    long mismatched = 0, flagged = 0, flagged_mismatch = 0;
    for (std::size_t i = 0; i < gl.size(); ++i) {
      const bool differ = gl[i] != w.image.ids[i];
      if (w.image.ambiguous[i]) {
        ++flagged;
        flagged_mismatch += differ;
      } else {
        mismatched += differ;
      }
    }
    std::printf("tile %zu: %zu pixels, %ld flagged (%ld of them differ), %ld differ elsewhere\n",
                tile, gl.size(), flagged, flagged_mismatch, mismatched);
    EXPECT_EQ(mismatched, 0) << "tile " << tile;
    total_flagged += flagged;
    total_flag_mismatch += flagged_mismatch;
    total_pixels += static_cast<long>(gl.size());
  }
  EXPECT_GT(total_flagged, 0);                 // edges exist and are flagged
  EXPECT_LT(total_flagged, total_pixels / 5);  // but most pixels are decided
  // Flagged pixels are where the two rasterisers may break ties differently;
  // even there they mostly agree, so a broken fill rule still shows up.
  EXPECT_LE(total_flag_mismatch * 10, total_flagged);
}

}  // namespace
}  // namespace wallsync::render
