// Config rules beyond one value: unknown keys at every level, nodes and
// tiles, geometry and security; each error with its exact location.
#include <cstdio>
#include <fstream>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "config/config_loader.h"
#include "tests/config/config_loader_test_util.h"

namespace wallsync::config {
namespace {

using testing_util::error_of;
using testing_util::kBase;
using testing_util::replace_line;

// --- unknown keys, at every level ---

TEST(ConfigLoaderTest, UnknownTopLevelKeySuggestsTheSection) {
  EXPECT_EQ(error_of(replace_line(kBase, 4, "[dispaly]")),
            "t.toml:4:2: error: unknown key 'dispaly' (did you mean 'display'?), expected one of "
            "cluster, display, wall, viewer, sync, node, scene, render, report, simulation");
}

TEST(ConfigLoaderTest, UnknownKeyInATableSuggestsTheKey) {
  EXPECT_EQ(error_of(replace_line(kBase, 5, "refrsh_hz = 60")),
            "t.toml:5:1: error: unknown key 'display.refrsh_hz' (did you mean 'refresh_hz'?), "
            "expected one of refresh_hz, resolution, stereo, eye_separation_m");
}

TEST(ConfigLoaderTest, UnknownKeyWithoutNearMatchHasNoSuggestion) {
  EXPECT_EQ(error_of(replace_line(kBase, 2, "name = \"t\"\nflavour = 1")),
            "t.toml:3:1: error: unknown key 'cluster.flavour', expected one of name, "
            "master_host, master_port, token, launch_command, handshake_timeout_ms");
}

TEST(ConfigLoaderTest, UnknownKeyInAnArrayOfTablesNamesTheEntry) {
  EXPECT_EQ(error_of(replace_line(kBase, 17, "name = \"b\"\nrender_jiter_ms = 1.0")),
            "t.toml:18:1: error: unknown key 'node[1].render_jiter_ms' (did you mean "
            "'render_jitter_ms'?), expected one of name, host, tiles, clock_offset_ms, "
            "clock_drift_ppm, display_drift_ppm, display_phase_ms, render_ms, render_jitter_ms");
}

TEST(ConfigLoaderTest, UnknownKeyInNestedTablesIsFound) {
  EXPECT_EQ(error_of(std::string(kBase) + "[scene]\n[[scene.light]]\nkind = \"point\"\n"
                                          "colour = [1.0, 1.0, 1.0]\n"),
            "t.toml:22:1: error: unknown key 'scene.light[0].colour' (did you mean 'color'?), "
            "expected one of kind, position_m, direction, color, intensity, casts_shadows");
  EXPECT_EQ(error_of(std::string(kBase) + "[[simulation.fault]]\nkind = \"crash\"\nnode = \"a\"\n"
                                          "at_s = 1.0\nat_ms = 5\n"),
            "t.toml:23:1: error: unknown key 'simulation.fault[0].at_ms' (did you mean 'at_s'?), "
            "expected one of kind, node, at_s, duration_s, step_ms");
  EXPECT_EQ(error_of(replace_line(replace_line(kBase, 9, ""), 10,
                                  "[[wall.tile]]\nname = \"x\"\nlower_lef = [0.0, 0.0, 0.0]")),
            "t.toml:12:1: error: unknown key 'wall.tile[0].lower_lef' (did you mean "
            "'lower_left'?), expected one of name, lower_left, lower_right, upper_left, "
            "canvas_px, window_px, monitor");
}

TEST(ConfigLoaderTest, UnknownKeyIsFoundInEveryTable) {
  // Each appended section starts at line 20 and holds the unknown key on line 21.
  const std::pair<const char*, const char*> sections[] = {
      {"[viewer]", "viewer"},         {"[sync]", "sync"},
      {"[scene]", "scene"},           {"[[scene.mirror]]", "scene.mirror[0]"},
      {"[render]", "render"},         {"[report]", "report"},
      {"[simulation]", "simulation"},
  };
  for (const auto& [header, path] : sections) {
    const std::string message = error_of(std::string(kBase) + "\n" + header + "\nbogus_key = 1\n");
    const std::string prefix =
        std::string("t.toml:21:1: error: unknown key '") + path + ".bogus_key', expected one of ";
    EXPECT_EQ(message.rfind(prefix, 0), 0u) << message;
  }
  const std::string wall = error_of(replace_line(kBase, 10, "columns = 2\nbogus_key = 1"));
  EXPECT_EQ(wall.rfind("t.toml:11:1: error: unknown key 'wall.bogus_key', expected one of ", 0), 0u)
      << wall;
}

// --- nodes and tiles ---

TEST(ConfigLoaderTest, DuplicateNodeNameIsAnError) {
  EXPECT_EQ(error_of(replace_line(kBase, 17, "name = \"a\"")),
            "t.toml:17:8: error: node name 'a' is already used by node[0] at line 13, expected "
            "unique node names");
}

TEST(ConfigLoaderTest, TileOnTwoNodesIsAnError) {
  EXPECT_EQ(error_of(replace_line(kBase, 18, "tiles = [\"r0c1\", \"r0c0\"]")),
            "t.toml:18:18: error: tile 'r0c0' is already driven by node 'a', expected each tile "
            "on exactly one node");
}

TEST(ConfigLoaderTest, TileOnNoNodeIsAnError) {
  EXPECT_EQ(error_of(replace_line(kBase, 10, "columns = 3")),
            "t.toml:8:1: error: tile 'r0c2' is not driven by any node, expected it in the tiles "
            "of a [[node]]");
}

TEST(ConfigLoaderTest, TileOutsideTheWallIsAnError) {
  EXPECT_EQ(error_of(replace_line(kBase, 18, "tiles = [\"r1c1\"]")),
            "t.toml:18:10: error: node[1].tiles names 'r1c1', which is not a tile of the wall "
            "(did you mean 'r0c1'?), expected one of r0c0, r0c1");
}

TEST(ConfigLoaderTest, NodeWithNoTilesIsAnError) {
  EXPECT_EQ(error_of(replace_line(kBase, 18, "tiles = []")),
            "t.toml:18:9: error: node[1].tiles is empty, expected at least one tile name");
}

TEST(ConfigLoaderTest, NodeNameMustBeUsableInFilesAndCommands) {
  EXPECT_EQ(error_of(replace_line(kBase, 17, "name = \"b; rm -rf /\"")),
            "t.toml:17:8: error: node[1].name = \"b; rm -rf /\" is not a valid name, expected "
            "1-64 of letters, digits, _ . -");
}

TEST(ConfigLoaderTest, FaultMustNameANode) {
  EXPECT_EQ(error_of(std::string(kBase) +
                     "[[simulation.fault]]\nkind = \"crash\"\nnode = \"zz\"\nat_s = 1.0\n"),
            "t.toml:21:8: error: simulation.fault[0].node = \"zz\" is not a node, expected the "
            "name of a [[node]]");
}

TEST(ConfigLoaderTest, StallFaultNeedsADuration) {
  EXPECT_EQ(error_of(std::string(kBase) +
                     "[[simulation.fault]]\nkind = \"stall\"\nnode = \"a\"\nat_s = 1.0\n"),
            "t.toml:19:1: error: missing required key 'simulation.fault[0].duration_s', expected "
            "a number in (0, 10000000] s");
}

// --- geometry and security rules ---

TEST(ConfigLoaderTest, CollinearCornersAreAnError) {
  EXPECT_EQ(error_of(replace_line(replace_line(kBase, 9, ""), 10, R"([[wall.tile]]
name = "r0c0"
lower_left = [0.0, 0.0, 0.0]
lower_right = [1.0, 0.0, 0.0]
upper_left = [2.0, 0.0, 0.0])")),
            "t.toml:12:14: error: wall.tile[0] corners are collinear or coincide, expected "
            "lower_left, lower_right and upper_left spanning a screen");
}

TEST(ConfigLoaderTest, GridKeysAndExplicitTilesDoNotMix) {
  EXPECT_EQ(error_of(replace_line(kBase, 10, "[[wall.tile]]\nname = \"x\"")),
            "t.toml:9:8: error: wall.rows is a grid key but the wall lists [[wall.tile]] "
            "corners, expected either the grid keys or explicit tiles");
}

TEST(ConfigLoaderTest, EyeBehindTheWallIsAnError) {
  EXPECT_EQ(error_of(std::string(kBase) + "[viewer]\neye_m = [0.0, 1.5, -2.0]\n"),
            "t.toml:20:9: error: viewer.eye_m is behind or in the plane of tile 'r0c0' (-2 m "
            "from it), expected every eye in front of every tile");
}

TEST(ConfigLoaderTest, AStereoEyeBehindTheWallIsNamedAsThatEye) {
  // The eyes lie along viewer.right: turned towards the wall, the left one is behind it.
  const std::string text =
      replace_line(kBase, 6, "resolution = [480, 270]\nstereo = \"quad\"\neye_separation_m = 0.5") +
      "[viewer]\neye_m = [0.0, 1.5, 0.1]\nright = [0.6, 0.0, 0.8]\n";
  const std::string e = error_of(text);
  EXPECT_NE(
      e.find("error: the left eye (viewer.eye_m less half the eye separation) is behind or in the "
             "plane of tile 'r0c0'"),
      std::string::npos)
      << e;
}

TEST(ConfigLoaderTest, NetworkMasterWithoutTokenIsRefused) {
  EXPECT_EQ(error_of(replace_line(kBase, 2, "name = \"t\"\nmaster_host = \"10.0.0.5\"")),
            "t.toml:3:15: error: cluster.master_host = \"10.0.0.5\" is reachable from the network "
            "but cluster.token is empty, expected a token (or a loopback master_host)");
  EXPECT_TRUE(
      parse_config(
          replace_line(kBase, 2, "name = \"t\"\nmaster_host = \"10.0.0.5\"\ntoken = \"s3cret\""),
          "t.toml")
          .ok());
  EXPECT_TRUE(
      parse_config(replace_line(kBase, 2, "name = \"t\"\nmaster_host = \"localhost\""), "t.toml")
          .ok());
}

TEST(ConfigLoaderTest, RemoteNodeCannotReachALoopbackMaster) {
  EXPECT_EQ(error_of(replace_line(kBase, 17, "name = \"b\"\nhost = \"render7\"")),
            "t.toml:18:8: error: node[1].host = \"render7\" is another machine but "
            "cluster.master_host = \"127.0.0.1\" is loopback, expected a master_host that the "
            "node can reach");
  EXPECT_TRUE(
      parse_config(replace_line(kBase, 17, "name = \"b\"\nhost = \"localhost\""), "t.toml").ok());
}

TEST(ConfigLoaderTest, LaunchCommandMustRunTheCommand) {
  EXPECT_EQ(error_of(replace_line(kBase, 2, "name = \"t\"\nlaunch_command = \"ssh {host}\"")),
            "t.toml:3:18: error: cluster.launch_command has no {command}, expected a template "
            "that runs {command} or {quoted_command}");
  EXPECT_EQ(
      error_of(replace_line(kBase, 2, "name = \"t\"\nlaunch_command = \"ssh {hots} {command}\"")),
      "t.toml:3:18: error: cluster.launch_command has unknown placeholder '{hots}', "
      "expected only {host}, {command}, {quoted_command} and {node}");
  const std::string ssh = "name = \"t\"\nlaunch_command = \"ssh {host} {quoted_command}\"";
  EXPECT_TRUE(parse_config(replace_line(kBase, 2, ssh), "t.toml").ok());
}

TEST(ConfigLoaderTest, LaunchCommandMayBeAShellCommandList) {
  // Sites write `cd ... && ssh ...`: the launcher runs such a template whole.
  for (const char* tmpl : {"cd /opt/wall && ssh -n {host} {command}",
                           "sleep 1; ssh {host} {command}", "( ssh {host} {command} )"}) {
    const Result<Config> cfg = parse_config(
        replace_line(kBase, 2, std::string("name = \"t\"\nlaunch_command = \"") + tmpl + "\""),
        "t.toml");
    ASSERT_TRUE(cfg.ok()) << cfg.error().to_string();
    EXPECT_EQ(cfg->cluster.launch_command, tmpl);
  }
}

TEST(ConfigLoaderTest, ControlCharactersInKeysStayOnOneLine) {
  const std::string message = error_of(replace_line(kBase, 2, "name = \"t\"\n\"a\\nb\" = 1"));
  EXPECT_EQ(message.find('\n'), std::string::npos);
  EXPECT_EQ(message,
            "t.toml:3:1: error: unknown key 'cluster.a\\x0ab', expected one of name, "
            "master_host, master_port, token, launch_command, handshake_timeout_ms");
}

TEST(ConfigLoaderTest, LoopbackIsAnAddressNotANamePrefix) {
  const auto with_master = [](const std::string& host) {
    return replace_line(kBase, 2, "name = \"t\"\nmaster_host = \"" + host + "\"");
  };
  for (const char* name : {"127.evil", "127.0.0.1.example.com"}) {
    EXPECT_NE(error_of(with_master(name)).find("is reachable from the network"), std::string::npos)
        << name;
  }
  for (const char* loop : {"127.0.0.1", "127.3.2.1", "127.1", "LOCALHOST", "::1",
                           "0:0:0:0:0:0:0:1", "::ffff:127.0.0.1"}) {
    EXPECT_EQ(error_of(with_master(loop)), "(no error)") << loop;
  }
}

TEST(ConfigLoaderTest, NulInsideAStringIsAnError) {
  EXPECT_EQ(error_of(std::string(kBase) + "[report]\nout_dir = \"a\\u0000b\"\n"),
            "t.toml:20:11: error: report.out_dir contains a NUL character (\\u0000), expected "
            "text without one");
}

TEST(ConfigLoaderTest, UnknownBuiltinSceneIsAnErrorWithASuggestion) {
  EXPECT_EQ(error_of(std::string(kBase) + "[scene]\nbuiltin = \"Courtyard\"\n"),
            "t.toml:20:11: error: scene.builtin = \"Courtyard\" is not a known value (did you "
            "mean 'courtyard'?), expected one of \"courtyard\", \"empty\"");
  EXPECT_EQ(error_of(std::string(kBase) + "[scene]\nbuiltin = \"empty\"\n"), "(no error)");
}

TEST(ConfigLoaderTest, ModelMustBeARegularFileWhereTheNodesRun) {
  const std::string path = ::testing::TempDir() + "/wallsync_model_rule.toml";
  const auto load_with_model = [&](const std::string& model, const char* host_b = "127.0.0.1") {
    std::ofstream(path) << replace_line(kBase, 17, std::string("name = \"b\"\nhost = \"") + host_b + "\"")
                        << "[scene]\nmodel = \"" << model << "\"\n";
    const Result<Config> cfg = load_config(path);
    return cfg.ok() ? std::string("(no error)") : cfg.error().to_string();
  };
  EXPECT_EQ(load_with_model("/nonexistent/wall.obj"),
            path + ":21:9: error: scene.model = \"/nonexistent/wall.obj\" does not exist, expected "
                   "a Wavefront OBJ file");
  EXPECT_EQ(load_with_model("/tmp"), path + ":21:9: error: scene.model = \"/tmp\" is not a regular "
                                            "file, expected a Wavefront OBJ file");
  EXPECT_NE(load_with_model("/dev/zero").find("is not a regular file"), std::string::npos);
  // A node on another machine reads its own copy: a file missing here is no error there.
  std::ofstream(path) << replace_line(replace_line(kBase, 17, "name = \"b\"\nhost = \"render7\""), 2,
                                      "name = \"t\"\nmaster_host = \"10.0.0.5\"\ntoken = \"s\"")
                      << "[scene]\nmodel = \"/nonexistent/wall.obj\"\n";
  EXPECT_TRUE(load_config(path).ok());
  // Text parsed as if from a file reads no other file.
  EXPECT_TRUE(parse_config(std::string(kBase) + "[scene]\nmodel = \"/nonexistent/wall.obj\"\n", "t.toml").ok());
  std::remove(path.c_str());
}

TEST(ConfigLoaderTest, GridCanvasPastTheLimitIsAnError) {
  // 1 um tiles of 480 px with 13.4 m bezels: a 2^32 px wide canvas.
  const std::string text =
      replace_line(kBase, 10, "columns = 2\ntile_size_m = [0.000001, 0.000001]\nbezel_m = [13.4217728, 0.0]");
  EXPECT_EQ(error_of(text),
            "t.toml:12:11: error: the wall canvas would be 6442451904 x 270 px (tiles and bezels "
            "at the tiles' pixel density), expected at most 4194304 px per side");
}

}  // namespace
}  // namespace wallsync::config
