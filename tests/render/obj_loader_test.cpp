#include "render/obj_loader.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <sys/stat.h>

#include <glm/geometric.hpp>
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
  for (const std::string bad : {"nan", "inf", "-infinity"}) {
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

// 1e39 is finite (it only overflows a float); 1e20 fits a float but its
// products (normals) don't, and rendered unlit; 3e38 rendered nothing.
TEST(ObjLoaderTest, RefusesVertexCoordinatesAbove1e18AsOutOfRangeNamingTheLimit) {
  for (const std::string bad : {"1e39", "-1e39", "3e38", "1e20", "-1.0000001e18", "1e400"}) {
    const std::string path = write_file("big.obj", "v 0 0 0\nv 1 0 0\nv 0 " + bad + " 0\nf 1 2 3\n");
    Result<std::vector<Mesh>> meshes = load_obj_meshes(path);
    ASSERT_FALSE(meshes.ok()) << bad;
    EXPECT_EQ(meshes.error().to_string(),
              path + ":3: error: vertex coordinate '" + bad +
                  "' is out of range (its magnitude must be at most 1e+18)");
  }
}

TEST(ObjLoaderTest, CoordinatesAt1e18StillGetUnitNormals) {
  Result<std::vector<Mesh>> meshes =
      load_obj_meshes(write_file("e18.obj", "v -1e18 -1e18 5\nv 1e18 -1e18 5\nv 1e18 1e18 5\n"
                                            "v -1e18 1e18 5\nf 1 2 3 4\n"));
  ASSERT_TRUE(meshes.ok()) << meshes.error().to_string();
  for (const glm::vec3& n : meshes->front().normals) {
    EXPECT_NEAR(n.x, 0.0f, 1e-6f);
    EXPECT_NEAR(n.z, 1.0f, 1e-6f);
  }
}

TEST(ObjLoaderTest, RefusesNonFiniteNormalsAndTextureCoordinatesWithFileAndLine) {
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  const std::string normal = write_file("vn.obj", tri + "vn 0 nan 1\nf 1//1 2//1 3//1\n");
  Result<std::vector<Mesh>> a = load_obj_meshes(normal);
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.error().to_string(), normal + ":4: error: normal coordinate 'nan' is not a finite number");
  const std::string texture = write_file("vt.obj", tri + "vt 0.5 inf\nf 1/1 2/1 3/1\n");
  Result<std::vector<Mesh>> b = load_obj_meshes(texture);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error().to_string(), texture + ":4: error: texture coordinate 'inf' is not a finite number");
  EXPECT_TRUE(load_obj_meshes(write_file("ok.obj", tri + "vt 0 1\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1\n")).ok());
}

// A normal is a direction: any length a float holds is fine (it is normalized
// on load); past the float range it is out of range.
TEST(ObjLoaderTest, LongNormalsAreNormalizedAndNormalsPastTheFloatRangeRefused) {
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  Result<std::vector<Mesh>> longer = load_obj_meshes(write_file("vl.obj", tri + "vn 0 0 1e30\nf 1//1 2//1 3//1\n"));
  ASSERT_TRUE(longer.ok()) << longer.error().to_string();
  for (const glm::vec3& n : longer->front().normals) EXPECT_EQ(n, glm::vec3(0.0f, 0.0f, 1.0f));
  const std::string normal = write_file("vb.obj", tri + "vn 0 0 1e39\nf 1//1 2//1 3//1\n");
  Result<std::vector<Mesh>> a = load_obj_meshes(normal);
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.error().to_string(), normal + ":4: error: normal coordinate '1e39' is out of range "
                                            "(its magnitude must be at most 3.4028235e+38)");
  const std::string texture = write_file("vtb.obj", tri + "vt 0.5 1e400\nf 1/1 2/1 3/1\n");
  Result<std::vector<Mesh>> b = load_obj_meshes(texture);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error().to_string(), texture + ":4: error: texture coordinate '1e400' is out of range "
                                             "(its magnitude must be at most 3.4028235e+38)");
}

