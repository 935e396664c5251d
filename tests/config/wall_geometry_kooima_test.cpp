// Kooima's off-axis frusta against hand computations: a CAVE, a tilted tile,
// parallelogram screens, extreme sizes, stereo eyes and the infinite far plane.
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <glm/ext/matrix_clip_space.hpp>

#include "config/wall_geometry.h"
#include "tests/config/geometry_test_util.h"

namespace wallsync::config {
namespace {

using testing::GridSpec;
using testing::make_grid_config;
using testing::project;

// Hand values below are short decimal expressions; matrices built from them
// agree with the library to ~1e-15 relative. 1e-12 is loose enough for any
// summation order and tight enough to catch a wrong sign, axis or corner.
constexpr double kTol = 1e-12;

void expect_mat_near(const glm::dmat4& a, const glm::dmat4& b, double tol) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) EXPECT_NEAR(a[c][r], b[c][r], tol) << "[" << c << "][" << r << "]";
}

void expect_extents(const FrustumExtents& e, double l, double r, double b, double t) {
  EXPECT_NEAR(e.left, l, kTol);
  EXPECT_NEAR(e.right, r, kTol);
  EXPECT_NEAR(e.bottom, b, kTol);
  EXPECT_NEAR(e.top, t, kTol);
}

// View matrix from hand-written rows (the screen basis) and the eye.
glm::dmat4 view_from_rows(const glm::dvec3& vr, const glm::dvec3& vu, const glm::dvec3& vn,
                          const glm::dvec3& eye) {
  glm::dmat4 m(1.0);
  for (int c = 0; c < 3; ++c) {
    m[c][0] = vr[c];
    m[c][1] = vu[c];
    m[c][2] = vn[c];
  }
  m[3] = glm::dvec4(-glm::dot(vr, eye), -glm::dot(vu, eye), -glm::dot(vn, eye), 1.0);
  return m;
}

bool all_finite(const glm::dmat4& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r])) return false;
  return true;
}

// A 3 m cube room (floor at y = 0, centred on x = z = 0): left, front and
// right walls as explicit tiles, each 1920x1920 px, side by side on the canvas.
Config cave_config(const glm::dvec3& eye) {
  Config c;
  c.wall.is_grid = false;
  c.display.width_px = 1920;
  c.display.height_px = 1920;
  c.viewer.eye_m = eye;
  c.viewer.near_m = 0.1;
  c.viewer.far_m = 100.0;
  TileConfig left{"left", {-1.5, 0, 1.5}, {-1.5, 0, -1.5}, {-1.5, 3, 1.5}, 0, 0, -1, -1, {}};
  TileConfig front{"front", {-1.5, 0, -1.5}, {1.5, 0, -1.5}, {-1.5, 3, -1.5}, 1920, 0, -1, -1, {}};
  TileConfig right{"right", {1.5, 0, -1.5}, {1.5, 0, 1.5}, {1.5, 3, -1.5}, 3840, 0, -1, -1, {}};
  c.wall.tiles = {left, front, right};
  layout_canvas(c.wall, c.display);
  return c;
}

