// Config loading: a valid file fills every section; every kind of bad input
// is one error line naming file:line:col, what is wrong and what was expected.
#include "config/config_loader.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "tests/config/config_loader_test_util.h"

namespace wallsync::config {
namespace {

using testing_util::error_of;
using testing_util::kBase;
using testing_util::replace_line;

TEST(ConfigLoaderTest, MinimalConfigLoadsWithDefaults) {
  const Result<Config> cfg = parse_config(kBase, "t.toml");
  ASSERT_TRUE(cfg.ok()) << cfg.error().to_string();
  EXPECT_EQ(cfg->source_path, "t.toml");
  EXPECT_EQ(cfg->cluster.name, "t");
  EXPECT_EQ(cfg->cluster.master_port, 7400);
  EXPECT_EQ(cfg->display.width_px, 480u);
  EXPECT_EQ(cfg->display.height_px, 270u);
  EXPECT_TRUE(cfg->wall.is_grid);
  ASSERT_EQ(cfg->wall.tiles.size(), 2u);
  EXPECT_EQ(cfg->wall.tiles[1].name, "r0c1");
  ASSERT_EQ(cfg->nodes.size(), 2u);
  ASSERT_EQ(cfg->nodes[1].tiles.size(), 1u);
  EXPECT_EQ(cfg->nodes[1].tiles[0], TileId{1});
  EXPECT_EQ(cfg->nodes[0].where.line, 13);
  EXPECT_TRUE(cfg->sync.swaplock);
  EXPECT_EQ(cfg->sync.late_policy, LatePolicy::kDrop);
  EXPECT_EQ(cfg->render.backend, RenderBackend::kNull);
}

TEST(ConfigLoaderTest, EverySectionIsRead) {
  const std::string text = std::string(kBase) + R"(
[viewer]
eye_m = [0.5, 1.7, 3.0]
right = [2.0, 0.0, 0.0]
near_m = 0.1
far_m = 50.0

[sync]
swaplock = false
genlock = false
barrier_timeout_ms = 40
late_policy = "stop"
swap_margin_us = 1500
swap_poll_us = 300
keep_cpus_awake = true
clock_sync_interval_ms = 100
genlock_max_slew_ppm = 500.0

[scene]
model = "models/room.obj"
scale = 2.5
mirror_depth = 3

[[scene.light]]
kind = "directional"
direction = [0.0, 0.0, -4.0]
color = [0.5, 0.5, 1.0]
intensity = 2.0
casts_shadows = false

[[scene.mirror]]
center_m = [1.0, 1.0, -1.0]
normal = [0.0, 0.0, 2.0]
up = [0.0, 1.0, 0.0]
size_m = [2.0, 1.0]

[render]
backend = "gl"
context = "window"
save_every_frames = 10

[report]
out_dir = "out/x"
flush_interval_ms = 250

[simulation]
link_latency_us = 80.0
link_jitter_us = 5.0
spike_probability = 0.01
spike_ms = 3.0
seed = 42

[[simulation.fault]]
kind = "stall"
node = "b"
at_s = 2.0
duration_s = 0.5
)";
  const Result<Config> cfg = parse_config(text, "configs/t.toml");
  ASSERT_TRUE(cfg.ok()) << cfg.error().to_string();
  EXPECT_EQ(cfg->viewer.eye_m, glm::dvec3(0.5, 1.7, 3.0));
  EXPECT_EQ(cfg->viewer.right, glm::dvec3(1.0, 0.0, 0.0));  // normalised
  EXPECT_FALSE(cfg->sync.genlock);
  EXPECT_EQ(cfg->sync.late_policy, LatePolicy::kStop);
  EXPECT_EQ(cfg->sync.swap_margin_us, 1500);
  EXPECT_EQ(cfg->sync.swap_poll_us, 300);
  EXPECT_TRUE(cfg->sync.keep_cpus_awake);
  EXPECT_EQ(cfg->scene.model_path, "configs/models/room.obj");  // relative to the config
  EXPECT_EQ(cfg->scene.mirror_depth, 3);
  ASSERT_EQ(cfg->scene.lights.size(), 1u);
  EXPECT_EQ(cfg->scene.lights[0].kind, LightKind::kDirectional);
  EXPECT_EQ(cfg->scene.lights[0].direction, glm::dvec3(0.0, 0.0, -1.0));
  EXPECT_FALSE(cfg->scene.lights[0].casts_shadows);
  ASSERT_EQ(cfg->scene.mirrors.size(), 1u);
  EXPECT_EQ(cfg->scene.mirrors[0].width_m, 2.0);
  EXPECT_EQ(cfg->render.context, ContextKind::kWindow);
  EXPECT_EQ(cfg->report.flush_interval_ms, 250);
  EXPECT_EQ(cfg->simulation.seed, 42u);
  ASSERT_EQ(cfg->simulation.faults.size(), 1u);
  EXPECT_EQ(cfg->simulation.faults[0].kind, FaultKind::kStall);
  EXPECT_EQ(cfg->simulation.faults[0].node, NodeId{1});
}

// kBase with two explicit tiles for its grid; the second at `canvas_px`.
std::string two_explicit_tiles(const std::string& canvas_px) {
  return replace_line(replace_line(kBase, 9, ""), 10, R"(
[[wall.tile]]
name = "r0c0"
lower_left = [-1.0, 0.0, -1.0]
lower_right = [1.0, 0.0, -1.0]
upper_left = [-1.0, 2.0, -1.0]

[[wall.tile]]
name = "r0c1"
lower_left = [1.0, 0.0, -1.0]
lower_right = [1.0, 0.0, 1.0]
upper_left = [1.0, 2.0, -1.0]
canvas_px = )" + canvas_px);
}

TEST(ConfigLoaderTest, ExplicitTilesKeepTheirCornersAndCanvasPlaces) {
  const std::string text = two_explicit_tiles("[480, 10]");
  const Result<Config> cfg = parse_config(text, "t.toml");
  ASSERT_TRUE(cfg.ok()) << cfg.error().to_string();
  EXPECT_FALSE(cfg->wall.is_grid);
  ASSERT_EQ(cfg->wall.tiles.size(), 2u);
  EXPECT_EQ(cfg->wall.tiles[1].pb, glm::dvec3(1.0, 0.0, 1.0));
  EXPECT_EQ(cfg->wall.tiles[1].canvas_y_px, 10);
  EXPECT_EQ(cfg->wall.tiles[0].row, -1);
}

TEST(ConfigLoaderTest, AnExplicitTileReachingPastTheCanvasLimitIsRefusedAtItsCanvasPx) {
  // Each coordinate was checked alone: a tile at the limit made a wider canvas.
  const std::string text = two_explicit_tiles("[4194304, 0]");
  const Result<Config> cfg = parse_config(text, "t.toml");
  ASSERT_FALSE(cfg.ok());
  EXPECT_EQ(cfg.error().where.line, 22);  // the second tile's canvas_px
  EXPECT_NE(cfg.error().message.find("wall.tile[1].canvas_px puts the tile's far corner at (4194"),
            std::string::npos)
      << cfg.error().to_string();
  EXPECT_NE(cfg.error().message.find("expected the canvas at most 4194304 px per side"),
            std::string::npos);
}

TEST(ConfigLoaderTest, EveryExampleConfigLoads) {
  for (const char* name : {"local-2x2.toml", "local-3x2-bezels-stereo.toml", "cave-3wall.toml",
                           "one-node-two-tiles.toml"}) {
    const Result<Config> cfg =
        load_config(std::string(WALLSYNC_SOURCE_DIR) + "/config/examples/" + name);
    EXPECT_TRUE(cfg.ok()) << name << ": " << cfg.error().to_string();
  }
}

TEST(ConfigLoaderTest, FullExampleInTheReferenceLoads) {
  // The README's first ```toml block (the config reference's full example) sets every key.
  std::ifstream in(std::string(WALLSYNC_SOURCE_DIR) + "/README.md");
  std::ostringstream doc;
  doc << in.rdbuf();
  const std::string text = doc.str();
  const std::size_t begin = text.find("```toml\n");
  ASSERT_NE(begin, std::string::npos);
  const std::size_t end = text.find("```\n", begin + 8);
  ASSERT_NE(end, std::string::npos);
  const Result<Config> cfg = parse_config(text.substr(begin + 8, end - begin - 8), "README.md");
  ASSERT_TRUE(cfg.ok()) << cfg.error().to_string();
  EXPECT_EQ(cfg->cluster.token, "change-me-to-a-long-random-string");
  EXPECT_EQ(cfg->nodes.size(), 2u);
  EXPECT_EQ(cfg->simulation.faults.size(), 2u);
  EXPECT_EQ(cfg->simulation.faults[1].kind, FaultKind::kClockStep);
}

// --- bytes that are not a config ---

TEST(ConfigLoaderTest, EmptyFileIsAnErrorAtTheStart) {
  EXPECT_EQ(error_of(""), "t.toml:1:1: error: the file is empty, expected a TOML cluster config");
  EXPECT_EQ(error_of(" \n\t\n"),
            "t.toml:1:1: error: the file is empty, expected a TOML cluster config");
}

TEST(ConfigLoaderTest, NulByteIsReportedWhereItIs) {
  EXPECT_EQ(error_of(std::string("[cluster]\nna\0me = 1\n", 19)),
            "t.toml:2:3: error: the file contains a NUL byte (binary data?), expected UTF-8 text");
}

TEST(ConfigLoaderTest, InvalidUtf8IsReportedWhereItIs) {
  EXPECT_EQ(error_of("[cluster]\nname = \"\xc3\xa9t\xff\"\n"),
            "t.toml:2:11: error: invalid UTF-8 byte 0xff, expected UTF-8 text");
  // An overlong encoding of '/' is not UTF-8 either.
  EXPECT_EQ(error_of("# \xc0\xaf\n"),
            "t.toml:1:3: error: invalid UTF-8 byte 0xc0, expected UTF-8 text");
}

TEST(ConfigLoaderTest, BinaryFileIsNotText) {
  const std::string png("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16);
  EXPECT_EQ(error_of(png), "t.toml:1:1: error: invalid UTF-8 byte 0x89, expected UTF-8 text");
}

std::string dotted(int parts) {
  std::string key = "a";
  for (int i = 1; i < parts; ++i) key += ".a";
  return key;
}

// 35,000 levels of `a.a.….b = 1` or `[a.a.….b]` overflowed toml++'s stack (SIGSEGV).
TEST(ConfigLoaderTest, KeysNestedDeeperThanTheLimitAreRefusedWhereTheyPassIt) {
  const auto at = [](int column) {
    return "t.toml:1:" + std::to_string(column) +
           ": error: a key or table header of more than 64 dotted parts, expected at most 64";
  };
  // The 64th dot of "a.a.…" is at column 128.
  EXPECT_EQ(error_of(dotted(40000) + " = 1\n" + kBase), at(128));
  EXPECT_EQ(error_of("[" + dotted(40000) + "]\n" + kBase), at(129));
  EXPECT_EQ(error_of("[[" + dotted(65) + "]]\n" + kBase), at(130));
  EXPECT_EQ(error_of("x = { y = 1, " + dotted(65) + " = 2 }\n" + kBase), at(141));
  // At the limit the key reaches toml++ and the loader, which names it.
  EXPECT_NE(error_of(dotted(64) + " = 1\n" + kBase).find("unknown key 'a'"), std::string::npos);
}

// A 100,000-character name was echoed whole: one line, but of 100 KB.
TEST(ConfigLoaderTest, AMessageMadeLongByAValueKeepsItsStartAndEnd) {
  const std::string e =
      error_of(replace_line(kBase, 2, "name = \"" + std::string(100000, 'x') + "\""));
  EXPECT_LT(e.size(), 600u);
  EXPECT_EQ(e.rfind("t.toml:2:8: error: cluster.name = \"xxx", 0), 0u) << e;
  EXPECT_NE(e.find("bytes left out)"), std::string::npos) << e;
  EXPECT_NE(e.find("xxx\" is not a valid name, expected 1-64 of letters"), std::string::npos) << e;
}

TEST(ConfigLoaderTest, DotsInValuesStringsCommentsAndQuotedKeysAreNoKeyDepth) {
  const std::string many_dots(200, '.');
  const std::string text = replace_line(kBase, 3, "\"" + many_dots + "\" = 1 # " + many_dots);
  EXPECT_NE(error_of(text).find("t.toml:3:1: error: unknown key 'cluster....."), std::string::npos)
      << error_of(text);
  std::string floats = "eye = [";
  for (int i = 0; i < 100; ++i) floats += "1.5, ";
  floats += "\n  2.5]";
  const std::string multi = "s = \"\"\"\n" + many_dots + " = [\n\"\"\"\nt =  + many_dots + ";
  for (const std::string& value : {floats, multi}) {
    // Still scanned after the value: the deep key on the next line is found.
    const std::string e = error_of(value + "\n" + dotted(65) + " = 1\n" + kBase);
    EXPECT_NE(e.find("more than 64 dotted parts"), std::string::npos) << value << ": " << e;
  }
}

TEST(ConfigLoaderTest, SyntaxErrorUsesTheParserPosition) {
  EXPECT_EQ(error_of(replace_line(kBase, 5, "refresh_hz = = 60")),
            "t.toml:5:14: error: invalid TOML: Error while parsing value: could not determine "
            "value type, expected valid TOML");
  EXPECT_EQ(error_of(replace_line(kBase, 4, "[display")),
            "t.toml:4:9: error: invalid TOML: Error while parsing table header: expected ']', "
            "saw '\\n'");
}

TEST(ConfigLoaderTest, DuplicateKeyIsASyntaxError) {
  EXPECT_EQ(error_of(replace_line(kBase, 3, "name = \"u\"")),
            "t.toml:3:8: error: invalid TOML: Error while parsing key-value pair: cannot "
            "redefine existing string 'name', expected valid TOML");
}

TEST(ConfigLoaderTest, NonexistentFileNamesThePath) {
  const Result<Config> cfg = load_config("/nonexistent/wall.toml");
  ASSERT_FALSE(cfg.ok());
  EXPECT_EQ(cfg.error().to_string(),
            "/nonexistent/wall.toml: error: cannot open config: No such file or directory, "
            "expected a readable TOML file");
}

TEST(ConfigLoaderTest, AFileNameWithANewlineStaysOnOneLine) {
  const Result<Config> cfg = load_config("/nonexistent/a\nb.toml");
  ASSERT_FALSE(cfg.ok());
  EXPECT_EQ(cfg.error().to_string(),
            "/nonexistent/a\\x0ab.toml: error: cannot open config: No such file or directory, "
            "expected a readable TOML file");
}

TEST(ConfigLoaderTest, DirectoryIsNotAConfigFile) {
  const Result<Config> cfg = load_config("/");
  ASSERT_FALSE(cfg.ok());
  EXPECT_EQ(cfg.error().to_string(), "/: error: is a directory, expected a TOML config file");
}

TEST(ConfigLoaderTest, AFifoNobodyWritesToIsAnEmptyFileNotAHang) {
  // Opening it used to block for ever.
  const std::string path =
      testing::TempDir() + "wallsync_fifo_" + std::to_string(getpid()) + ".toml";
  ASSERT_EQ(mkfifo(path.c_str(), 0600), 0);
  const Result<Config> cfg = load_config(path);
  ASSERT_FALSE(cfg.ok());
  EXPECT_EQ(cfg.error().to_string(),
            path + ":1:1: error: the file is empty, expected a TOML cluster config");
  std::remove(path.c_str());
}

TEST(ConfigLoaderTest, APipeWithAWriterIsRead) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const std::string text = kBase;
  std::thread writer([&] {
    std::size_t done = 0;
    while (done < text.size()) {
      const ssize_t n = write(fds[1], text.data() + done, text.size() - done);
      if (n <= 0) break;
      done += static_cast<std::size_t>(n);
    }
    close(fds[1]);
  });
  const Result<Config> cfg = load_config("/dev/fd/" + std::to_string(fds[0]));
  writer.join();
  close(fds[0]);
  EXPECT_TRUE(cfg.ok()) << cfg.error().to_string();
}

TEST(ConfigLoaderTest, LoadConfigReportsLocationsWithThePath) {
  const std::string path = testing::TempDir() + "/wallsync_bad_refresh.toml";
  std::ofstream(path) << replace_line(kBase, 5, "refresh_hz = 0");
  const Result<Config> cfg = load_config(path);
  ASSERT_FALSE(cfg.ok());
  EXPECT_EQ(cfg.error().to_string(),
            path +
                ":5:14: error: display.refresh_hz = 0 is out of range, expected a number in "
                "[0.1, 1000] Hz");
  std::remove(path.c_str());
}

// --- missing keys and wrong types ---

TEST(ConfigLoaderTest, MissingKeyIsReportedAtItsTable) {
  EXPECT_EQ(error_of(replace_line(kBase, 5, "")),
            "t.toml:4:1: error: missing required key 'display.refresh_hz', expected a number in "
            "[0.1, 1000] Hz");
  EXPECT_EQ(error_of(replace_line(kBase, 2, "")),
            "t.toml:1:1: error: missing required key 'cluster.name', expected a non-empty string");
  EXPECT_EQ(error_of(replace_line(kBase, 14, "")),
            "t.toml:12:1: error: missing required key 'node[0].tiles', expected an array of "
            "strings");
}

TEST(ConfigLoaderTest, MissingSectionIsReportedAtTheStart) {
  EXPECT_EQ(error_of(replace_line(replace_line(replace_line(kBase, 8, ""), 9, ""), 10, "")),
            "t.toml:1:1: error: missing required key 'wall', expected a table");
  EXPECT_EQ(error_of("# a comment only\n"),
            "t.toml:1:1: error: missing required key 'cluster', expected a table");
}

TEST(ConfigLoaderTest, GridWallNeedsRowsAndColumns) {
  EXPECT_EQ(error_of(replace_line(kBase, 10, "")),
            "t.toml:8:1: error: missing required key 'wall.columns', expected an integer in "
            "[1, 256]");
}

TEST(ConfigLoaderTest, WrongTypeNamesBothTypes) {
  EXPECT_EQ(error_of(replace_line(kBase, 5, "refresh_hz = \"60\"")),
            "t.toml:5:14: error: display.refresh_hz has type string, expected a number in "
            "[0.1, 1000] Hz");
  EXPECT_EQ(error_of(replace_line(kBase, 9, "rows = 1.0")),
            "t.toml:9:8: error: wall.rows has type float, expected an integer in [1, 256]");
  EXPECT_EQ(error_of(replace_line(kBase, 14, "tiles = \"r0c0\"")),
            "t.toml:14:9: error: node[0].tiles has type string, expected an array of strings");
  EXPECT_EQ(error_of(replace_line(kBase, 14, "tiles = [\"r0c0\", 3]")),
            "t.toml:14:18: error: node[0].tiles[1] has type integer, expected a string");
  EXPECT_EQ(error_of(replace_line(kBase, 1, "cluster = 1")),
            "t.toml:1:11: error: cluster has type integer, expected a table");
}

TEST(ConfigLoaderTest, ArrayOfWrongLengthIsAnError) {
  EXPECT_EQ(error_of(replace_line(kBase, 6, "resolution = [480]")),
            "t.toml:6:14: error: display.resolution has 1 elements, expected [a, b], each an "
            "integer in [1, 16384] px");
}

TEST(ConfigLoaderTest, UnknownChoiceListsTheChoices) {
  EXPECT_EQ(error_of(replace_line(kBase, 6, "resolution = [480, 270]\nstereo = \"quads\"")),
            "t.toml:7:10: error: display.stereo = \"quads\" is not a known value (did you mean "
            "'quad'?), expected one of \"mono\", \"quad\"");
}

// --- values out of range ---

TEST(ConfigLoaderTest, RefreshRateMustBePositiveAndSane) {
  const std::pair<const char*, const char*> cases[] = {
      {"0", "0"}, {"-60.0", "-60"}, {"1000.5", "1000.5"}, {"1e9", "1000000000"}};
  for (const auto& [written, shown] : cases) {
    EXPECT_EQ(error_of(replace_line(kBase, 5, std::string("refresh_hz = ") + written)),
              std::string("t.toml:5:14: error: display.refresh_hz = ") + shown +
                  " is out of range, expected a number in [0.1, 1000] Hz")
        << written;
  }
}

TEST(ConfigLoaderTest, NanAndInfinityAreNotNumbers) {
  EXPECT_EQ(error_of(replace_line(kBase, 5, "refresh_hz = nan")),
            "t.toml:5:14: error: display.refresh_hz = nan is not a finite number, expected a "
            "number in [0.1, 1000] Hz");
  EXPECT_EQ(error_of(replace_line(kBase, 5, "refresh_hz = -inf")),
            "t.toml:5:14: error: display.refresh_hz = -inf is not a finite number, expected a "
            "number in [0.1, 1000] Hz");
  EXPECT_EQ(error_of(std::string(kBase) + "[viewer]\neye_m = [0.0, inf, 2.0]\n"),
            "t.toml:20:15: error: viewer.eye_m[1] = inf is not a finite number, expected a "
            "number in [-1000000, 1000000] m");
}

TEST(ConfigLoaderTest, ResolutionMustBeOneTo16384Pixels) {
  EXPECT_EQ(error_of(replace_line(kBase, 6, "resolution = [0, 270]")),
            "t.toml:6:15: error: display.resolution[0] = 0 is out of range, expected an integer "
            "in [1, 16384] px");
  EXPECT_EQ(error_of(replace_line(kBase, 6, "resolution = [480, 16385]")),
            "t.toml:6:20: error: display.resolution[1] = 16385 is out of range, expected an "
            "integer in [1, 16384] px");
}

TEST(ConfigLoaderTest, PortMustBeOneTo65535) {
  EXPECT_EQ(error_of(replace_line(kBase, 2, "name = \"t\"\nmaster_port = 0")),
            "t.toml:3:15: error: cluster.master_port = 0 is out of range, expected an integer in "
            "[1, 65535]");
  EXPECT_EQ(error_of(replace_line(kBase, 2, "name = \"t\"\nmaster_port = 65536")),
            "t.toml:3:15: error: cluster.master_port = 65536 is out of range, expected an "
            "integer in [1, 65535]");
}

TEST(ConfigLoaderTest, AbsurdGridIsOutOfRange) {
  EXPECT_EQ(error_of(replace_line(kBase, 9, "rows = 100000")),
            "t.toml:9:8: error: wall.rows = 100000 is out of range, expected an integer in "
            "[1, 256]");
  EXPECT_EQ(error_of(replace_line(kBase, 10, "columns = 2\ntile_size_m = [0.0, 1.0]")),
            "t.toml:11:16: error: wall.tile_size_m[0] = 0 is out of range, expected a number in "
            "[1e-06, 10000] m");
}

TEST(ConfigLoaderTest, FarPlaneMustLieBeyondNearPlane) {
  EXPECT_EQ(error_of(std::string(kBase) + "[viewer]\nnear_m = 2.0\nfar_m = 1.0\n"),
            "t.toml:21:9: error: viewer.far_m = 1 is not beyond viewer.near_m = 2, expected "
            "far_m > near_m");
}

}  // namespace
}  // namespace wallsync::config