// `vn 0 0 0` has no direction (the shader's normalize would make it NaN): such
// a corner gets the computed normal, and the file's other normals stay.
TEST(ObjLoaderTest, AZeroFileNormalFallsBackToTheComputedNormal) {
  Result<std::vector<Mesh>> meshes = load_obj_meshes(write_file(
      "vz.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 0\nvn 0.6 0 0.8\n"
                "f 1//1 2//2 3//2\nf 2//1 4//1 3//1\n"));
  ASSERT_TRUE(meshes.ok()) << meshes.error().to_string();
  const Mesh& m = meshes->front();
  ASSERT_EQ(m.normals.size(), m.positions.size());
  int kept = 0, computed = 0;
  for (const glm::vec3& n : m.normals) {
    if (glm::length(n - glm::vec3(0.6f, 0.0f, 0.8f)) < 1e-6f) {
      ++kept;
    } else {
      EXPECT_NEAR(glm::length(n - glm::vec3(0.0f, 0.0f, 1.0f)), 0.0f, 1e-6f)
          << n.x << " " << n.y << " " << n.z;
      ++computed;
    }
  }
  EXPECT_EQ(kept, 2);      // corners 2 and 3 of the first face
  EXPECT_EQ(computed, 4);  // corner 1, and the second face's three
}

// A bent quad takes the shorter diagonal: with corner 3 lifted, 2-4 (as the
// file counts) is shorter than 1-3, and both triangles share it.
TEST(ObjLoaderTest, AConvexQuadIsSplitAlongItsShorterDiagonal) {
  Result<std::vector<Mesh>> meshes =
      load_obj_meshes(write_file("bent.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0.5\nv 0 1 0\nf 1 2 3 4\n"));
  ASSERT_TRUE(meshes.ok()) << meshes.error().to_string();
  const Mesh& m = meshes->front();
  ASSERT_EQ(m.indices.size(), 6u);
  for (std::size_t t = 0; t < 6; t += 3) {
    int on_diagonal = 0;
    for (std::size_t k = t; k < t + 3; ++k) {
      const glm::vec3 p = m.positions[m.indices[k]];
      on_diagonal += p == glm::vec3(1, 0, 0) || p == glm::vec3(0, 1, 0);
    }
    EXPECT_EQ(on_diagonal, 2) << "triangle " << t / 3;
  }
}

TEST(ObjLoaderTest, AMalformedFaceReferenceIsRefusedAtItsLine) {
  // tinyobjloader's own message for these buried the line in its text.
  const std::string head = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n";
  for (const std::string face :
       {"f 1/ 2/ 3/", "f 1// 2 3", "f 1/1/ 2 3", "f 1/1/1/1 2 3", "f 1/// 2 3"}) {
    Result<std::vector<Mesh>> m = load_obj_meshes(write_file("fr.obj", head + face + "\n"));
    ASSERT_FALSE(m.ok()) << face;
    EXPECT_EQ(m.error().where.line, 6) << face;
    EXPECT_NE(m.error().message.find("is malformed, expected v, v/vt, v//vn or v/vt/vn"),
              std::string::npos)
        << face << ": " << m.error().message;
  }
  for (const std::string face :
       {"f 1 2 3", "f 1/1 2/1 3/1", "f 1//1 2//1 3//1", "f 1/1/1 2/1/1 3/1/1"})
    EXPECT_TRUE(load_obj_meshes(write_file("fr.obj", head + face + "\n")).ok()) << face;
}