TEST(KooimaTest, CaveWallsGiveTheHandComputedFrusta) {
  const glm::dvec3 eye{0.3, 1.7, 0.4};
  const Config c = cave_config(eye);
  ASSERT_TRUE(validate_views(c).ok());
  EXPECT_EQ(c.wall.canvas_width_px, 5760);
  EXPECT_EQ(c.wall.canvas_height_px, 1920);
  const double n = 0.1;
  const double f = 100.0;
  // Left wall x = -1.5 faces +x: d = 1.8; along vr = -z the corners are at
  // -(1.5 - 0.4) and +(1.5 + 0.4); heights -1.7 and +1.3.
  const TileView lv = tile_view(c, TileId{0});
  expect_extents(lv.extents, -1.1 * n / 1.8, 1.9 * n / 1.8, -1.7 * n / 1.8, 1.3 * n / 1.8);
  expect_mat_near(lv.view, view_from_rows({0, 0, -1}, {0, 1, 0}, {1, 0, 0}, eye), kTol);
  // Front wall z = -1.5 faces +z: d = 1.9, the view is a pure translation.
  const TileView fv = tile_view(c, TileId{1});
  expect_extents(fv.extents, -1.8 * n / 1.9, 1.2 * n / 1.9, -1.7 * n / 1.9, 1.3 * n / 1.9);
  expect_mat_near(fv.view, view_from_rows({1, 0, 0}, {0, 1, 0}, {0, 0, 1}, eye), kTol);
  // Right wall x = 1.5 faces -x: d = 1.2; along vr = +z: -1.9 and +1.1.
  const TileView rv = tile_view(c, TileId{2});
  expect_extents(rv.extents, -1.9 * n / 1.2, 1.1 * n / 1.2, -1.7 * n / 1.2, 1.3 * n / 1.2);
  expect_mat_near(rv.view, view_from_rows({0, 0, 1}, {0, 1, 0}, {-1, 0, 0}, eye), kTol);
  // The front wall's glFrustum entries by hand: the screen is 3 m wide and
  // high at d = 1.9, so 2n / (r - l) = 2 * 1.9 / 3; the eye sits 0.3 m right of
  // and 0.2 m above the centre, so (r + l) / (r - l) = -0.6 / 3, (t + b) / (t - b) = -0.4 / 3.
  EXPECT_NEAR(fv.projection[0][0], 3.8 / 3.0, kTol);
  EXPECT_NEAR(fv.projection[1][1], 3.8 / 3.0, kTol);
  EXPECT_NEAR(fv.projection[2][0], -0.2, kTol);
  EXPECT_NEAR(fv.projection[2][1], -0.4 / 3.0, kTol);
  EXPECT_NEAR(fv.projection[2][2], -100.1 / 99.9, kTol);
  EXPECT_NEAR(fv.projection[3][2], -20.0 / 99.9, kTol);
  EXPECT_EQ(fv.projection[2][3], -1.0);
  EXPECT_EQ(fv.projection[3][3], 0.0);
  // Projections equal GLM's own glFrustum (OpenGL clip space, right-handed).
  for (const TileView* v : {&lv, &fv, &rv}) {
    const FrustumExtents& e = v->extents;
    EXPECT_NEAR(e.shear, 0.0, kTol);
    expect_mat_near(v->projection, glm::frustumRH_NO(e.left, e.right, e.bottom, e.top, n, f), kTol);
  }
}

TEST(KooimaTest, CaveWallsMeetAlongTheirSharedEdges) {
  const Config c = cave_config({-0.6, 1.2, 0.9});
  const TileView lv = tile_view(c, TileId{0});
  const TileView fv = tile_view(c, TileId{1});
  const TileView rv = tile_view(c, TileId{2});
  // The left-front edge x = z = -1.5: right edge of the left wall, left edge of the front wall.
  for (double y : {0.0, 0.8, 3.0}) {
    const glm::dvec3 p{-1.5, y, -1.5};
    const double v_ndc = 2.0 * y / 3.0 - 1.0;
    const glm::dvec3 a = project(lv, p);
    const glm::dvec3 b = project(fv, p);
    EXPECT_NEAR(a.x, 1.0, kTol);
    EXPECT_NEAR(b.x, -1.0, kTol);
    EXPECT_NEAR(a.y, v_ndc, kTol);
    EXPECT_NEAR(b.y, v_ndc, kTol);
    const glm::dvec3 q = project(fv, {1.5, y, -1.5});
    const glm::dvec3 r = project(rv, {1.5, y, -1.5});
    EXPECT_NEAR(q.x, 1.0, kTol);
    EXPECT_NEAR(r.x, -1.0, kTol);
  }
}

