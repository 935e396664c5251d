// Config rules beyond one value: unknown keys at every level, nodes and
// tiles, geometry and security; each error with its exact location.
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
            "that runs {command}");
  EXPECT_EQ(
      error_of(replace_line(kBase, 2, "name = \"t\"\nlaunch_command = \"ssh {hots} {command}\"")),
      "t.toml:3:18: error: cluster.launch_command has unknown placeholder '{hots}', "
      "expected only {host}, {command} and {node}");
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

}  // namespace
}  // namespace wallsync::config