TEST(ObjLoaderTest, ExtraNumbersOnAVertexLineAreCheckedAndTooManyRefused) {
  const std::string tail = "v 1 0 0\nv 0 1 0\nf 1 2 3\n";
  // A weight or a colour after x y z loads; every number must be finite.
  EXPECT_TRUE(load_obj_meshes(write_file("vx.obj", "v 0 0 0 1\n" + tail)).ok());
  EXPECT_TRUE(load_obj_meshes(write_file("vx.obj", "v 0 0 0 1 0.5 0.2\n" + tail)).ok());
  Result<std::vector<Mesh>> nan = load_obj_meshes(write_file("vx.obj", "v 0 0 0 nan\n" + tail));
  ASSERT_FALSE(nan.ok());
  EXPECT_EQ(nan.error().message, "vertex coordinate 'nan' is not a finite number");
  for (const char* v : {"v 0 0 0 1 2\n", "v 0 0 0 1 2 3 4\n"}) {
    Result<std::vector<Mesh>> odd = load_obj_meshes(write_file("vx.obj", v + tail));
    ASSERT_FALSE(odd.ok()) << v;
    EXPECT_EQ(odd.error().where.line, 1);
    EXPECT_NE(odd.error().message.find("expected 3 (x y z), 4 (then w) or 6 (then r g b)"),
              std::string::npos)
        << odd.error().message;
  }
  // A comment after the numbers is no number.
  EXPECT_TRUE(
      load_obj_meshes(write_file("vx.obj", "v 0 0 0 # corner\nvn 0 0 1 #up\nv 1 0 0\n"
                                           "v 0 1 0\nf 1 2 3 # tri\nf 1 2 3#c\n"))
          .ok());
  Result<std::vector<Mesh>> hex = load_obj_meshes(write_file("vx.obj", "v 0x10 0 0\n" + tail));
  ASSERT_FALSE(hex.ok());
  EXPECT_EQ(hex.error().message, "vertex coordinate '0x10' is not a number");
  Result<std::vector<Mesh>> normal =
      load_obj_meshes(write_file("vx.obj", "vn 0 0 1 5\nv 0 0 0\n" + tail));
  ASSERT_FALSE(normal.ok());
  EXPECT_EQ(normal.error().message, "normal has 4 coordinates, expected 3");
  Result<std::vector<Mesh>> texture =
      load_obj_meshes(write_file("vx.obj", "vt 0 0 0 nan\nv 0 0 0\n" + tail));
  ASSERT_FALSE(texture.ok());
  EXPECT_EQ(texture.error().where.line, 1);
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

// Sum of the triangles' areas, and how many face away from `facing`.
struct Coverage {
  double area = 0.0;
  int facing_away = 0;
};
Coverage coverage(const Mesh& m, glm::vec3 facing) {
  Coverage c;
  for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    const glm::dvec3 a(m.positions[m.indices[t]]), b(m.positions[m.indices[t + 1]]), d(m.positions[m.indices[t + 2]]);
    const glm::dvec3 n = glm::cross(b - a, d - a);
    c.area += 0.5 * glm::length(n);
    if (glm::dot(n, glm::dvec3(facing)) <= 0.0) ++c.facing_away;
  }
  return c;
}

std::string face_line(int corners, bool reverse) {
  std::string f = "f";
  for (int i = 0; i < corners; ++i) f += " " + std::to_string(reverse ? corners - i : i + 1);
  return f + "\n";
}

// tinyobjloader's triangulation lost about half of these faces.
TEST(ObjLoaderTest, ConcaveFacesKeepTheirAreaAndTheirWinding) {
  const std::string l_shape =
      "v -0.6 1.2 -1\nv 0.6 1.2 -1\nv 0.6 1.35 -1\nv -0.3 1.35 -1\nv -0.3 1.75 -1\nv -0.6 1.75 -1\n";
  const std::string u_shape =
      "v -0.6 1.2 -1\nv 0.6 1.2 -1\nv 0.6 1.75 -1\nv 0.3 1.75 -1\nv 0.3 1.4 -1\nv -0.3 1.4 -1\n"
      "v -0.3 1.75 -1\nv -0.6 1.75 -1\n";
  const std::string dart = "v 0 0 0\nv 3 -0.2 0\nv 2.5 0 0\nv 3 0.2 0\n";  // shorter diagonal outside
  struct Case {
    const char* name;
    std::string vertices;
    int corners;
    double area;
  };
  for (const Case& c : {Case{"L", l_shape, 6, 0.30}, Case{"U", u_shape, 8, 0.45}, Case{"dart", dart, 4, 0.5}}) {
    for (const bool reverse : {false, true}) {
      const std::string what = std::string(c.name) + (reverse ? " clockwise" : " counter-clockwise");
      Result<std::vector<Mesh>> meshes =
          load_obj_meshes(write_file("concave.obj", c.vertices + face_line(c.corners, reverse)));
      ASSERT_TRUE(meshes.ok()) << meshes.error().to_string();
      const Mesh& m = meshes->front();
      const glm::vec3 facing(0.0f, 0.0f, reverse ? -1.0f : 1.0f);
      EXPECT_EQ(m.indices.size(), 3u * (c.corners - 2)) << what;
      const Coverage cov = coverage(m, facing);
      EXPECT_NEAR(cov.area, c.area, 1e-6) << what;
      EXPECT_EQ(cov.facing_away, 0) << what;
      for (const glm::vec3& n : m.normals) EXPECT_NEAR(glm::dot(n, facing), 1.0f, 1e-5f) << what;
    }
  }
}

