// OBJ materials: mtllib libraries read beside the model, Kd/Ks/Ns per
// material, one mesh per material used, and errors at FILE:LINE.
#include "render/obj_materials.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "render/obj_loader.h"
#include "tests/render/test_configs.h"

namespace wallsync::render {
namespace {

struct Files {
  std::string dir = testing::temp_dir();
  std::string write(const std::string& name, const std::string& text) const {
    const std::string path = dir + "/" + name;
    std::ofstream(path) << text;
    return path;
  }
};

// Two quads of one object, each with its own material.
const char* const kTwoQuads =
    "mtllib colours.mtl\n"
    "o wall\n"
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\n"
    "usemtl red\n"
    "f 1 2 3 4\n"
    "usemtl blue\n"
    "f 2 5 6 3\n";

TEST(ObjMaterialsTest, EachMaterialOfAnObjectIsItsOwnMeshWithItsColours) {
  Files f;
  f.write("colours.mtl",
          "# exported\nnewmtl red\nKd 1 0 0\nKs 0.5 0.5 0.5\nNs 96\nmap_Kd red.png\n"
          "newmtl blue\nKd 0 0 1\n");
  const std::string obj = f.write("two.obj", kTwoQuads);
  Result<ObjModel> model = load_obj_model(obj);
  ASSERT_TRUE(model.ok()) << model.error().to_string();
  ASSERT_EQ(model->meshes.size(), 2u);
  EXPECT_EQ(model->meshes[0].name, "wall/red");
  EXPECT_EQ(model->meshes[1].name, "wall/blue");
  EXPECT_EQ(model->meshes[0].indices.size(), 6u);
  EXPECT_EQ(model->meshes[1].indices.size(), 6u);
  EXPECT_EQ(model->materials[0].diffuse, glm::vec3(1, 0, 0));
  EXPECT_EQ(model->materials[0].specular, glm::vec3(0.5f));
  EXPECT_EQ(model->materials[0].shininess, 96.0f);
  EXPECT_EQ(model->materials[1].diffuse, glm::vec3(0, 0, 1));
  EXPECT_EQ(model->materials[1].specular, Material{}.specular);  // no Ks: the default
  EXPECT_EQ(model->materials[1].shininess, Material{}.shininess);

  Result<Scene> scene = load_obj_scene(obj);
  ASSERT_TRUE(scene.ok()) << scene.error().to_string();
  ASSERT_EQ(scene->instances.size(), 2u);
  EXPECT_EQ(scene->instances[0].material.diffuse, glm::vec3(1, 0, 0));
  EXPECT_EQ(scene->instances[1].material.diffuse, glm::vec3(0, 0, 1));
}

TEST(ObjMaterialsTest, OneValueKdIsGreyNsZeroIsOneAndTheFirstDefinitionOfANameWins) {
  Files f;
  f.write("a.mtl", "newmtl m\nKd 0.25\nNs 0\n");
  f.write("b.mtl", "newmtl m\nKd 1 1 0\n");
  const std::string obj = f.write("m.obj", "mtllib a.mtl b.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n");
  Result<ObjModel> model = load_obj_model(obj);
  ASSERT_TRUE(model.ok()) << model.error().to_string();
  ASSERT_EQ(model->materials.size(), 1u);
  EXPECT_EQ(model->materials[0].diffuse, glm::vec3(0.25f));
  EXPECT_EQ(model->materials[0].shininess, 1.0f);
}

TEST(ObjMaterialsTest, WithoutMtllibUsemtlIsIgnoredAndTheDefaultMaterialKept) {
  Files f;
  const std::string obj = f.write("plain.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl anything\nf 1 2 3\n");
  Result<ObjModel> model = load_obj_model(obj);
  ASSERT_TRUE(model.ok()) << model.error().to_string();
  ASSERT_EQ(model->materials.size(), 1u);
  EXPECT_EQ(model->materials[0].diffuse, Material{}.diffuse);
}

TEST(ObjMaterialsTest, AMissingLibraryIsAnErrorAtItsMtllibLine) {
  Files f;
  const std::string obj = f.write("lost.obj", "# model\nmtllib lost.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  Result<ObjModel> model = load_obj_model(obj);
  ASSERT_FALSE(model.ok());
  EXPECT_EQ(model.error().to_string().rfind(obj + ":2: error: cannot read material library '" + f.dir +
                                                "/lost.mtl': ",
                                            0),
            0u)
      << model.error().to_string();
}

TEST(ObjMaterialsTest, AUsemtlNoLibraryDefinesIsAnErrorAtItsLine) {
  Files f;
  f.write("colours.mtl", "newmtl red\nKd 1 0 0\n");
  Result<ObjModel> model = load_obj_model(f.write("two.obj", kTwoQuads));
  ASSERT_FALSE(model.ok());
  EXPECT_EQ(model.error().where.line, 11);
  EXPECT_NE(model.error().message.find("usemtl 'blue'"), std::string::npos) << model.error().message;
}

TEST(ObjMaterialsTest, BadLibraryValuesAreErrorsAtTheLibrarysLine) {
  const struct {
    const char* mtl;
    int line;
    const char* says;
  } cases[] = {
      {"newmtl red\nKd 1 -0.5 0\n", 2, "Kd value '-0.5' is not a number in [0, 1000]"},
      {"newmtl red\nKd 1 1e300 0\n", 2, "Kd value '1e300' is not a number in [0, 1000]"},
      {"newmtl red\nKd 1 nan 0\n", 2, "Kd value 'nan'"},
      {"newmtl red\nKs 1 0\n", 2, "Ks has 2 values, expected 1 or 3"},
      {"newmtl red\nNs 20000\n", 2, "Ns '20000' is not a number in [0, 10000]"},
      {"Kd 1 0 0\nnewmtl red\n", 1, "Kd comes before any newmtl"},
      {"newmtl my red\n", 1, "has spaces"},
      {"newmtl red\nnewmtl red\nKd 1 x 0\n", 3, "Kd value 'x'"},  // a repeat is checked too
  };
  for (const auto& c : cases) {
    Files f;
    const std::string mtl = f.write("colours.mtl", c.mtl);
    Result<ObjModel> model = load_obj_model(f.write("two.obj", kTwoQuads));
    ASSERT_FALSE(model.ok()) << c.mtl;
    EXPECT_EQ(model.error().where.file, mtl) << c.mtl;
    EXPECT_EQ(model.error().where.line, c.line) << c.mtl;
    EXPECT_NE(model.error().message.find(c.says), std::string::npos) << model.error().message;
  }
}

TEST(ObjMaterialsTest, ALibraryThatIsAFolderIsRefusedByName) {
  Files f;
  std::filesystem::create_directory(f.dir + "/colours.mtl");
  Result<ObjModel> model = load_obj_model(f.write("two.obj", kTwoQuads));
  ASSERT_FALSE(model.ok());
  EXPECT_EQ(model.error().where.line, 1);
  EXPECT_NE(model.error().message.find("not a regular file"), std::string::npos) << model.error().message;
}

TEST(ObjMaterialsTest, AByteOrderMarkAndTrailingCommentsAreNotPartOfTheText) {
  Files f;
  f.write("colours.mtl", "\xEF\xBB\xBFnewmtl red\nKd 1 0 0 # pure red\nnewmtl blue # the other\nKd 0 0 1\n");
  const std::string obj = f.write("two.obj", std::string("\xEF\xBB\xBFmtllib colours.mtl # beside it\n") +
                                                 (kTwoQuads + std::string(kTwoQuads).find('\n') + 1));
  Result<ObjModel> model = load_obj_model(obj);
  ASSERT_TRUE(model.ok()) << model.error().to_string();
  ASSERT_EQ(model->materials.size(), 2u);
  EXPECT_EQ(model->materials[0].diffuse, glm::vec3(1, 0, 0));
  EXPECT_EQ(model->materials[1].diffuse, glm::vec3(0, 0, 1));
}

TEST(ObjMaterialsTest, AUsemtlAboveTheMtllibThatDefinesItIsAnErrorAtItsLine) {
  Files f;
  f.write("colours.mtl", "newmtl red\nKd 1 0 0\n");
  Result<ObjModel> model = load_obj_model(f.write("late.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\nmtllib colours.mtl\n"));
  ASSERT_FALSE(model.ok());
  EXPECT_EQ(model.error().where.line, 4);
  EXPECT_NE(model.error().message.find("comes before the mtllib line that defines it"), std::string::npos)
      << model.error().message;
}

TEST(ObjMaterialsTest, ANamelessUsemtlOrMtllibAnNsWithTwoValuesAndANulByteAreErrors) {
  // Each used to load: a bare tag (no space after it) was not read at all.
  Files f;
  f.write("colours.mtl", "newmtl red\nKd 1 0 0\n");
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  struct Case {
    std::string obj;
    std::string mtl;
    int line;
    std::string says;
  };
  const Case cases[] = {
      {"mtllib colours.mtl\n" + tri + "usemtl\nf 1 2 3\n", "", 5, "usemtl has no material name"},
      {"mtllib\n" + tri + "f 1 2 3\n", "", 1, "mtllib names no material library file"},
      {"mtllib two.mtl\n" + tri + "f 1 2 3\n", "newmtl red\nNs 1 2\n", 2, "Ns has more than one value"},
      {"mtllib two.mtl\n" + tri + "f 1 2 3\n", std::string("newmtl red\nKd 1 0 0\0\n", 21), 1,
       "it holds a NUL byte"},
  };
  for (const Case& c : cases) {
    if (!c.mtl.empty()) f.write("two.mtl", c.mtl);
    Result<ObjModel> m = load_obj_model(f.write("bad.obj", c.obj));
    ASSERT_FALSE(m.ok()) << c.says;
    EXPECT_EQ(m.error().where.line, c.line) << c.says;
    EXPECT_NE(m.error().message.find(c.says), std::string::npos) << m.error().message;
  }
}

TEST(ObjMaterialsTest, AVertexOrNormalWithoutThreeCoordinatesIsAnErrorAtItsLine) {
  Files f;
  Result<ObjModel> v = load_obj_model(f.write("v2.obj", "v 0 0 0\nv -0.5 1\nv 0 1 0\nf 1 2 3\n"));
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.error().where.line, 2);
  EXPECT_NE(v.error().message.find("vertex has 2 coordinates, expected 3"), std::string::npos) << v.error().message;
  Result<ObjModel> vn = load_obj_model(f.write("vn1.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0\nf 1//1 2//1 3//1\n"));
  ASSERT_FALSE(vn.ok());
  EXPECT_EQ(vn.error().where.line, 4);
  EXPECT_TRUE(load_obj_model(f.write("vt1.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.5\nf 1/1 2/1 3/1\n")).ok());
}

TEST(ObjMaterialsTest, ALibraryWhoseNameHasASpaceIsRead) {
  Files f;
  f.write("my colours.mtl", "newmtl red\nKd 1 0 0\n");
  Result<ObjModel> model =
      load_obj_model(f.write("m.obj", "mtllib my colours.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n"));
  ASSERT_TRUE(model.ok()) << model.error().to_string();
  EXPECT_EQ(model->materials.at(0).diffuse, glm::vec3(1, 0, 0));
}

}  // namespace
}  // namespace wallsync::render
