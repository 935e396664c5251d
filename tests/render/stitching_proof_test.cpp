// The stitched tiles of a frame equal the full-wall reference image.
//
// Tiles and reference are drawn the same way (the same passes, into FBOs);
// only the frusta differ. Away from primitive edges the two can differ only
// by float rounding of the two projections: interpolated normals and
// positions move by ~1e-6 relative, which can flip the 8-bit rounding of a
// shaded channel by one step, rarely two where a specular highlight is steep.
// So compared pixels may differ by at most kTolerance = 2 levels, and the few
// that exceed it (none expected) must stay below 0.1 % of the compared pixels.
// Within 1 px of an edge (primitive ids differ in the 3×3 neighbourhood of
// either image) coverage itself may flip, so those pixels are counted but not
// compared. Bezel gaps are not part of any tile and are not compared.
//
// CAVE walls have no single full-wall frustum: their reference draws each
// tile's frustum into that tile's rectangle of one canvas framebuffer. That
// still checks what stitching must get right independently of the tile path:
// a tile image lands at its canvas origin, the right way up (GL is bottom-up,
// canvases top-down), with nothing shifted into or out of the gaps, for both eyes.
#include <cstdio>
#include <set>

#include <gtest/gtest.h>

#include "config/wall_geometry.h"
#include "render/builtin_scene.h"
#include "render/wall_renderer.h"
#include "tests/render/test_configs.h"

namespace wallsync::render {
namespace {

constexpr int kTolerance = 2;
constexpr double kMaxMismatchFraction = 0.001;

void prove_stitching(const config::Config& c, double scene_time_s) {
  Result<Scene> scene = make_builtin_scene("courtyard");
  ASSERT_TRUE(scene.ok());
  Result<std::unique_ptr<WallRenderer>> made =
      WallRenderer::create(c, std::move(scene).value(), {}, {config::ContextKind::kHeadless, true, false});
  ASSERT_TRUE(made.ok()) << made.error().to_string();
  WallRenderer& r = **made;
  ASSERT_TRUE(r.render(scene_time_s).ok());
  r.swap();
  for (int eye = 0; eye < r.eye_count(); ++eye) {
    Result<testing::StitchProof> proof =
        testing::compare_stitched_tiles(r, c, scene_time_s, eye, kTolerance);
    ASSERT_TRUE(proof.ok()) << proof.error().to_string();
    const testing::Comparison& cmp = proof->comparison;
    const std::vector<std::uint32_t>& ref_ids = proof->reference_ids;
    const long tile_pixels = cmp.compared + cmp.near_edge;
    SCOPED_TRACE("eye " + std::to_string(eye));
    std::printf("eye %d: %ld compared, %ld near an edge, %ld mismatched, max difference %d\n", eye,
                cmp.compared, cmp.near_edge, cmp.mismatched, cmp.max_difference);
    // Not vacuous: at least half the pixels are compared (finely tessellated
    // spheres and tori put many triangle edges on a 160x90 tile) and the view
    // is full of primitives.
    EXPECT_GT(cmp.compared, tile_pixels / 2);
    EXPECT_GT(std::set<std::uint32_t>(ref_ids.begin(), ref_ids.end()).size(), 50u);
    EXPECT_LE(cmp.max_difference, kTolerance) << cmp.mismatched << " mismatched";
    EXPECT_LE(double(cmp.mismatched), kMaxMismatchFraction * double(cmp.compared));
    ::testing::Test::RecordProperty("compared_eye" + std::to_string(eye), std::to_string(cmp.compared));
    ::testing::Test::RecordProperty("near_edge_eye" + std::to_string(eye), std::to_string(cmp.near_edge));
    ::testing::Test::RecordProperty("max_difference_eye" + std::to_string(eye), std::to_string(cmp.max_difference));
  }
}

TEST(GlStitchingProof, TwoByTwoTilesEqualTheFullWallReference) {
  prove_stitching(testing::load_example("local-2x2.toml", 160, 90), 1.25);
}

TEST(GlStitchingProof, ThreeByTwoWithBezelsEqualsTheReferenceInBothEyes) {
  const config::Config c = testing::load_example("local-3x2-bezels-stereo.toml", 160, 90);
  ASSERT_EQ(c.wall.tiles.size(), 6u);
  ASSERT_GT(c.wall.canvas_width_px, 3 * 160);  // the bezel gaps are on the canvas
  prove_stitching(c, 3.5);
}

TEST(GlStitchingProof, CaveTilesEqualTheCanvasReferenceInBothEyes) {
  const config::Config c = testing::load_example("cave-3wall.toml", 128, 128);
  ASSERT_FALSE(c.wall.is_grid);
  prove_stitching(c, 0.75);
}

}  // namespace
}  // namespace wallsync::render
