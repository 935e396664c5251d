// Left and right images differ only by the parallax the geometry gives.
//
// A wall 2 m × 1.125 m at z = 0 (320 × 180 px, 160 px/m), the viewer 2 m in
// front. Two flat markers parallel to the wall: one in the wall plane (zero
// parallax: both eyes see it at the same pixels) and one 1 m in front of the
// wall (crossed parallax). A plane parallel to the screen maps affinely onto
// it, so a marker's pixel centroid is the projection of its centre; the
// expected screen position is computed here by intersecting the eye→centre
// ray with the wall plane, independently of the renderer's matrices.
#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

#include "render/primitives.h"
#include "render/wall_renderer.h"
#include "tests/render/test_configs.h"

namespace wallsync::render {
namespace {

constexpr double kPxPerM = 160.0;

struct Centroid {
  double x = 0, y = 0;
  long pixels = 0;
};

Centroid centroid_of(const std::vector<std::uint32_t>& ids, int w, std::uint32_t first, std::uint32_t last) {
  Centroid c;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] < first || ids[i] > last) continue;
    c.x += double(i % std::size_t(w)) + 0.5;
    c.y += double(i / std::size_t(w)) + 0.5;
    ++c.pixels;
  }
  if (c.pixels > 0) {
    c.x /= double(c.pixels);
    c.y /= double(c.pixels);
  }
  return c;
}

// Pixel x of the wall-plane (z = 0) point seen from `eye` through `p`.
double screen_x_px(glm::dvec3 eye, glm::dvec3 p) {
  const double s = eye.z / (eye.z - p.z);
  const double x = eye.x + (p.x - eye.x) * s;
  return (x + 1.0) * kPxPerM;  // the wall's left edge is x = -1
}

// The centroid GL's rasterisation gives for a marker whose screen image spans
// [screen_x(left edge), screen_x(right edge)): the mean of the pixel centres
// inside it (pixel-centre sampling quantises the centroid by up to 0.5 px).
double expected_centroid_x_px(glm::dvec3 eye, glm::dvec3 centre, double half_width_m) {
  const double lo = screen_x_px(eye, centre - glm::dvec3(half_width_m, 0, 0));
  const double hi = screen_x_px(eye, centre + glm::dvec3(half_width_m, 0, 0));
  double sum = 0;
  int n = 0;
  for (int i = 0; i < 320; ++i) {
    const double c = i + 0.5;
    if (c >= lo && c < hi) {
      sum += c;
      ++n;
    }
  }
  return n > 0 ? sum / n : -1.0;
}

TEST(GlStereo, LeftAndRightDifferOnlyByTheGeometricParallax) {
  config::Config c = testing::one_tile_config({-1, 0.9375, 0}, {1, 0.9375, 0}, {-1, 2.0625, 0}, {0, 1.5, 2},
                                              320, 180);
  c.display.stereo = config::StereoMode::kQuad;
  c.display.eye_separation_m = 0.065;
  Scene s;
  s.name = "markers";
  s.meshes.push_back(make_quad("marker", 0.2f, 0.2f));
  const glm::dvec3 on_wall{0.3, 1.5, 0.0}, in_front{-0.2, 1.4, 1.0};
  s.add_instance(0, glm::translate(glm::mat4(1.0f), glm::vec3(on_wall)), Material{});
  s.add_instance(0, glm::translate(glm::mat4(1.0f), glm::vec3(in_front)) *
                        glm::scale(glm::mat4(1.0f), glm::vec3(0.5f)),
                 Material{});
  s.lights.push_back(Light{});
  assign_primitive_ids(s);
  Result<std::unique_ptr<WallRenderer>> made =
      WallRenderer::create(c, std::move(s), {}, {config::ContextKind::kHeadless, true, false});
  ASSERT_TRUE(made.ok()) << made.error().to_string();
  WallRenderer& r = **made;
  ASSERT_EQ(r.eye_count(), 2);
  ASSERT_TRUE(r.render(0.0).ok());
  r.swap();
  const std::vector<std::uint32_t> left = r.read_front_ids(0, 0), right = r.read_front_ids(0, 1);
  const std::uint32_t a = r.scene().instances[0].first_primitive_id;
  const std::uint32_t b = r.scene().instances[1].first_primitive_id;

  const Centroid wall_l = centroid_of(left, 320, a, a + 1), wall_r = centroid_of(right, 320, a, a + 1);
  ASSERT_GT(wall_l.pixels, 500);
  // Zero parallax: the same pixels in both eyes.
  EXPECT_EQ(wall_l.pixels, wall_r.pixels);
  EXPECT_NEAR(wall_l.x, wall_r.x, 0.01);
  EXPECT_NEAR(wall_l.y, wall_r.y, 0.01);
  EXPECT_NEAR(wall_l.x, expected_centroid_x_px({0, 1.5, 2}, on_wall, 0.1), 0.01);

  const Centroid front_l = centroid_of(left, 320, b, b + 1), front_r = centroid_of(right, 320, b, b + 1);
  ASSERT_GT(front_l.pixels, 200);
  const glm::dvec3 eye_l{-0.0325, 1.5, 2.0}, eye_r{0.0325, 1.5, 2.0};
  EXPECT_NEAR(front_l.x, expected_centroid_x_px(eye_l, in_front, 0.05), 0.01);
  EXPECT_NEAR(front_r.x, expected_centroid_x_px(eye_r, in_front, 0.05), 0.01);
  // Crossed disparity of -e·(D − d)/d = -6.5 cm on the wall, -10.4 px, up to the
  // 0.5 px quantisation of each centroid; no vertical parallax.
  EXPECT_NEAR(screen_x_px(eye_r, in_front) - screen_x_px(eye_l, in_front), -0.065 * kPxPerM, 1e-9);
  EXPECT_NEAR(front_r.x - front_l.x, -0.065 * kPxPerM, 1.0);
  EXPECT_NEAR(front_r.y, front_l.y, 0.01);
}

}  // namespace
}  // namespace wallsync::render
