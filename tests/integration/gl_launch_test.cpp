// A GL wall under `wallsync launch`: nodes render with the GL renderer, save
// their front buffers into the run's folder, and the launcher stitches the
// last saved frame into wall.png (issue: tile renderer, "Output").
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>

#include "cluster_harness.h"

namespace wallsync::integration {
namespace {

using namespace std::chrono_literals;

// Width and height from a PNG's IHDR chunk (big-endian, bytes 16..23).
std::pair<std::uint32_t, std::uint32_t> png_size(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char b[24] = {};
  in.read(reinterpret_cast<char*>(b), sizeof b);
  if (in.gcount() != sizeof b || b[1] != 'P' || b[2] != 'N' || b[3] != 'G') return {0, 0};
  auto be = [&](int i) {
    return (std::uint32_t{b[i]} << 24) | (std::uint32_t{b[i + 1]} << 16) |
           (std::uint32_t{b[i + 2]} << 8) | std::uint32_t{b[i + 3]};
  };
  return {be(16), be(20)};
}

TEST(GlLaunchTest, LaunchStitchesTheLastSavedFrameIntoWallPng) {
  TempDir dir("wallsync-gl-launch");
  ClusterSpec spec;
  spec.nodes = default_nodes(2);
  // config_toml() writes 64x36 tiles in a 1 x N grid; GL rendering and saving on top.
  const std::string config = dir.str("cluster.toml");
  std::ofstream(config) << config_toml(spec)
                        << "\n[render]\nbackend = \"gl\"\nsave_every_frames = 10\n";
  const std::string out = dir.str("out");
  ChildProcess launch({wallsync_exe(), "launch", config, "--out", out, "--frames", "40",
                       "--no-progress"},
                      dir.str("launch.log"));
  ASSERT_TRUE(launch.wait_for(120s)) << launch.log();
  ASSERT_EQ(launch.exit_code(), 0) << launch.log();

  EXPECT_TRUE(std::filesystem::exists(out + "/tiles/r0c0.png")) << launch.log();
  EXPECT_TRUE(std::filesystem::exists(out + "/tiles/r0c1.png")) << launch.log();
  // Each GL node keeps its per-pass records beside the run's reports.
  EXPECT_GT(std::filesystem::file_size(out + "/passes/n0.csv"), 30u) << launch.log();
  EXPECT_GT(std::filesystem::file_size(out + "/passes/n1.csv"), 30u) << launch.log();
  const auto tile = png_size(out + "/tiles/r0c0.png");
  const auto wall = png_size(out + "/wall.png");
  ASSERT_GT(tile.first, 0u) << launch.log();
  // Two tiles side by side with no bezel: twice as wide, as tall.
  EXPECT_EQ(wall.first, 2 * tile.first) << launch.log();
  EXPECT_EQ(wall.second, tile.second);
}

TEST(GlLaunchTest, AStereoWallAlsoEndsWithTheRightEyeStitched) {
  TempDir dir("wallsync-gl-stereo");
  ClusterSpec spec;
  spec.nodes = default_nodes(2);
  std::string text = config_toml(spec);
  const std::string display = "\n[display]\n";
  ASSERT_NE(text.find(display), std::string::npos);
  text.insert(text.find(display) + display.size(), "stereo = \"quad\"\n");
  const std::string config = dir.str("cluster.toml");
  std::ofstream(config) << text << "\n[render]\nbackend = \"gl\"\nsave_every_frames = 10\n";
  const std::string out = dir.str("out");
  ChildProcess launch({wallsync_exe(), "launch", config, "--out", out, "--frames", "20", "--no-progress"},
                      dir.str("launch.log"));
  ASSERT_TRUE(launch.wait_for(120s)) << launch.log();
  ASSERT_EQ(launch.exit_code(), 0) << launch.log();
  const auto left = png_size(out + "/wall.png");
  const auto right = png_size(out + "/wall.right.png");
  ASSERT_GT(left.first, 0u) << launch.log();
  EXPECT_EQ(right, left) << launch.log();
  EXPECT_NE(launch.log().find("wall: " + out + "/wall.right.png"), std::string::npos) << launch.log();
}

// Every node refuses the model: the launcher says why, node by node, and
// exits 2 as for any bad input.
TEST(GlLaunchTest, ABadModelIsNamedWithFileAndLineForEachNodeAndTheLaunchExitsTwo) {
  TempDir dir("wallsync-gl-bad-model");
  ClusterSpec spec;
  spec.nodes = default_nodes(2);
  std::ofstream(dir.str("bad.obj")) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n";
  const std::string config = dir.str("cluster.toml");
  std::ofstream(config)
      << config_toml(spec)
      << "\n[scene]\nmodel = \"bad.obj\"\n[render]\nbackend = \"gl\"\nsave_every_frames = 5\n";
  ChildProcess launch({wallsync_exe(), "launch", config, "--out", dir.str("out"), "--frames", "20", "--no-progress"},
                      dir.str("launch.log"));
  ASSERT_TRUE(launch.wait_for(60s)) << launch.log();
  EXPECT_EQ(launch.exit_code(), 2) << launch.log();
  for (const char* node : {"n0", "n1"}) {
    const std::string said = "launch: node '" + std::string(node) + "' (pid ";
    const std::size_t at = launch.log().find(said);
    ASSERT_NE(at, std::string::npos) << launch.log();
    const std::string line = launch.log().substr(at, launch.log().find('\n', at) - at);
    EXPECT_NE(line.find("exited with status 2: cannot start the renderer: " + dir.str("bad.obj") +
                        ":4: error: vertex index 9 is out of range"),
              std::string::npos)
        << line;
  }
  // Nothing was presented, so nothing saved: no stitching and no error about it.
  EXPECT_EQ(launch.log().find("stitch"), std::string::npos) << launch.log();
  EXPECT_EQ(launch.log().find("no saved frame"), std::string::npos) << launch.log();
}

}  // namespace
}  // namespace wallsync::integration