TEST(KooimaTest, PitchedTileGivesTheHandComputedFrustum) {
  GridSpec s;
  s.width_px = 1920;
  s.height_px = 960;
  s.tile_width_m = 2.0;
  s.tile_height_m = 1.0;
  s.center_m = {0.0, 1.0, 0.0};
  s.pitch_deg = 30.0;
  s.eye_m = {0.0, 1.0, 2.0};
  const Config c = make_grid_config(s);
  const TileView v = tile_view(c, TileId{0});
  // Normal (0, -sin 30, cos 30): the eye 2 m along +z is d = 2 cos 30 away and
  // sees the tile centre 2 sin 30 = 1 m below it along the tile's up axis.
  const double n = c.viewer.near_m;
  const double d = 2.0 * std::cos(glm::radians(30.0));
  expect_extents(v.extents, -1.0 * n / d, 1.0 * n / d, -1.5 * n / d, -0.5 * n / d);
  const double sn = std::sin(glm::radians(30.0));
  const double cs = std::cos(glm::radians(30.0));
  expect_mat_near(v.view, view_from_rows({1, 0, 0}, {0, cs, sn}, {0, -sn, cs}, s.eye_m), kTol);
  expect_mat_near(v.projection,
                  glm::frustumRH_NO(v.extents.left, v.extents.right, v.extents.bottom,
                                    v.extents.top, n, c.viewer.far_m),
                  kTol);
  // The full wall of a 1x1 grid is the tile itself.
  expect_mat_near(full_wall_view(c).projection, v.projection, kTol);
}

TEST(KooimaTest, ParallelogramScreenMapsAllFourCornersToTheNdcCorners) {
  const glm::dvec3 pa{0, 0, 0}, pb{2, 0, 0}, pc{0.5, 1, 0};
  const TileView v = kooima_view(pa, pb, pc, {0.7, 0.4, 1.5}, 0.1, 50.0);
  EXPECT_NEAR(v.extents.shear, 0.5, kTol);
  const glm::dvec3 pd = pb + pc - pa;
  const glm::dvec3 ndc[] = {project(v, pa), project(v, pb), project(v, pc), project(v, pd)};
  const double want[4][2] = {{-1, -1}, {1, -1}, {-1, 1}, {1, 1}};
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(ndc[i].x, want[i][0], kTol) << "corner " << i;
    EXPECT_NEAR(ndc[i].y, want[i][1], kTol) << "corner " << i;
  }
  // An interior point at parallelogram coordinates (s, t) lands at (2s - 1, 2t - 1).
  const glm::dvec3 p = pa + 0.25 * (pb - pa) + 0.6 * (pc - pa);
  EXPECT_NEAR(project(v, p).x, -0.5, kTol);
  EXPECT_NEAR(project(v, p).y, 0.2, kTol);
  // The view stays a rigid motion: its rotation block is orthonormal.
  const glm::dmat3 rot(v.view);
  expect_mat_near(glm::dmat4(rot * glm::transpose(rot)), glm::dmat4(1.0), kTol);
}

// Near-degenerate sizes. Tolerance in NDC: 1e-6. The worst case below is an
// eye 1e-4 m from a 1e3 m yawed tile, where the eye-plane distance is a
// difference of ~1e3 m coordinates (relative error ~1e-16 * 1e3 / 1e-4 = 1e-9).
constexpr double kTolNdc = 1e-6;

void expect_corners_exact(const TileView& v, const TileConfig& t) {
  EXPECT_TRUE(all_finite(v.view));
  EXPECT_TRUE(all_finite(v.projection));
  EXPECT_TRUE(all_finite(v.projection_infinite));
  const glm::dvec3 pd = t.pb + t.pc - t.pa;
  const glm::dvec3 a = project(v, t.pa), b = project(v, t.pb), c = project(v, t.pc),
                   d = project(v, pd);
  EXPECT_NEAR(a.x, -1.0, kTolNdc);
  EXPECT_NEAR(a.y, -1.0, kTolNdc);
  EXPECT_NEAR(b.x, 1.0, kTolNdc);
  EXPECT_NEAR(c.y, 1.0, kTolNdc);
  EXPECT_NEAR(d.x, 1.0, kTolNdc);
  EXPECT_NEAR(d.y, 1.0, kTolNdc);
  // The screen lies between near and far, so its depth is inside the clip range.
  EXPECT_GT(a.z, -1.0);
  EXPECT_LT(a.z, 1.0);
}

