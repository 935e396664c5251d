#include "render/cpu_raster.h"

#include <glm/ext/matrix_clip_space.hpp>
#include <glm/ext/matrix_transform.hpp>
#include <gtest/gtest.h>

namespace wallsync::render {
namespace {

// An orthographic view mapping world (x, y) in [0, w] x [0, h] to pixels, with
// world y = h - pixel y; world z = 1 is nearer than z = -1.
glm::dmat4 pixel_ortho(int w, int h) { return glm::ortho(0.0, double(w), 0.0, double(h), -10.0, 10.0); }

// A mesh of one triangle per call, given in pixel coordinates (y down) and depth z (world).
struct Builder {
  explicit Builder(int height) : h(height) {}
  int h;
  std::vector<Mesh> meshes;
  std::vector<MeshInstance> instances;
  std::uint32_t next_id = 1;
  std::uint32_t add(std::vector<glm::dvec2> px, double z, bool ccw_in_gl = true) {
    Mesh m;
    for (const auto& p : px) m.positions.push_back(glm::vec3(glm::dvec3(p.x, h - p.y, z)));
    m.indices = ccw_in_gl ? std::vector<std::uint32_t>{0, 1, 2} : std::vector<std::uint32_t>{0, 2, 1};
    m.normals.assign(3, glm::vec3(0.0f));
    meshes.push_back(m);
    MeshInstance inst;
    inst.mesh = static_cast<std::uint32_t>(meshes.size() - 1);
    inst.first_primitive_id = next_id;
    instances.push_back(inst);
    return next_id++;
  }
};

TEST(CpuRasterTest, TopLeftRuleOwnsTopAndLeftEdgesOnly) {
  // A square from pixel 2.5 to 6.5: centres 2.5..5.5 in each axis are in (16 pixels);
  // the right (6.5) and bottom (6.5) rows of centres lie on edges that are not top-left.
  Builder b{10};
  b.add({{2.5, 2.5}, {2.5, 6.5}, {6.5, 6.5}}, 0.0);  // counter-clockwise in GL (y up)
  b.add({{2.5, 2.5}, {6.5, 6.5}, {6.5, 2.5}}, 0.0);
  const auto polys = project_scene(b.meshes, b.instances, pixel_ortho(10, 10), 10, 10);
  ASSERT_EQ(polys.size(), 2u);
  const IdImage img = reference_id_image(polys, 10, 10);
  int covered = 0, both = 0;
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 10; ++x) {
      const bool in = img.at(x, y) != 0;
      covered += in;
      const bool expected = x >= 2 && x <= 5 && y >= 2 && y <= 5;
      EXPECT_EQ(in, expected) << x << "," << y;
      int owners = polys[0].covers(x + 0.5, y + 0.5) + polys[1].covers(x + 0.5, y + 0.5);
      both += owners > 1;
    }
  EXPECT_EQ(covered, 16);
  EXPECT_EQ(both, 0);  // the shared diagonal through pixel centres is owned once
  // Centres on the edges are ambiguous: the whole square's rim and its diagonal.
  EXPECT_TRUE(img.ambiguous[2 * 10 + 2] & kAmbiguousEdge);
  EXPECT_TRUE(img.ambiguous[3 * 10 + 3]);
  EXPECT_FALSE(img.ambiguous[3 * 10 + 4]);
}

TEST(CpuRasterTest, RowZeroIsTheTopOfTheImage) {
  Builder b{8};
  b.add({{0, 0}, {0, 2}, {8, 0}}, 0.0);  // a sliver along the top (pixel y near 0)
  const IdImage img = reference_id_image(project_scene(b.meshes, b.instances, pixel_ortho(8, 8), 8, 8), 8, 8);
  EXPECT_NE(img.at(0, 0), 0u);
  EXPECT_EQ(img.at(0, 7), 0u);
  const auto gl_order = flip_rows(img.ids, 8, 8);
  EXPECT_EQ(gl_order[7 * 8], img.at(0, 0));  // GL's last row is our first
  EXPECT_EQ(flip_rows(gl_order, 8, 8), img.ids);
}

TEST(CpuRasterTest, BackFacesAreMarkedAndCulledOnRequest) {
  Builder b{8};
  b.add({{1, 1}, {1, 6}, {6, 6}}, 0.0, true);
  b.add({{1, 1}, {1, 6}, {6, 6}}, 0.0, false);
  const auto polys = project_scene(b.meshes, b.instances, pixel_ortho(8, 8), 8, 8);
  ASSERT_EQ(polys.size(), 2u);
  EXPECT_FALSE(polys[0].back_facing);
  EXPECT_TRUE(polys[1].back_facing);
  RasterOptions cull;
  cull.cull_back_faces = true;
  const auto culled = project_scene(b.meshes, b.instances, pixel_ortho(8, 8), 8, 8, cull);
  ASSERT_EQ(culled.size(), 1u);
  EXPECT_EQ(culled[0].id, 1u);
}

TEST(CpuRasterTest, NearerDepthWinsAndEqualDepthKeepsTheFirstDrawn) {
  Builder b{8};
  const auto far = b.add({{0, 0}, {0, 8}, {8, 8}}, -1.0);   // world z -1: farther from a camera at +z
  const auto near = b.add({{0, 0}, {0, 8}, {8, 8}}, 1.0);
  const auto tie = b.add({{0, 0}, {0, 8}, {8, 8}}, 1.0);
  const auto polys = project_scene(b.meshes, b.instances, pixel_ortho(8, 8), 8, 8);
  const IdImage img = reference_id_image(polys, 8, 8);
  EXPECT_EQ(img.at(1, 6), near);
  EXPECT_NE(img.at(1, 6), far);
  EXPECT_NE(img.at(1, 6), tie);
  EXPECT_TRUE(img.ambiguous[6 * 8 + 1] & kAmbiguousDepth);  // the tie is within the depth epsilon
  EXPECT_NEAR(img.depth[6 * 8 + 1], 0.45, 1e-6);  // glm::ortho near -10 far 10: z = 1 -> 0.45
}

TEST(CpuRasterTest, TriangleCrossingTheNearPlaneIsClippedNotInverted) {
  // Perspective camera at the origin looking down -z; a floor triangle reaching behind the eye.
  const glm::dmat4 proj = glm::frustum(-0.1, 0.1, -0.1, 0.1, 0.1, 100.0);
  Mesh m;
  m.positions = {{-5.0f, -1.0f, -20.0f}, {5.0f, -1.0f, -20.0f}, {0.0f, -1.0f, 5.0f}};
  m.indices = {0, 1, 2};
  m.normals.assign(3, glm::vec3(0.0f));
  const auto polys = project_scene({m}, {MeshInstance{}}, proj, 32, 32);
  ASSERT_EQ(polys.size(), 1u);
  EXPECT_GE(polys[0].count, 4);  // the near plane cut off a corner
  const IdImage img = reference_id_image(polys, 32, 32);
  // The floor fills the lower half below the horizon, nothing above it.
  EXPECT_NE(img.at(16, 31), 0u);
  EXPECT_EQ(img.at(16, 2), 0u);
  // Entirely behind the eye: nothing.
  Mesh behind = m;
  for (auto& p : behind.positions) p.z = 5.0f;
  EXPECT_TRUE(project_scene({behind}, {MeshInstance{}}, proj, 32, 32).empty());
}

}  // namespace
}  // namespace wallsync::render
