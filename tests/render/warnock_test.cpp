#include "render/warnock.h"

#include <random>

#include <glm/ext/matrix_clip_space.hpp>
#include <glm/ext/matrix_transform.hpp>
#include <gtest/gtest.h>

namespace wallsync::render {
namespace {

constexpr int kW = 200;
constexpr int kH = 120;

struct Scene {
  std::vector<Mesh> meshes;
  std::vector<MeshInstance> instances;
  std::uint32_t next_id = 1;

  // One instance per call; returns its first primitive id.
  std::uint32_t add(const std::vector<glm::vec3>& corners) {
    Mesh m;
    m.positions = corners;
    for (std::uint32_t i = 0; i < corners.size(); ++i) m.indices.push_back(i);
    m.normals.assign(corners.size(), glm::vec3(0.0f));
    meshes.push_back(m);
    MeshInstance inst;
    inst.mesh = static_cast<std::uint32_t>(meshes.size() - 1);
    inst.first_primitive_id = next_id;
    instances.push_back(inst);
    const std::uint32_t first = next_id;
    next_id += static_cast<std::uint32_t>(corners.size() / 3);
    return first;
  }
};

// Camera at z = 5 looking at the origin, 200 x 120 with square pixels.
glm::dmat4 view_projection() {
  return glm::frustum(-0.1, 0.1, -0.06, 0.06, 0.1, 50.0) *
         glm::lookAt(glm::dvec3(0, 0, 5), glm::dvec3(0), glm::dvec3(0, 1, 0));
}

std::size_t count_id(const IdImage& img, std::uint32_t id) {
  std::size_t n = 0;
  for (std::uint32_t v : img.ids) n += v == id;
  return n;
}

struct Compared {
  WarnockResult warnock;
  IdImage reference;
};

// Runs both and asserts they agree pixel for pixel, ids and flags.
Compared compare(const Scene& s, int w = kW, int h = kH, const glm::dmat4& vp = view_projection()) {
  const auto polys = project_scene(s.meshes, s.instances, vp, w, h);
  Compared c{warnock_id_image(polys, w, h), reference_id_image(polys, w, h)};
  EXPECT_EQ(count_mismatches(c.reference, c.warnock.image), 0u);
  std::size_t differ = 0, flags_differ = 0;
  for (std::size_t i = 0; i < c.reference.ids.size(); ++i) {
    differ += c.reference.ids[i] != c.warnock.image.ids[i];
    flags_differ += c.reference.ambiguous[i] != c.warnock.image.ambiguous[i];
  }
  EXPECT_EQ(differ, 0u);
  EXPECT_EQ(flags_differ, 0u);
  EXPECT_EQ(c.warnock.image.ambiguous_count, c.reference.ambiguous_count);
  return c;
}

TEST(WarnockTest, TwoOverlappingTrianglesAtDifferentDepthsMatchTheReference) {
  Scene s;
  const auto back = s.add({{-1.5f, -0.8f, -1.0f}, {1.0f, -0.8f, -1.0f}, {-0.2f, 1.0f, -1.0f}});
  const auto front = s.add({{-0.5f, -0.5f, 0.5f}, {1.5f, -0.3f, 0.5f}, {0.6f, 0.9f, 0.5f}});
  const Compared c = compare(s);
  EXPECT_GT(count_id(c.warnock.image, back), 300u);
  EXPECT_GT(count_id(c.warnock.image, front), 500u);
  EXPECT_EQ(c.warnock.image.at(kW / 2 + 10, kH / 2), front);  // the overlap shows the front one
  EXPECT_LT(c.warnock.image.ambiguous_count, 100u);  // only centres within 0.01 px of an edge
  EXPECT_LT(c.warnock.stats.leaf_pixels, static_cast<std::size_t>(kW * kH) / 4);  // most regions resolved
}

TEST(WarnockTest, SurroundingTriangleInFrontHidesEverythingBehindIt) {
  Scene s;
  const auto behind = s.add({{-0.3f, -0.3f, -2.0f}, {0.3f, -0.3f, -2.0f}, {0.0f, 0.3f, -2.0f}});
  const auto surround = s.add({{-50.0f, -50.0f, 0.0f}, {50.0f, -50.0f, 0.0f}, {0.0f, 50.0f, 0.0f}});
  const auto small = s.add({{-0.2f, -0.2f, 1.0f}, {0.2f, -0.2f, 1.0f}, {0.0f, 0.2f, 1.0f}});
  const Compared c = compare(s);
  EXPECT_EQ(count_id(c.warnock.image, behind), 0u);
  EXPECT_GT(count_id(c.warnock.image, surround), static_cast<std::size_t>(kW * kH) / 2);
  EXPECT_GT(count_id(c.warnock.image, small), 30u);
  EXPECT_EQ(count_id(c.warnock.image, 0), 0u);
  EXPECT_LT(c.warnock.stats.leaf_pixels, 600u);  // only around the small triangle's edges
}

TEST(WarnockTest, InterpenetratingTrianglesSplitAlongTheirIntersection) {
  Scene s;
  // Two triangles crossing at x = 0: a leans back to the right, b to the left.
  const auto a = s.add({{-1.5f, -1.0f, 1.0f}, {1.5f, -1.0f, -1.0f}, {0.0f, 1.0f, 0.0f}});
  const auto b = s.add({{-1.5f, -0.9f, -1.0f}, {1.5f, -0.9f, 1.0f}, {0.0f, 0.8f, 0.0f}});
  const Compared c = compare(s);
  // The triangles cross at x = 0, between pixel columns 99 and 100.
  EXPECT_EQ(c.warnock.image.at(kW / 2 - 10, kH / 2), a);  // left of the crossing, a is nearer
  EXPECT_EQ(c.warnock.image.at(kW / 2 - 1, kH / 2), a);
  EXPECT_EQ(c.warnock.image.at(kW / 2, kH / 2), b);
  EXPECT_EQ(c.warnock.image.at(kW / 2 + 10, kH / 2), b);
}

Scene random_scene(unsigned seed, int triangles) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> centre(-1.6f, 1.6f), depth(-3.0f, 1.5f), size(0.05f, 0.8f), jitter(-1.0f, 1.0f);
  Scene s;
  Mesh m;
  for (int t = 0; t < triangles; ++t) {
    const glm::vec3 c(centre(rng), centre(rng) * 0.6f, depth(rng));
    const float r = size(rng);
    for (int k = 0; k < 3; ++k) {
      m.positions.push_back(c + r * glm::vec3(jitter(rng), jitter(rng), 0.5f * jitter(rng)));
      m.indices.push_back(static_cast<std::uint32_t>(m.positions.size() - 1));
    }
  }
  m.normals.assign(m.positions.size(), glm::vec3(0.0f));
  s.meshes.push_back(m);
  s.instances.push_back(MeshInstance{});
  return s;
}

TEST(WarnockTest, RandomSceneOfThreeHundredTrianglesMatchesTheReference) {
  const Scene s = random_scene(42, 300);
  const Compared c = compare(s);
  std::size_t visible = 0;
  for (std::uint32_t id = 1; id <= 300; ++id) visible += count_id(c.warnock.image, id) > 0;
  EXPECT_GT(visible, 100u);
  // Flags stay a small part of the image: the comparison with GL keeps most pixels.
  EXPECT_LT(c.warnock.image.ambiguous_count, static_cast<std::size_t>(kW * kH) / 10);
  EXPECT_GT(c.warnock.image.ambiguous_count, 0u);
}

TEST(WarnockTest, ApproximateImagesImproveAsTheDepthLimitRises) {
  const Scene s = random_scene(7, 200);
  const auto polys = project_scene(s.meshes, s.instances, view_projection(), kW, kH);
  const IdImage exact = warnock_id_image(polys, kW, kH).image;
  const int full = full_depth(kW, kH);
  EXPECT_EQ(full, 8);
  std::vector<std::size_t> mismatch;
  for (int limit = 0; limit <= full; ++limit) {
    WarnockOptions opt;
    opt.max_depth = limit;
    const WarnockResult r = warnock_id_image(polys, kW, kH, opt);
    EXPECT_LE(r.stats.deepest, limit);
    mismatch.push_back(count_mismatches(exact, r.image));
  }
  EXPECT_GT(mismatch[0], static_cast<std::size_t>(kW * kH) / 4);
  for (int limit = 2; limit <= full; limit += 2)
    EXPECT_LT(mismatch[static_cast<std::size_t>(limit)], mismatch[static_cast<std::size_t>(limit - 2)]) << limit;
  EXPECT_EQ(mismatch.back(), 0u);  // at full depth the limit never bites
}

TEST(WarnockTest, OnePixelWideTileMatchesTheReference) {
  const Scene s = random_scene(3, 100);
  // A 1 x 4096 column through the middle of the view.
  const glm::dmat4 vp = glm::frustum(-0.0005, 0.0005, -0.06, 0.06, 0.1, 50.0) *
                        glm::lookAt(glm::dvec3(0, 0, 5), glm::dvec3(0), glm::dvec3(0, 1, 0));
  const Compared c = compare(s, 1, 4096, vp);
  EXPECT_EQ(full_depth(1, 4096), 12);
  EXPECT_GT(c.warnock.image.ids.size() - count_id(c.warnock.image, 0), 300u);
}

TEST(WarnockTest, MismatchesAgainstRawIdsSkipAmbiguousPixels) {
  const Scene s = random_scene(11, 50);
  const auto polys = project_scene(s.meshes, s.instances, view_projection(), kW, kH);
  const IdImage exact = warnock_id_image(polys, kW, kH).image;
  ASSERT_GT(exact.ambiguous_count, 0u);
  std::vector<std::uint32_t> ids = exact.ids;
  std::size_t changed = 0;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (i % 7 != 0) continue;
    ids[i] += 1000;  // wrong everywhere we touch, ambiguous or not
    changed += !exact.ambiguous[i];
  }
  EXPECT_EQ(count_mismatches(exact, ids), changed);
  // A GL read-back comes bottom row first: unflipped, almost everything differs.
  EXPECT_GT(count_mismatches(exact, flip_rows(exact.ids, kW, kH)), 1000u);
}

