#include "node/null_tile_renderer.h"

#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "config/config_loader.h"

namespace wallsync::node {
namespace {

config::Config two_nodes(double render_ms, double jitter_ms) {
  const std::string text = R"(
[cluster]
name = "t"
[display]
refresh_hz = 60.0
resolution = [64, 36]
[wall]
rows = 1
columns = 2
[sync]
genlock = false
[[node]]
name = "a"
tiles = ["r0c0"]
render_ms = )" + std::to_string(render_ms) +
                           R"(
render_jitter_ms = )" + std::to_string(jitter_ms) +
                           R"(
[[node]]
name = "b"
tiles = ["r0c1"]
render_ms = )" + std::to_string(render_ms) +
                           R"(
render_jitter_ms = )" + std::to_string(jitter_ms) +
                           "\n";
  Result<config::Config> c = config::parse_config(text, "test.toml");
  if (!c) {
    ADD_FAILURE() << c.error().to_string();
    std::abort();
  }
  return std::move(c).value();
}

TEST(NullTileRenderer, CostIsTheSameForTheSameNodeAndFrame) {
  const config::Config c = two_nodes(5.0, 2.0);
  for (std::int64_t f = 0; f < 50; ++f) {
    EXPECT_EQ(NullTileRenderer::cost_ms(c.nodes[0], f), NullTileRenderer::cost_ms(c.nodes[0], f));
  }
}

TEST(NullTileRenderer, CostStaysWithinRenderMsPlusMinusJitter) {
  const config::Config c = two_nodes(5.0, 2.0);
  double sum = 0.0;
  double lo = 1e9, hi = -1e9;
  const int n = 4000;
  for (std::int64_t f = 0; f < n; ++f) {
    const double ms = NullTileRenderer::cost_ms(c.nodes[0], f);
    EXPECT_GE(ms, 3.0);
    EXPECT_LE(ms, 7.0);
    sum += ms;
    lo = std::min(lo, ms);
    hi = std::max(hi, ms);
  }
  // Uniform over [3, 7]: the mean is 5 (σ of the mean ≈ 0.018) and the range is nearly used up.
  EXPECT_NEAR(sum / n, 5.0, 0.1);
  EXPECT_LT(lo, 3.1);
  EXPECT_GT(hi, 6.9);
}

TEST(NullTileRenderer, CostVariesByFrameAndByNode) {
  const config::Config c = two_nodes(5.0, 2.0);
  std::set<double> seen;
  int same_as_other_node = 0;
  for (std::int64_t f = 0; f < 100; ++f) {
    seen.insert(NullTileRenderer::cost_ms(c.nodes[0], f));
    same_as_other_node +=
        NullTileRenderer::cost_ms(c.nodes[0], f) == NullTileRenderer::cost_ms(c.nodes[1], f);
  }
  EXPECT_GT(seen.size(), 95u);
  EXPECT_LT(same_as_other_node, 3);
}

TEST(NullTileRenderer, WithoutJitterEveryFrameCostsExactlyRenderMs) {
  const config::Config c = two_nodes(22.0, 0.0);
  for (std::int64_t f = 0; f < 20; ++f) EXPECT_EQ(NullTileRenderer::cost_ms(c.nodes[0], f), 22.0);
}

TEST(NullTileRenderer, CostNeverGoesNegative) {
  const config::Config c = two_nodes(0.5, 3.0);
  for (std::int64_t f = 0; f < 500; ++f) EXPECT_GE(NullTileRenderer::cost_ms(c.nodes[1], f), 0.0);
}

TEST(NullTileRenderer, RenderSpendsAtLeastTheCostAndNamesTheNodesTiles) {
  const config::Config c = two_nodes(2.0, 0.5);
  NullTileRenderer r(c, config::NodeId{1});
  Result<RenderTiming> t = r.render({7, 0.1, glm::dvec3(0.0)});
  ASSERT_TRUE(t.ok());
  EXPECT_GE(t->ms_render, NullTileRenderer::cost_ms(c.nodes[1], 7) - 1e-6);
  EXPECT_EQ(t->ms_gpu, 0.0);
  ASSERT_EQ(t->passes.size(), 1u);
  EXPECT_EQ(t->passes[0].tile, "r0c1");
}

TEST(NullTileRenderer, SwapMakesTheRenderedFrameTheFront) {
  const config::Config c = two_nodes(0.0, 0.0);
  NullTileRenderer r(c, config::NodeId{0});
  EXPECT_FALSE(r.front_frame().has_value());
  ASSERT_TRUE(r.render({3, 0.0, glm::dvec3(0.0)}).ok());
  EXPECT_EQ(r.back_frame(), 3);
  EXPECT_FALSE(r.front_frame().has_value());
  r.swap();
  EXPECT_EQ(r.front_frame(), 3);
  ASSERT_TRUE(r.render({4, 0.0, glm::dvec3(0.0)}).ok());
  EXPECT_EQ(r.front_frame(), 3);
  r.swap();
  EXPECT_EQ(r.front_frame(), 4);
}

TEST(NullTileRenderer, CancelEndsALongRenderEarly) {
  const config::Config c = two_nodes(10000.0, 0.0);
  std::atomic<bool> cancel{true};
  NullTileRenderer r(c, config::NodeId{0}, &cancel);
  Result<RenderTiming> t = r.render({0, 0.0, glm::dvec3(0.0)});
  ASSERT_TRUE(t.ok());
  EXPECT_LT(t->ms_render, 10000.0);
}

}  // namespace
}  // namespace wallsync::node
