#include "render/mesh_topology.h"

#include <gtest/gtest.h>

#include "render/primitives.h"

#include "tests/render/cpu_test_meshes.h"

namespace wallsync::render {
namespace {

using testing::face_vertex_cube;
using testing::indexed_cube;

std::vector<glm::dvec3> welded_world(const MeshTopology& t) { return t.positions; }

std::vector<std::uint32_t> flat(const MeshTopology& t) {
  std::vector<std::uint32_t> idx;
  for (std::size_t i = 0; i < t.triangles.size(); ++i)
    if (!t.collapsed[i]) idx.insert(idx.end(), t.triangles[i].begin(), t.triangles[i].end());
  return idx;
}

TEST(MeshTopologyTest, IndexedCubeIsClosedWithEighteenEdgesEachTwoFacesOpposite) {
  auto topo = build_topology(indexed_cube());
  ASSERT_TRUE(topo.ok());
  EXPECT_EQ(topo->positions.size(), 8u);
  ASSERT_EQ(topo->edges.size(), 18u);
  for (const TopologyEdge& e : topo->edges) {
    EXPECT_LT(e.v0, e.v1);
    EXPECT_EQ(e.face_count, 2u);
    EXPECT_NE(e.forward[0], e.forward[1]);
    EXPECT_NE(e.face[0], e.face[1]);
  }
  const ManifoldCheck check = check_closed_manifold(*topo);
  EXPECT_TRUE(check.closed) << check.message;
  EXPECT_GT(testing::signed_volume(welded_world(*topo), flat(*topo)), 7.99);
}

TEST(MeshTopologyTest, TriangleEdgesPointBackToTheirFaces) {
  auto topo = build_topology(indexed_cube());
  ASSERT_TRUE(topo.ok());
  for (std::size_t t = 0; t < topo->triangles.size(); ++t)
    for (std::uint32_t e : topo->triangle_edges[t]) {
      ASSERT_LT(e, topo->edges.size());
      const TopologyEdge& edge = topo->edges[e];
      EXPECT_TRUE(edge.face[0] == t || edge.face[1] == t);
    }
}

TEST(MeshTopologyTest, ObjStyleCubeWithPerFaceVerticesWeldsIntoClosedManifold) {
  const Mesh cube = face_vertex_cube(1.0f, 1e-6f);  // copies differ by up to 1e-6
  EXPECT_EQ(cube.positions.size(), 36u);
  auto topo = build_topology(cube);
  ASSERT_TRUE(topo.ok());
  EXPECT_EQ(topo->positions.size(), 8u);
  EXPECT_TRUE(check_closed_manifold(*topo).closed);
  EXPECT_TRUE(is_closed_manifold(cube));
}

TEST(MeshTopologyTest, WithoutWeldingTheObjStyleCubeIsOpen) {
  auto topo = build_topology(face_vertex_cube(1.0f, 1e-6f), 0.0);
  ASSERT_TRUE(topo.ok());
  EXPECT_GT(topo->positions.size(), 8u);
  const ManifoldCheck check = check_closed_manifold(*topo);
  EXPECT_FALSE(check.closed);
  EXPECT_EQ(check.problem, ManifoldProblem::kOpenEdge);
}

TEST(MeshTopologyTest, TorusAndSphereWithSeamsAreClosedAndOutward) {
  for (const Mesh& m : {testing::torus(2.0f, 0.5f, 24, 12), testing::uv_sphere(1.0f, 16, 8)}) {
    auto topo = build_topology(m);
    ASSERT_TRUE(topo.ok()) << m.name;
    const ManifoldCheck check = check_closed_manifold(*topo);
    EXPECT_TRUE(check.closed) << m.name << ": " << check.message;
    EXPECT_GT(testing::signed_volume(topo->positions, flat(*topo)), 0.0) << m.name;
  }
  auto torus = build_topology(testing::torus(2.0f, 0.5f, 24, 12));
  EXPECT_EQ(torus->positions.size(), 24u * 12u);  // the seam welded away
  EXPECT_EQ(torus->edges.size(), 3u * 24u * 12u);  // Euler: V - E + F = 0
}

TEST(MeshTopologyTest, SpherePoleTrianglesCollapseAndAreLeftOutOfTheAdjacency) {
  auto topo = build_topology(testing::uv_sphere(1.0f, 16, 8));
  ASSERT_TRUE(topo.ok());
  EXPECT_EQ(topo->collapsed_count, 2u * 16u);
  EXPECT_EQ(topo->positions.size(), 16u * 7u + 2u);
  std::size_t faces = 0;
  for (const TopologyEdge& e : topo->edges) faces += e.face_count;
  EXPECT_EQ(faces, 3 * (topo->triangles.size() - topo->collapsed_count));
}

TEST(MeshTopologyTest, CubeWithOneFaceRemovedIsOpenAndNamesAnEdgeOfTheHole) {
  Mesh cube = indexed_cube();
  // Faces are in the order x-, x+, y-, y+, z-, z+; drop y+ (triangles 6 and 7).
  cube.indices.erase(cube.indices.begin() + 18, cube.indices.begin() + 24);
  auto topo = build_topology(cube);
  ASSERT_TRUE(topo.ok());
  const ManifoldCheck check = check_closed_manifold(*topo);
  EXPECT_FALSE(check.closed);
  EXPECT_EQ(check.problem, ManifoldProblem::kOpenEdge);
  EXPECT_DOUBLE_EQ(check.a.y, 1.0);  // the hole's rim is at y = +1
  EXPECT_DOUBLE_EQ(check.b.y, 1.0);
  EXPECT_NE(check.message.find("open edge"), std::string::npos);
  EXPECT_FALSE(is_closed_manifold(cube));
}

TEST(MeshTopologyTest, FlippedFaceIsReportedAsInconsistentOrientation) {
  Mesh cube = indexed_cube();
  std::swap(cube.indices[1], cube.indices[2]);  // flip triangle 0 only
  auto topo = build_topology(cube);
  ASSERT_TRUE(topo.ok());
  const ManifoldCheck check = check_closed_manifold(*topo);
  EXPECT_FALSE(check.closed);
  EXPECT_EQ(check.problem, ManifoldProblem::kInconsistentOrientation);
}

TEST(MeshTopologyTest, ThirdFaceOnAnEdgeIsNonManifold) {
  Mesh cube = indexed_cube();
  cube.positions.push_back({0.0f, 3.0f, 0.0f});
  cube.indices.insert(cube.indices.end(), {2, 6, 8});  // a fin on edge 2-6
  auto topo = build_topology(cube);
  ASSERT_TRUE(topo.ok());
  const ManifoldCheck check = check_closed_manifold(*topo);
  EXPECT_FALSE(check.closed);
  // Edge 2-6 has three faces; the fin's other edges have one. Either comes first,
  // both are reported, never "closed".
  EXPECT_TRUE(check.problem == ManifoldProblem::kNonManifoldEdge ||
              check.problem == ManifoldProblem::kOpenEdge);
  bool found = false;
  for (const TopologyEdge& e : topo->edges) found |= e.face_count == 3;
  EXPECT_TRUE(found);
}

TEST(MeshTopologyTest, CollapsedTrianglesDoNotBreakAClosedCube) {
  Mesh cube = indexed_cube();
  cube.indices.insert(cube.indices.end(), {0, 0, 1, 3, 3, 3});  // an edge-like and a point-like triangle
  auto topo = build_topology(cube);
  ASSERT_TRUE(topo.ok());
  EXPECT_EQ(topo->collapsed_count, 2u);
  EXPECT_EQ(topo->triangle_edges[12][0], kNoFace);
  EXPECT_TRUE(check_closed_manifold(*topo).closed);
}

TEST(MeshTopologyTest, ZeroAreaTriangleFillingATJunctionKeepsTheMeshClosed) {
  Mesh cube = indexed_cube();
  // Split the y+ face (2, 6, 7, 3) with m, the midpoint of its edge 2-6, which
  // the x- face still runs as one edge 6 -> 2. The zero-area triangle (2, 6, m)
  // closes the T-junction.
  cube.indices.erase(cube.indices.begin() + 18, cube.indices.begin() + 24);
  cube.positions.push_back({-1.0f, 1.0f, 0.0f});  // m = 8
  cube.indices.insert(cube.indices.end(), {2, 8, 3, 8, 6, 7, 8, 7, 3, 2, 6, 8});
  auto topo = build_topology(cube);
  ASSERT_TRUE(topo.ok());
  EXPECT_EQ(topo->zero_area_count, 1u);
  EXPECT_EQ(topo->collapsed_count, 0u);
  EXPECT_TRUE(topo->zero_area[topo->triangles.size() - 1]);
  const ManifoldCheck check = check_closed_manifold(*topo);
  EXPECT_TRUE(check.closed) << check.message;
  // Without it the T-junction is a crack.
  cube.indices.resize(cube.indices.size() - 3);
  EXPECT_FALSE(is_closed_manifold(cube));
}

TEST(MeshTopologyTest, OutOfRangeIndexIsAnErrorNamingMeshAndTriangle) {
  Mesh cube = indexed_cube();
  cube.indices[7] = 99;
  auto topo = build_topology(cube);
  ASSERT_FALSE(topo.ok());
  EXPECT_EQ(topo.error().code, ErrorCode::kInvalidInput);
  EXPECT_NE(topo.error().message.find("'cube'"), std::string::npos);
  EXPECT_NE(topo.error().message.find("triangle 2"), std::string::npos);
  cube.indices.pop_back();
  EXPECT_FALSE(build_topology(cube).ok());
  EXPECT_FALSE(is_closed_manifold(cube));
}

TEST(MeshTopologyTest, SceneBuildersClosedShapesWeldClosedAndThePlaneIsOpen) {
  EXPECT_TRUE(is_closed_manifold(make_box("box", glm::vec3(1.0f, 2.0f, 0.5f))));
  EXPECT_TRUE(is_closed_manifold(make_sphere("sphere", 1.0f, 40, 20)));
  EXPECT_TRUE(is_closed_manifold(make_torus("torus", 0.5f, 0.15f, 48, 24)));
  auto plane = build_topology(make_plane("ground", 30.0f));
  ASSERT_TRUE(plane.ok());
  EXPECT_EQ(check_closed_manifold(*plane).problem, ManifoldProblem::kOpenEdge);
}

TEST(MeshTopologyTest, EmptyMeshIsNotClosed) {
  Mesh empty;
  auto topo = build_topology(empty);
  ASSERT_TRUE(topo.ok());
  EXPECT_EQ(check_closed_manifold(*topo).problem, ManifoldProblem::kNoTriangles);
}

}  // namespace
}  // namespace wallsync::render
