#include "node/gl_tile_renderer.h"

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <gtest/gtest.h>
#include <unistd.h>

#include "config/config_loader.h"
#include "render/image.h"
#include "tests/node/temp_dir.h"

namespace wallsync::node {
namespace {

std::string temp_dir() { return testing::temp_dir("wallsync-node"); }

config::Config example(const std::string& name) {
  Result<config::Config> c = config::load_config(std::string(WALLSYNC_SOURCE_DIR) + "/config/examples/" + name);
  if (!c) {
    ADD_FAILURE() << c.error().to_string();
    std::abort();
  }
  return std::move(c).value();
}

TEST(GlTileRenderer, ReportsThePassesOfEveryTileTheNodeDrives) {
  config::Config c = example("one-node-two-tiles.toml");
  c.render.backend = config::RenderBackend::kGl;
  Result<std::unique_ptr<TileRenderer>> r = make_gl_tile_renderer(c, config::NodeId{0}, {temp_dir(), ""});
  ASSERT_TRUE(r.ok()) << r.error().to_string();
  Result<RenderTiming> t = (*r)->render({0, 0.0, glm::dvec3(0.0)});
  ASSERT_TRUE(t.ok()) << t.error().to_string();
  int ambient_r0c0 = 0, ambient_r0c1 = 0;
  double sum = 0.0;
  for (const PassTiming& p : t->passes) {
    ambient_r0c0 += p.name == "ambient" && p.tile == "r0c0";
    ambient_r0c1 += p.name == "ambient" && p.tile == "r0c1";
    sum += p.ms_gpu;
  }
  EXPECT_EQ(ambient_r0c0, 1);
  EXPECT_EQ(ambient_r0c1, 1);
  EXPECT_DOUBLE_EQ(sum, t->ms_gpu);
  EXPECT_GT(t->ms_render, 0.0);
}

// The node's per-pass records file: pass names per (frame, tile).
std::map<std::pair<long, std::string>, std::set<std::string>> read_passes(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "frame,tile,pass,ms_gpu");
  std::map<std::pair<long, std::string>, std::set<std::string>> out;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::string frame, tile, pass;
    std::getline(row, frame, ',');
    std::getline(row, tile, ',');
    std::getline(row, pass, ',');
    out[{std::stol(frame), tile}].insert(pass);
  }
  return out;
}

TEST(GlTileRenderer, RecordsThePassesThatRanPerFrameAndTile) {
  config::Config c = example("one-node-two-tiles.toml");
  const std::string csv = temp_dir() + "/passes/n.csv";
  {
    Result<std::unique_ptr<TileRenderer>> r = make_gl_tile_renderer(c, config::NodeId{0}, {temp_dir(), csv});
    ASSERT_TRUE(r.ok()) << r.error().to_string();
    for (long f = 0; f < 2; ++f) ASSERT_TRUE((*r)->render({f, 0.1 * double(f), glm::dvec3(0.0)}).ok());
  }
  const auto passes = read_passes(csv);
  for (long f = 0; f < 2; ++f) {
    for (const char* tile : {"r0c0", "r0c1"}) {
      ASSERT_TRUE(passes.count({f, tile})) << "frame " << f << " tile " << tile;
      const auto& p = passes.at({f, tile});
      EXPECT_TRUE(p.count("ambient")) << tile;
      EXPECT_TRUE(p.count("shadow_volume.0")) << tile;  // the courtyard's light casts shadows
    }
  }
}

TEST(GlTileRenderer, ALightThatCastsNoShadowsRunsNoVolumePassInTheNodesRecords) {
  config::Config c = example("one-node-two-tiles.toml");
  config::LightConfig light;
  light.casts_shadows = false;
  c.scene.lights = {light};
  const std::string csv = temp_dir() + "/passes/n.csv";
  {
    Result<std::unique_ptr<TileRenderer>> r = make_gl_tile_renderer(c, config::NodeId{0}, {temp_dir(), csv});
    ASSERT_TRUE(r.ok()) << r.error().to_string();
    ASSERT_TRUE((*r)->render({0, 0.0, glm::dvec3(0.0)}).ok());
  }
  const auto passes = read_passes(csv);
  ASSERT_EQ(passes.size(), 2u);
  for (const auto& [key, names] : passes) {
    EXPECT_TRUE(names.count("lit.0")) << key.second;
    for (const std::string& n : names) {
      EXPECT_EQ(n.find("shadow_volume"), std::string::npos) << key.second << ": " << n;
      EXPECT_EQ(n.find("shadow_map"), std::string::npos) << key.second << ": " << n;
    }
  }
}

TEST(GlTileRenderer, RightEyePassesAreNamedAsSuch) {
  config::Config c = example("local-3x2-bezels-stereo.toml");
  Result<std::unique_ptr<TileRenderer>> r = make_gl_tile_renderer(c, config::NodeId{0}, {temp_dir(), ""});
  ASSERT_TRUE(r.ok()) << r.error().to_string();
  Result<RenderTiming> t = (*r)->render({0, 0.0, glm::dvec3(0.0)});
  ASSERT_TRUE(t.ok());
  bool left = false, right = false;
  for (const PassTiming& p : t->passes) {
    left = left || p.name == "ambient";
    right = right || p.name == "ambient.right";
  }
  EXPECT_TRUE(left && right);
}

