#include "render/obj_loader.h"

#include <filesystem>
#include <fstream>

#include <sys/stat.h>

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

TEST(ObjLoaderTest, ADirectoryIsRefusedAsNotARegularFile) {
  const std::string dir = testing::temp_dir();
  Result<std::vector<Mesh>> meshes = load_obj_meshes(dir);
  ASSERT_FALSE(meshes.ok());
  EXPECT_EQ(meshes.error().where.file, dir);
  EXPECT_NE(meshes.error().message.find("is not a regular file (a directory)"), std::string::npos)
      << meshes.error().to_string();
}

// Before the fix these hung (FIFO) or grew memory without bound (/dev/zero).
TEST(ObjLoaderTest, DevZeroAndAFifoAreRefusedWithoutReadingThem) {
  Result<std::vector<Mesh>> zero = load_obj_meshes("/dev/zero");
  ASSERT_FALSE(zero.ok());
  EXPECT_EQ(zero.error().to_string(),
            "/dev/zero: error: OBJ model path is not a regular file (a device)");
  const std::string fifo = testing::temp_dir() + "/model.obj";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  Result<std::vector<Mesh>> piped = load_obj_meshes(fifo);
  ASSERT_FALSE(piped.ok());
  EXPECT_EQ(piped.error().to_string(),
            fifo + ": error: OBJ model path is not a regular file (a FIFO)");
}

TEST(ObjLoaderTest, AFileOverTheSizeCapIsRefusedNamingBothSizes) {
  const std::string path = testing::temp_dir() + "/huge.obj";
  std::ofstream(path) << "v 0 0 0\n";
  std::filesystem::resize_file(path, kMaxObjFileBytes + 1);  // sparse: no disk used
  Result<std::vector<Mesh>> meshes = load_obj_meshes(path);
  std::filesystem::remove(path);
  ASSERT_FALSE(meshes.ok());
  EXPECT_EQ(meshes.error().message, "OBJ file is " + std::to_string(kMaxObjFileBytes + 1) +
                                        " bytes, expected at most " +
                                        std::to_string(kMaxObjFileBytes));
}

TEST(ObjLoaderTest, RefusesNonFiniteVertexCoordinatesWithFileAndLine) {
  // 1e39 is a finite double but infinite as the float a Mesh stores.
  for (const std::string bad : {"nan", "inf", "-infinity", "1e400", "1e39"}) {
    const std::string path = write_file("nf.obj", "v 0 0 0\nv 1 0 0\nv 0 " + bad + " 0\nf 1 2 3\n");
    Result<std::vector<Mesh>> meshes = load_obj_meshes(path);
    ASSERT_FALSE(meshes.ok()) << bad;
    EXPECT_EQ(meshes.error().to_string(),
              path + ":3: error: vertex coordinate '" + bad + "' is not a finite number");
  }
  // Underflow is harmless (it rounds to zero), so it loads.
  EXPECT_TRUE(
      load_obj_meshes(write_file("tiny.obj", "v 1e-400 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")).ok());
}

TEST(ObjLoaderTest, RefusesNonFiniteNormalsAndTextureCoordinatesWithFileAndLine) {
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  const std::string normal = write_file("vn.obj", tri + "vn 0 nan 1\nf 1//1 2//1 3//1\n");
  Result<std::vector<Mesh>> a = load_obj_meshes(normal);
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.error().to_string(), normal + ":4: error: normal coordinate 'nan' is not a finite number");
  const std::string texture = write_file("vt.obj", tri + "vt 0.5 1e400\nf 1/1 2/1 3/1\n");
  Result<std::vector<Mesh>> b = load_obj_meshes(texture);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error().to_string(), texture + ":4: error: texture coordinate '1e400' is not a finite number");
  EXPECT_TRUE(load_obj_meshes(write_file("ok.obj", tri + "vt 0 1\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1\n")).ok());
}

TEST(ObjLoaderTest, RefusesAVertexCoordinateThatIsNotANumber) {
  Result<std::vector<Mesh>> meshes = load_obj_meshes(write_file("nn.obj", "v 0 0 0\nv 1 x 0\n"));
  ASSERT_FALSE(meshes.ok());
  EXPECT_EQ(meshes.error().where.line, 2);
  EXPECT_EQ(meshes.error().message, "vertex coordinate 'x' is not a number");
}

TEST(ObjLoaderTest, AnOutOfRangeIndexCountsWhatIsDefinedInPlainEnglish) {
  Result<std::vector<Mesh>> three =
      load_obj_meshes(write_file("p.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"));
  ASSERT_FALSE(three.ok());
  EXPECT_EQ(three.error().message, "vertex index 4 is out of range (3 vertices defined so far)");
  Result<std::vector<Mesh>> one = load_obj_meshes(write_file("s.obj", "v 0 0 0\nf 1 2 3\n"));
  ASSERT_FALSE(one.ok());
  EXPECT_EQ(one.error().message, "vertex index 2 is out of range (1 vertex defined so far)");
}

TEST(ObjLoaderTest, AFileWithoutFacesIsRefused) {
  EXPECT_FALSE(load_obj_meshes(write_file("e.obj", "v 0 0 0\n")).ok());
}

}  // namespace
}  // namespace wallsync::render