TEST(KooimaExtremeTest, OnePixelWideTilesStitchExactly) {
  GridSpec s;
  s.rows = 1;
  s.columns = 3;
  s.width_px = 1;
  s.height_px = 4096;
  s.tile_width_m = 0.001;
  s.tile_height_m = 4.096;
  s.bezel_x_m = 0.0003;  // 0.3 px
  s.center_m = {0.0, 2.0, 0.0};
  s.eye_m = {0.01, 1.5, 1.0};
  const Config c = make_grid_config(s);
  EXPECT_EQ(c.wall.tiles[1].canvas_x_px, 1);  // 1 + round(0.3)
  EXPECT_EQ(c.wall.tiles[2].canvas_x_px, 3);  // 2 + round(0.6)
  EXPECT_EQ(c.wall.canvas_width_px, 4);
  for (std::uint32_t i = 0; i < 3; ++i) {
    const TileView v = tile_view(c, TileId{i});
    EXPECT_TRUE(all_finite(v.projection));
    const glm::dvec3 p = c.wall.tiles[i].pa + glm::dvec3(0.0005, 1.0, 0.0);
    const glm::dvec2 via_tile = testing::tile_pixel(c, TileId{i}, p);
    const glm::dvec2 via_full = testing::canvas_pixel(c, p);
    // Canvas coordinates here are < 4096 px; 1e-6 px as in the stitch tests.
    EXPECT_NEAR(via_tile.x, via_full.x, 1e-6);
    EXPECT_NEAR(via_tile.y, via_full.y, 1e-6);
  }
}

TEST(KooimaExtremeTest, MillimetreTileStaysFiniteAndExact) {
  GridSpec s;
  s.tile_width_m = 1e-3;
  s.tile_height_m = 1e-3;
  s.width_px = 1024;
  s.height_px = 1024;
  s.center_m = {0.0, 0.0, 0.0};
  s.yaw_deg = 17.0;
  s.eye_m = {0.0002, -0.0001, 0.004};
  Config c = make_grid_config(s);
  c.viewer.near_m = 1e-4;
  ASSERT_TRUE(validate_views(c).ok());
  expect_corners_exact(tile_view(c, TileId{0}), c.wall.tiles[0]);
}

TEST(KooimaExtremeTest, KilometreTileStaysFiniteAndExact) {
  GridSpec s;
  s.tile_width_m = 1e3;
  s.tile_height_m = 5e2;
  s.center_m = {100.0, 250.0, -300.0};
  s.yaw_deg = -33.0;
  s.pitch_deg = 8.0;
  s.eye_m = {0.0, 1.7, 500.0};
  Config c = make_grid_config(s);
  c.viewer.far_m = 1e5;
  ASSERT_TRUE(validate_views(c).ok());
  expect_corners_exact(tile_view(c, TileId{0}), c.wall.tiles[0]);
}

TEST(KooimaExtremeTest, EyeATenthOfAMillimetreFromTheWallStaysExact) {
  for (double size_m : {1.0, 1e3}) {
    GridSpec s;
    s.tile_width_m = size_m;
    s.tile_height_m = size_m;
    s.center_m = {0.0, 0.0, 0.0};
    s.yaw_deg = 33.0;
    Config c = make_grid_config(s);
    const testing::WallAxes ax = testing::wall_axes(s.yaw_deg, 0.0);
    c.viewer.eye_m = 0.1 * size_m * ax.right + 1e-4 * ax.normal;
    c.viewer.near_m = 1e-5;
    c.viewer.far_m = 1e4;
    ASSERT_TRUE(validate_views(c).ok()) << size_m;
    const TileView v = tile_view(c, TileId{0});
    EXPECT_NEAR(v.extents.left / v.extents.near, -0.6 * size_m / 1e-4, 1e-6 * size_m / 1e-4);
    EXPECT_NEAR(v.extents.right / v.extents.near, 0.4 * size_m / 1e-4, 1e-6 * size_m / 1e-4);
    expect_corners_exact(v, c.wall.tiles[0]);
  }
}

