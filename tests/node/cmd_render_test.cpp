// The offline commands of wallsync-node, run as a user would run them.
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include "render/image.h"
#include "tests/node/temp_dir.h"

namespace wallsync::node {
namespace {

struct CliRun {
  int status = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

CliRun run_cli(const std::string& args, const std::string& dir) {
  const std::string out_path = dir + "/stdout.txt";
  const std::string err_path = dir + "/stderr.txt";
  const std::string cmd = std::string(WALLSYNC_NODE_EXE) + " " + args + " >" + out_path + " 2>" + err_path;
  const int rc = std::system(cmd.c_str());
  CliRun out;
  out.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  out.out = slurp(out_path);
  out.err = slurp(err_path);
  return out;
}

std::string temp_dir() { return testing::temp_dir("wallsync-cli"); }

const std::string kExamples = std::string(WALLSYNC_SOURCE_DIR) + "/config/examples/";

TEST(GlNodeCli, RenderPrintsOnlyWhatItWroteOnStdoutAndItsLogOnStderr) {
  const std::string dir = temp_dir();
  const CliRun r = run_cli("render " + kExamples + "local-2x2.toml --tile r0c0 --out " + dir + "/t.png", dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, "wrote " + dir + "/t.png (480x270)\n");
  EXPECT_NE(r.err.find("GL context"), std::string::npos) << r.err;
}

TEST(GlNodeCli, RenderedTilesStitchIntoTheFullWallImage) {
  const std::string dir = temp_dir();
  for (const char* tile : {"r0c0", "r0c1", "r1c0", "r1c1"}) {
    const CliRun r = run_cli("render " + kExamples + "local-2x2.toml --tile " + tile + " --frame 30 --out " + dir +
                          "/" + tile + ".png",
                      dir);
    ASSERT_EQ(r.status, 0) << r.err;
  }
  ASSERT_EQ(run_cli("stitch " + kExamples + "local-2x2.toml --in " + dir + "/{tile}.png --out " + dir + "/wall.png", dir)
                .status,
            0);
  ASSERT_EQ(run_cli("render " + kExamples + "local-2x2.toml --full --frame 30 --out " + dir + "/full.png", dir).status, 0);
  Result<render::Image> wall = render::read_png(dir + "/wall.png");
  Result<render::Image> full = render::read_png(dir + "/full.png");
  ASSERT_TRUE(wall.ok() && full.ok());
  ASSERT_EQ(wall->width, 960);
  ASSERT_EQ(wall->height, 540);
  ASSERT_EQ(full->width, 960);
  // Only pixels on primitive edges may differ (the GL tests bound those precisely).
  long differing = 0;
  for (int y = 0; y < 540; ++y)
    for (int x = 0; x < 960; ++x) differing += render::channel_difference(wall->at(x, y), full->at(x, y)) > 2;
  EXPECT_LT(differing, 960 * 540 / 100);
}

// Saves as a node keeps them (tiles/frames/<tile>.<frame>.png), one colour per frame.
void save_tile(const std::string& dir, const char* tile, int frame, render::Rgba8 colour) {
  ASSERT_TRUE(render::write_png(render::Image(480, 270, colour), dir + "/" + tile + "." + std::to_string(frame) + ".png").ok());
}

TEST(GlNodeCli, StitchingAFramePatternTakesTheNewestFrameEveryTileHas) {
  const std::string dir = temp_dir();
  for (const char* tile : {"r0c0", "r0c1", "r1c0", "r1c1"}) save_tile(dir, tile, 10, {200, 0, 0, 255});
  for (const char* tile : {"r0c0", "r0c1", "r1c0"}) save_tile(dir, tile, 20, {0, 200, 0, 255});  // r1c1 lagged
  const CliRun r = run_cli("stitch " + kExamples + "local-2x2.toml --in '" + dir + "/{tile}.{frame}.png' --out " +
                               dir + "/wall.png",
                           dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");
  Result<render::Image> wall = render::read_png(dir + "/wall.png");
  ASSERT_TRUE(wall.ok());
  EXPECT_EQ(wall->at(100, 100).r, 200);  // frame 10 everywhere
  EXPECT_EQ(wall->at(700, 400).r, 200);
  // No frame common to all: each tile's newest, and a warning naming them.
  std::filesystem::remove(dir + "/r1c1.10.png");
  save_tile(dir, "r1c1", 30, {0, 0, 200, 255});
  const CliRun mixed = run_cli("stitch " + kExamples + "local-2x2.toml --in '" + dir +
                                   "/{tile}.{frame}.png' --out " + dir + "/wall.png",
                               dir);
  ASSERT_EQ(mixed.status, 0) << mixed.err;
  EXPECT_NE(mixed.err.find("warning: no frame was saved by every tile; each tile's newest: r0c0 20, r0c1 20, "
                           "r1c0 20, r1c1 30"),
            std::string::npos)
      << mixed.err;
  const CliRun none = run_cli("stitch " + kExamples + "local-2x2.toml --in '" + dir +
                                  "/{tile}.x{frame}.png' --out " + dir + "/wall.png",
                              dir);
  EXPECT_EQ(none.status, 2);
  EXPECT_NE(none.err.find("no saved frame of tile r0c0"), std::string::npos) << none.err;
  const CliRun one = run_cli("stitch " + kExamples + "local-2x2.toml --in '" + dir + "/r0c0.{frame}.png' --out " +
                                 dir + "/wall.png",
                             dir);
  EXPECT_EQ(one.status, 2);  // one tile's files for every tile
  EXPECT_NE(one.err.find("must contain {tile}"), std::string::npos) << one.err;
  // A zero-padded name is its frame: it used to be read as frame 70 and then
  // opened under a name rebuilt without the zeros.
  for (const char* tile : {"r0c0", "r0c1", "r1c0", "r1c1"})
    std::filesystem::copy_file(dir + "/r0c0.20.png", dir + "/" + tile + ".0070.png",
                               std::filesystem::copy_options::overwrite_existing);
  const CliRun padded = run_cli("stitch " + kExamples + "local-2x2.toml --in '" + dir +
                                    "/{tile}.{frame}.png' --out " + dir + "/wall.png",
                                dir);
  ASSERT_EQ(padded.status, 0) << padded.err;
  EXPECT_EQ(padded.err, "");
  EXPECT_NE(padded.out.find(", frame 70)"), std::string::npos) << padded.out;
}

TEST(GlNodeCli, AnUnknownTileIsOneLineAndExitStatusTwo) {
  const std::string dir = temp_dir();
  const CliRun r = run_cli("render " + kExamples + "local-2x2.toml --tile nope --out " + dir + "/x.png", dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("no tile named 'nope'"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
}

// The model's mtllib colours reach the image: a wall-sized backdrop behind
// the screen, red on the left and blue on the right.
TEST(GlNodeCli, AModelIsDrawnInItsMaterialsColours) {
  const std::string dir = temp_dir();
  std::ofstream(dir + "/backdrop.mtl") << "newmtl red\nKd 1 0 0\nKs 0 0 0\nnewmtl blue\nKd 0 0 1\nKs 0 0 0\n";
  std::ofstream(dir + "/backdrop.obj") << "mtllib backdrop.mtl\n"
                                          "v -4 -1 -1\nv 0 -1 -1\nv 0 4 -1\nv -4 4 -1\nv 4 -1 -1\nv 4 4 -1\n"
                                          "usemtl red\nf 1 2 3 4\nusemtl blue\nf 2 5 6 3\n";
  std::ifstream base(kExamples + "local-2x2.toml");
  std::stringstream text;
  text << base.rdbuf() << "\n[scene]\nmodel = \"backdrop.obj\"\n";
  std::ofstream(dir + "/wall.toml") << text.str();
  const CliRun r = run_cli("render " + dir + "/wall.toml --full --out " + dir + "/full.png", dir);
  ASSERT_EQ(r.status, 0) << r.err;
  Result<render::Image> full = render::read_png(dir + "/full.png");
  ASSERT_TRUE(full.ok());
  const render::Rgba8 left = full->at(240, 270), right = full->at(720, 270);
  EXPECT_GT(left.r, 60);
  EXPECT_GT(left.r, 3 * left.b) << int(left.r) << " " << int(left.g) << " " << int(left.b);
  EXPECT_GT(right.b, 60);
  EXPECT_GT(right.b, 3 * right.r) << int(right.r) << " " << int(right.g) << " " << int(right.b);
}

TEST(GlNodeCli, AnObjWithABadIndexIsRefusedWithFileAndLine) {
  const std::string dir = temp_dir();
  std::ofstream(dir + "/bad.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n";
  std::ifstream base(kExamples + "local-2x2.toml");
  std::stringstream text;
  text << base.rdbuf() << "\n[scene]\nmodel = \"bad.obj\"\n";
  std::ofstream(dir + "/wall.toml") << text.str();
  const CliRun r = run_cli("render " + dir + "/wall.toml --tile r0c0 --out " + dir + "/x.png", dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err.rfind(dir + "/bad.obj:4: error: vertex index 9 is out of range", 0), 0u) << r.err;
}

TEST(GlNodeCli, ANodeWhoseModelIsBadExitsTwoNamingFileAndLine) {
  const std::string dir = temp_dir();
  std::ofstream(dir + "/bad.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n";
  std::ifstream base(kExamples + "local-2x2.toml");
  std::stringstream text;
  text << base.rdbuf() << "\n[scene]\nmodel = \"bad.obj\"\n[render]\nbackend = \"gl\"\n";
  std::ofstream(dir + "/wall.toml") << text.str();
  // The renderer starts beside the connection attempts; no master is needed.
  const CliRun r = run_cli(dir + "/wall.toml --node n0 --connect-timeout 5 --out " + dir + "/out", dir);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("cannot start the renderer: " + dir + "/bad.obj:4: error: vertex index 9 is out of range"),
            std::string::npos)
      << r.err;
}

TEST(NodeCli, AMissingConfigIsExitStatusTwo) {
  const std::string dir = temp_dir();
  EXPECT_EQ(run_cli("render /nonexistent.toml --tile r0c0 --out " + dir + "/x.png", dir).status, 2);
  EXPECT_EQ(run_cli("stitch /nonexistent.toml --out " + dir + "/x.png", dir).status, 2);
  EXPECT_EQ(run_cli("render", dir).status, 2);
}

TEST(NodeCli, BadRenderOptionValuesAreOneLineAndExitStatusTwo) {
  const std::string dir = temp_dir();
  const std::string wall = "render " + kExamples + "local-2x2.toml --tile r0c0";
  // A frame past int64 used to saturate into a valid-looking frame.
  for (const std::string& opts : std::vector<std::string>{" --frame 99999999999999999999 --out " + dir + "/x.png",
                                 " --frame -5 --out " + dir + "/x.png", " --out ''",
                                 " --eye middle --out " + dir + "/x.png"}) {
    const CliRun r = run_cli(wall + opts, dir);
    EXPECT_EQ(r.status, 2) << opts;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << opts << ": " << r.err;
    EXPECT_EQ(r.err.rfind("wallsync-node", 0), 0u) << opts << ": " << r.err;
  }
}

TEST(NodeCli, StitchingMissingTileFilesIsExitStatusTwoNamingTheFile) {
  const std::string dir = temp_dir();
  const CliRun r = run_cli("stitch " + kExamples + "local-2x2.toml --in " + dir + "/{tile}.png --out " + dir + "/w.png", dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find(dir + "/r0c0.png"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace wallsync::node
