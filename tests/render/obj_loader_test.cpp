#include "render/obj_loader.h"

#include <fstream>

#include <gtest/gtest.h>

#include "tests/render/test_configs.h"

namespace wallsync::render {
namespace {

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = testing::temp_dir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(ObjLoaderTest, LoadsAQuadAsTwoTrianglesWithComputedNormals) {
  const std::string path = write_file("quad.obj",
                                      "o quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
  Result<std::vector<Mesh>> meshes = load_obj_meshes(path);
  ASSERT_TRUE(meshes.ok()) << meshes.error().to_string();
  ASSERT_EQ(meshes->size(), 1u);
  const Mesh& m = meshes->front();
  EXPECT_EQ(m.indices.size(), 6u);
  ASSERT_EQ(m.normals.size(), m.positions.size());
  for (const glm::vec3& n : m.normals) EXPECT_NEAR(n.z, 1.0f, 1e-6f);
}

TEST(ObjLoaderTest, AcceptsRelativeNegativeIndices) {
  const std::string path = write_file("neg.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n");
  EXPECT_TRUE(load_obj_meshes(path).ok());
}

TEST(ObjLoaderTest, RefusesAnOutOfRangeIndexWithFileAndLine) {
  const std::string path =
      write_file("bad.obj", "# tiny\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 7\n");
  Result<std::vector<Mesh>> meshes = load_obj_meshes(path);
  ASSERT_FALSE(meshes.ok());
  EXPECT_EQ(meshes.error().where.file, path);
  EXPECT_EQ(meshes.error().where.line, 6);
  EXPECT_EQ(meshes.error().to_string().rfind(path + ":6: error: vertex index 7", 0), 0u)
      << meshes.error().to_string();
}

TEST(ObjLoaderTest, RefusesIndexZeroAndBadNormalIndices) {
  Result<std::vector<Mesh>> zero = load_obj_meshes(write_file("z.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"));
  ASSERT_FALSE(zero.ok());
  EXPECT_EQ(zero.error().where.line, 4);
  Result<std::vector<Mesh>> normal =
      load_obj_meshes(write_file("n.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//2 3//1\n"));
  ASSERT_FALSE(normal.ok());
  EXPECT_EQ(normal.error().where.line, 5);
  EXPECT_NE(normal.error().message.find("normal index 2"), std::string::npos) << normal.error().message;
}

TEST(ObjLoaderTest, RefusesGarbageInAFaceAndShortFaces) {
  Result<std::vector<Mesh>> garbage = load_obj_meshes(write_file("g.obj", "v 0 0 0\nf 1 x 1\n"));
  ASSERT_FALSE(garbage.ok());
  EXPECT_EQ(garbage.error().where.line, 2);
  Result<std::vector<Mesh>> two = load_obj_meshes(write_file("t.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n"));
  ASSERT_FALSE(two.ok());
  EXPECT_EQ(two.error().where.line, 3);
}

TEST(ObjLoaderTest, AMissingFileIsAnErrorNamingIt) {
  Result<std::vector<Mesh>> meshes = load_obj_meshes("/nonexistent/model.obj");
  ASSERT_FALSE(meshes.ok());
  EXPECT_EQ(meshes.error().where.file, "/nonexistent/model.obj");
  EXPECT_EQ(meshes.error().code, ErrorCode::kInvalidInput);
}

TEST(ObjLoaderTest, AFileWithoutFacesIsRefused) {
  EXPECT_FALSE(load_obj_meshes(write_file("e.obj", "v 0 0 0\n")).ok());
}

}  // namespace
}  // namespace wallsync::render