// tinyobjloader keeps a face's corner count in a byte: 302 must not read as 46.
TEST(ObjLoaderTest, AConcaveFaceOfManyCornersAmongTrianglesKeepsItsCornersAndArea) {
  // A comb: a 75 x 1 base with 75 teeth 0.5 wide and 1 high, 2 + 4 x 75 corners.
  constexpr int kTeeth = 75;
  std::string text = "o comb\nv 0 0 0\nv " + std::to_string(kTeeth) + " 0 0\n";
  for (int i = kTeeth - 1; i >= 0; --i) {
    const std::string right = std::to_string(i + 1), middle = std::to_string(i + 0.5), left = std::to_string(i);
    text += "v " + right + " 2 0\nv " + middle + " 2 0\nv " + middle + " 1 0\nv " + left + " 1 0\n";
  }
  const int corners = 2 + 4 * kTeeth;
  text += "v 100 0 0\nv 101 0 0\nv 100 1 0\n";
  text += "f -3 -2 -1\n" + face_line(corners, false) + "f -3 -2 -1\n";
  Result<std::vector<Mesh>> meshes = load_obj_meshes(write_file("comb.obj", text));
  ASSERT_TRUE(meshes.ok()) << meshes.error().to_string();
  ASSERT_EQ(meshes->size(), 1u);
  const Mesh& m = meshes->front();
  EXPECT_EQ(m.indices.size(), 3u * (1 + (corners - 2) + 1));
  const Coverage cov = coverage(m, {0.0f, 0.0f, 1.0f});
  EXPECT_NEAR(cov.area, 0.5 + kTeeth * 1.5 + 0.5, 1e-6);
  EXPECT_EQ(cov.facing_away, 0);
}

TEST(ObjLoaderTest, AHugeConvexFaceLoadsAsAFan) {
  constexpr int kCorners = 100000;
  std::string text;
  text.reserve(std::size_t(kCorners) * 40);
  for (int i = 0; i < kCorners; ++i) {
    const double a = 2.0 * 3.14159265358979323846 * i / kCorners;
    text += "v " + std::to_string(std::cos(a)) + " " + std::to_string(std::sin(a)) + " 0\n";
  }
  text += face_line(kCorners, false);
  Result<std::vector<Mesh>> meshes = load_obj_meshes(write_file("circle.obj", text));
  ASSERT_TRUE(meshes.ok()) << meshes.error().to_string();
  const Mesh& m = meshes->front();
  EXPECT_EQ(m.indices.size(), 3u * (kCorners - 2));
  EXPECT_NEAR(coverage(m, {0.0f, 0.0f, 1.0f}).area, 3.14159265358979323846, 1e-4);
}

TEST(ObjLoaderTest, AFileWithoutFacesIsRefused) {
  EXPECT_FALSE(load_obj_meshes(write_file("e.obj", "v 0 0 0\n")).ok());
}

}  // namespace
}  // namespace wallsync::render
