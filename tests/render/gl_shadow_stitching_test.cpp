// The stitching proof with the stencil pipeline on (shadow volumes, the
// ground's shadow map, multi-light shading, mirrors): the stitched tiles equal
// the full-wall reference, so shadows cross tile seams without cracks.
//
// Same rules as stitching_proof_test.cpp: pixels within 1 px of a primitive
// edge are not compared. A shadow boundary is not a primitive edge: its
// pixels are compared, and where the boundary passes within rounding of a
// pixel centre the two projections could put it on either side; none is
// expected (volumes are rasterised with the same rules as the receivers), so
// the bar stays the base proof's: at most 0.1 % beyond the 2-level tolerance.
#include <cstdio>

#include <gtest/gtest.h>

#include "config/wall_geometry.h"
#include "render/builtin_scene.h"
#include "render/wall_renderer.h"
#include "tests/render/test_configs.h"

namespace wallsync::render {
namespace {

constexpr int kTolerance = 2;
constexpr double kMaxMismatchFraction = 0.001;

void prove_stitching_with_shadows(const config::Config& c, double t) {
  Result<Scene> scene = make_builtin_scene("courtyard");
  ASSERT_TRUE(scene.ok());
  WallRendererOptions o;
  o.with_ids = true;
  o.stencil_passes = true;
  Result<std::unique_ptr<WallRenderer>> made =
      WallRenderer::create(c, std::move(scene).value(), {}, o);
  ASSERT_TRUE(made.ok()) << made.error().to_string();
  WallRenderer& r = **made;
  ASSERT_NE(r.stencil_pipeline(), nullptr);
  Result<FrameTiming> timing = r.render(t);
  ASSERT_TRUE(timing.ok()) << timing.error().to_string();
  int volume_passes = 0;
  for (const ViewRecord& v : timing->views)
    for (const std::string& p : v.passes) volume_passes += p.rfind("shadow_volume", 0) == 0;
  EXPECT_GT(volume_passes, 0);
  // The frame's light records name a tile, a light and the volume method.
  ASSERT_FALSE(timing->lights.empty());
  for (const LightPassRecord& l : timing->lights) EXPECT_FALSE(l.view.empty());
  r.swap();
  for (int eye = 0; eye < r.eye_count(); ++eye) {
    Result<testing::StitchProof> proof = testing::compare_stitched_tiles(r, c, t, eye, kTolerance);
    ASSERT_TRUE(proof.ok()) << proof.error().to_string();
    const testing::Comparison& cmp = proof->comparison;
    std::printf("eye %d: %ld compared, %ld near an edge, %ld mismatched, max difference %d\n", eye,
                cmp.compared, cmp.near_edge, cmp.mismatched, cmp.max_difference);
    EXPECT_GT(cmp.compared, (cmp.compared + cmp.near_edge) / 2);
    EXPECT_LE(cmp.max_difference, kTolerance) << "eye " << eye << ": " << cmp.mismatched << " mismatched";
    EXPECT_LE(double(cmp.mismatched), kMaxMismatchFraction * double(cmp.compared)) << "eye " << eye;
  }
}

TEST(GlShadowStitching, TwoByTwoTilesEqualTheReferenceWithEveryStencilPass) {
  prove_stitching_with_shadows(testing::load_example("local-2x2.toml", 160, 90), 1.25);
}

TEST(GlShadowStitching, ThreeByTwoWithBezelsEqualsTheReferenceWithShadows) {
  prove_stitching_with_shadows(testing::load_example("local-3x2-bezels-stereo.toml", 160, 90), 3.5);
}

TEST(GlShadowStitching, CaveTilesEqualTheCanvasReferenceWithShadows) {
  prove_stitching_with_shadows(testing::load_example("cave-3wall.toml", 128, 128), 0.75);
}

}  // namespace
}  // namespace wallsync::render