TEST(WarnockTest, EmptySceneIsAllBackgroundWithoutFlags) {
  const Compared c = compare(Scene{});
  EXPECT_EQ(count_id(c.warnock.image, 0), static_cast<std::size_t>(kW * kH));
  EXPECT_EQ(c.warnock.image.ambiguous_count, 0u);
  EXPECT_EQ(c.warnock.stats.regions, 1u);
}

TEST(WarnockTest, DepthImageHoldsTheVisibleSurfaceDepth) {
  Scene s;
  s.add({{-50.0f, -50.0f, 0.0f}, {50.0f, -50.0f, 0.0f}, {0.0f, 50.0f, 0.0f}});
  const Compared c = compare(s);
  // Eye at z = 5, plane at z = 0: eye depth 5 -> window depth of glFrustum(0.1, 50).
  const double n = 0.1, f = 50.0, ze = 5.0;
  const double expected = 0.5 * ((f + n) / (f - n) - 2.0 * f * n / ((f - n) * ze)) + 0.5;
  EXPECT_NEAR(c.warnock.image.depth[static_cast<std::size_t>(kH / 2 * kW + kW / 2)], expected, 1e-6);
  EXPECT_EQ(c.warnock.image.depth, c.reference.depth);
}

}  // namespace
}  // namespace wallsync::render