TEST(GlTileRenderer, SavesTheFrontBufferEveryNthFrame) {
  config::Config c = example("one-node-two-tiles.toml");
  c.render.save_every_frames = 2;
  const std::string dir = temp_dir() + "/tiles";
  Result<std::unique_ptr<GlTileRenderer>> made = GlTileRenderer::create(c, config::NodeId{0}, {dir, ""});
  ASSERT_TRUE(made.ok()) << made.error().to_string();
  GlTileRenderer& r = **made;
  ASSERT_TRUE(r.render({0, 0.0, glm::dvec3(0.0)}).ok());
  r.swap();
  // Handed over, not yet displayed: the save happens at the flip.
  EXPECT_FALSE(std::filesystem::exists(dir + "/r0c1.png"));
  r.display();
  const render::Image frame0 = r.wall_renderer().read_front(1);
  Result<render::Image> saved = render::read_png(dir + "/r0c1.png");
  ASSERT_TRUE(saved.ok()) << saved.error().to_string();
  EXPECT_EQ(saved->rgba, frame0.rgba);
  // Frame 1 is not a multiple of 2: the saved image stays frame 0's.
  ASSERT_TRUE(r.render({1, 3.0, glm::dvec3(0.0)}).ok());
  r.swap();
  r.display();
  ASSERT_NE(r.wall_renderer().read_front(1).rgba, frame0.rgba);
  EXPECT_EQ(render::read_png(dir + "/r0c1.png")->rgba, frame0.rgba);
  ASSERT_TRUE(r.render({2, 6.0, glm::dvec3(0.0)}).ok());
  r.swap();
  r.display();
  EXPECT_EQ(render::read_png(dir + "/r0c1.png")->rgba, r.wall_renderer().read_front(1).rgba);
}

TEST(GlTileRenderer, KeepsTheLastSavesByFrameAndTheNewestAsTheTilesPng) {
  config::Config c = example("one-node-two-tiles.toml");
  c.render.save_every_frames = 1;
  const std::string dir = temp_dir() + "/tiles";
  // An earlier run's saves (and another node's) in the same folder.
  std::filesystem::create_directories(dir + "/frames");
  for (const char* old : {"r0c0.900.png", "r0c1.right.900.png", "other.900.png", "r0c0.notes.png"})
    std::ofstream(dir + "/frames/" + old) << "x";
  Result<std::unique_ptr<GlTileRenderer>> made = GlTileRenderer::create(c, config::NodeId{0}, {dir, ""});
  ASSERT_TRUE(made.ok()) << made.error().to_string();
  GlTileRenderer& r = **made;
  for (std::int64_t f = 0; f < 6; ++f) {
    ASSERT_TRUE(r.render({f, 0.5 * static_cast<double>(f), glm::dvec3(0.0)}).ok());
    r.swap();
    r.display();
  }
  std::set<std::string> kept;
  for (const auto& e : std::filesystem::directory_iterator(dir + "/frames")) kept.insert(e.path().filename());
  std::set<std::string> expected = {"other.900.png", "r0c0.notes.png"};  // not this node's saves
  for (const char* tile : {"r0c0", "r0c1"})
    for (int f = 6 - static_cast<int>(GlTileRenderer::kKeptSaves); f < 6; ++f)
      expected.insert(std::string(tile) + "." + std::to_string(f) + ".png");
  EXPECT_EQ(kept, expected);
  EXPECT_EQ(render::read_png(dir + "/r0c1.png")->rgba, r.wall_renderer().read_front(1).rgba);
  EXPECT_EQ(render::read_png(dir + "/frames/r0c1.5.png")->rgba, r.wall_renderer().read_front(1).rgba);
}

TEST(GlTileRenderer, TheSimulatedRenderCostIsAddedToTheRealWork) {
  config::Config c = example("one-node-two-tiles.toml");
  c.nodes[0].render_ms = 400.0;  // far above what llvmpipe takes for these tiles
  c.nodes[0].render_jitter_ms = 0.0;
  Result<std::unique_ptr<TileRenderer>> r = make_gl_tile_renderer(c, config::NodeId{0}, {temp_dir(), ""});
  ASSERT_TRUE(r.ok()) << r.error().to_string();
  Result<RenderTiming> t = (*r)->render({0, 0.0, glm::dvec3(0.0)});
  ASSERT_TRUE(t.ok()) << t.error().to_string();
  EXPECT_GE(t->ms_render, 400.0);  // a wait until a deadline: never shorter
}

TEST(GlTileRenderer, ABadModelFileIsAnInputErrorNamingIt) {
  config::Config c = example("one-node-two-tiles.toml");
  c.scene.model_path = "/nonexistent/model.obj";
  Result<std::unique_ptr<TileRenderer>> r = make_gl_tile_renderer(c, config::NodeId{0});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidInput);
  EXPECT_EQ(r.error().where.file, "/nonexistent/model.obj");
}

}  // namespace
}  // namespace wallsync::node