TEST(KooimaStereoTest, EyeViewsDifferByExactlyTheEyeOffset) {
  GridSpec s;
  s.rows = 2;
  s.columns = 2;
  s.yaw_deg = 20.0;
  s.eye_m = {0.2, 1.4, 2.2};
  Config c = make_grid_config(s);
  c.display.stereo = StereoMode::kQuad;
  c.display.eye_separation_m = 0.07;
  c.viewer.right = glm::normalize(glm::dvec3(1.0, 0.0, -0.3));
  const glm::dvec3 half = 0.035 * c.viewer.right;
  for (std::uint32_t i = 0; i < 4; ++i) {
    const TileView l = tile_view(c, TileId{i}, Eye::kLeft);
    const TileView r = tile_view(c, TileId{i}, Eye::kRight);
    const TileView m = tile_view(c, TileId{i}, Eye::kCenter);
    EXPECT_LT(glm::length((r.eye_m - l.eye_m) - 2.0 * half), kTol);
    EXPECT_LT(glm::length((m.eye_m - l.eye_m) - half), kTol);
    // Same screen basis; the left view of p is the centre view of p + half.
    for (int c0 = 0; c0 < 3; ++c0)
      for (int r0 = 0; r0 < 3; ++r0) EXPECT_NEAR(l.view[c0][r0], m.view[c0][r0], kTol);
    for (const glm::dvec3& p : {glm::dvec3(0, 1, 0), glm::dvec3(3, -2, 7)}) {
      const glm::dvec4 a = l.view * glm::dvec4(p, 1.0);
      const glm::dvec4 b = m.view * glm::dvec4(p + half, 1.0);
      EXPECT_LT(glm::length(a - b), kTol);
    }
    // On the screen plane (extents scaled back by depth / near) the left eye
    // sees the screen's left edge shifted by the eye offset along the screen's
    // right axis.
    const glm::dvec3 vr = glm::normalize(c.wall.tiles[i].pb - c.wall.tiles[i].pa);
    const glm::dvec4 pa4(c.wall.tiles[i].pa, 1.0);
    const double depth_l = -(l.view * pa4).z;
    const double depth_m = -(m.view * pa4).z;
    EXPECT_NEAR(
        l.extents.left * depth_l / l.extents.near - m.extents.left * depth_m / m.extents.near,
        glm::dot(half, vr), kTol);
  }
}

TEST(KooimaInfiniteTest, DirectionsInsideTheFrustumDoNotClip) {
  const TileView v = kooima_view({-1.2, 0.3, -1.0}, {0.9, 0.3, -1.4}, {-1.2, 1.6, -1.0},
                                 {0.1, 1.0, 0.8}, 0.05, 20.0);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const glm::dvec3 pa{-1.2, 0.3, -1.0}, pb{0.9, 0.3, -1.4}, pc{-1.2, 1.6, -1.0};
  for (int k = 0; k < 500; ++k) {
    const glm::dvec3 on_screen = pa + unit(rng) * (pb - pa) + unit(rng) * (pc - pa);
    const glm::dvec3 dir = on_screen - v.eye_m;
    const glm::dvec4 clip = v.projection_infinite * v.view * glm::dvec4(dir, 0.0);
    ASSERT_GT(clip.w, 0.0);
    EXPECT_LT(clip.z / clip.w, 1.0);
    // z/w = 1 - epsilon for every direction, up to rounding.
    EXPECT_NEAR(clip.z / clip.w, 1.0 - kInfiniteEpsilon, 1e-12);
    EXPECT_LE(std::abs(clip.x / clip.w), 1.0 + 1e-12);
    EXPECT_LE(std::abs(clip.y / clip.w), 1.0 + 1e-12);
    // Same x/y as the finite frustum for the point the direction leads to.
    const glm::dvec3 fin = project(v, on_screen);
    EXPECT_NEAR(clip.x / clip.w, fin.x, 1e-12);
    EXPECT_NEAR(clip.y / clip.w, fin.y, 1e-12);
  }
}

TEST(KooimaInfiniteTest, NearPlaneStillMapsToMinusOne) {
  const TileView v = kooima_view({-1, -1, -2}, {1, -1, -2}, {-1, 1, -2}, {0, 0, 0}, 0.5, 10.0);
  // The eye looks down -z; the near plane is at z = -0.5.
  const glm::dvec3 p{0.1, 0.05, -0.5};
  EXPECT_NEAR(project(v, p, true).z, -1.0, kTol);
  EXPECT_NEAR(project(v, p, false).z, -1.0, kTol);
  // Beyond the finite far plane the finite projection clips, the infinite one does not.
  const glm::dvec3 q{0.0, 0.0, -50.0};
  EXPECT_GT(project(v, q, false).z, 1.0);
  EXPECT_LT(project(v, q, true).z, 1.0);
}

}  // namespace
}  // namespace wallsync::config
