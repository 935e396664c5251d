// `wallsync check` as a user runs it, and bad usage of every command: the
// built executable, its exit status, stdout and stderr.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace {

struct Outcome {
  int status = -1;
  std::string out;
  std::string err;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Runs `wallsync ARGS` through the shell; ARGS are trusted test strings.
// Output files are named after the test and the process: ctest -j runs these
// tests as parallel processes sharing one temporary folder.
Outcome wallsync(const std::string& args) {
  const std::string stem = testing::TempDir() + "/wallsync_check_" +
                           testing::UnitTest::GetInstance()->current_test_info()->name() + "_" +
                           std::to_string(getpid());
  const std::string out = stem + "_out.txt";
  const std::string err = stem + "_err.txt";
  const std::string command =
      std::string("'") + WALLSYNC_EXE + "' " + args + " >'" + out + "' 2>'" + err + "'";
  Outcome run;
  const int raw = std::system(command.c_str());
  run.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  run.out = slurp(out);
  run.err = slurp(err);
  std::remove(out.c_str());
  std::remove(err.c_str());
  return run;
}

std::string example(const char* name) {
  return std::string("'") + WALLSYNC_SOURCE_DIR + "/config/examples/" + name + "'";
}

std::size_t count_lines(const std::string& text) {
  std::size_t n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

TEST(CheckCommandTest, EveryExampleConfigPasses) {
  for (const char* name : {"local-2x2.toml", "local-3x2-bezels-stereo.toml", "cave-3wall.toml",
                           "one-node-two-tiles.toml"}) {
    const Outcome run = wallsync("check " + example(name));
    EXPECT_EQ(run.status, 0) << name << ": " << run.err;
    EXPECT_EQ(run.err, "") << name;
    EXPECT_NE(run.out.find(": ok\n"), std::string::npos) << name;
  }
}

TEST(CheckCommandTest, PrintsOneRowPerTileWithPixelsAndFrustum) {
  const Outcome run = wallsync("check " + example("local-2x2.toml"));
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_NE(run.out.find("canvas 960 x 540 px"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("swaplock on, genlock on"), std::string::npos) << run.out;
  // n3 drives the lower-right tile: its rectangle starts at (480, 270) and its
  // frustum lies right of and below the eye, which faces the wall's centre.
  EXPECT_NE(run.out.find("n3    127.0.0.1  r1c1  480, 270, 480 x 270"), std::string::npos)
      << run.out;
  EXPECT_NE(run.out.find("+0.00000, +0.02500, -0.01406, +0.00000"), std::string::npos) << run.out;
}

TEST(CheckCommandTest, OneNodeDrivingTwoTilesListsBoth) {
  const Outcome run = wallsync("check " + example("one-node-two-tiles.toml"));
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_NE(run.out.find("desk  127.0.0.1  r0c0"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("desk  127.0.0.1  r0c1"), std::string::npos) << run.out;
}

TEST(CheckCommandTest, BrokenConfigIsOneErrorLineAndExitTwo) {
  const std::string path = testing::TempDir() + "/wallsync_broken.toml";
  std::ofstream(path) << "[cluster]\nname = \"x\"\n\n[display]\nrefresh_hz = 0\n";
  const Outcome run = wallsync("check '" + path + "'");
  EXPECT_EQ(run.status, 2);
  EXPECT_EQ(run.out, "");
  EXPECT_EQ(run.err, path +
                         ":5:14: error: display.refresh_hz = 0 is out of range, expected a "
                         "number in [0.1, 1000] Hz\n");
  std::remove(path.c_str());
}

// A wall with one node on another host, started through `launch_command`.
std::string remote_wall_toml(const std::string& launch_command) {
  return "[cluster]\nname = \"far\"\nmaster_host = \"192.0.2.1\"\ntoken = \"t\"\n"
         "launch_command = \"" + launch_command + "\"\n\n"
         "[display]\nrefresh_hz = 60.0\nresolution = [640, 360]\n\n"
         "[wall]\nrows = 1\ncolumns = 1\ntile_size_m = [0.6, 0.3375]\n\n"
         "[[node]]\nname = \"n0\"\nhost = \"render-1\"\ntiles = [\"r0c0\"]\n";
}

TEST(CheckCommandTest, CompoundLaunchTemplateIsAWarningAndStillExitZero) {
  const std::string path = testing::TempDir() + "/wallsync_compound_launch.toml";
  std::ofstream(path) << remote_wall_toml("cd /opt/wall && ssh -n {host} {command}");
  const Outcome run = wallsync("check '" + path + "'");
  EXPECT_EQ(run.status, 0) << run.err;
  EXPECT_EQ(run.err.rfind(path + ": warning: cluster.launch_command is not one simple command", 0),
            0u)
      << run.err;
  EXPECT_EQ(count_lines(run.err), 1u) << run.err;
  std::remove(path.c_str());
}

TEST(CheckCommandTest, ABuiltinAsTheLaunchTemplatesCommandWordIsAWarning) {
  const std::string path = testing::TempDir() + "/wallsync_eval_launch.toml";
  std::ofstream(path) << remote_wall_toml("eval ssh -n {host} {command}");
  const Outcome run = wallsync("check '" + path + "'");
  EXPECT_EQ(run.status, 0) << run.err;
  EXPECT_NE(
      run.err.find(": warning: cluster.launch_command is not one simple command (or its command "
                   "word is a shell builtin)"),
      std::string::npos)
      << run.err;
  std::remove(path.c_str());
}

TEST(CheckCommandTest, SimpleLaunchTemplateGivesNoWarning) {
  const std::string path = testing::TempDir() + "/wallsync_simple_launch.toml";
  std::ofstream(path) << remote_wall_toml("ssh -n {host} {command}");
  const Outcome run = wallsync("check '" + path + "'");
  EXPECT_EQ(run.status, 0) << run.err;
  EXPECT_EQ(run.err, "");
  std::remove(path.c_str());
}

// A GL wall of one node on `host` drawing a one-triangle OBJ whose material
// has diffuse `kd`; returns the config's path. The files are left for `scene_files_remove`.
std::string model_wall(const std::string& stem, const std::string& host, const std::string& kd) {
  const std::string dir = testing::TempDir();  // ends in '/'
  std::ofstream(dir + stem + ".mtl") << "newmtl red\nKd " << kd << "\n";
  std::ofstream(dir + stem + ".obj")
      << "mtllib " << stem << ".mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n";
  const bool local = host == "127.0.0.1";
  const std::string path = dir + stem + ".toml";
  std::ofstream(path) << "[cluster]\nname = \"m\"\ntoken = \"t\"\nmaster_host = \""
                      << (local ? "127.0.0.1" : "192.0.2.1")
                      << "\"\n\n[display]\nrefresh_hz = 60.0\nresolution = [64, 36]\n\n"
                         "[wall]\nrows = 1\ncolumns = 1\ntile_size_m = [0.6, 0.3375]\n\n"
                         "[scene]\nmodel = \""
                      << stem << ".obj\"\n\n[render]\nbackend = \"gl\"\n\n"
                      << "[[node]]\nname = \"n0\"\nhost = \"" << host << "\"\ntiles = [\"r0c0\"]\n";
  return path;
}

void scene_files_remove(const std::string& stem) {
  for (const char* ext : {".mtl", ".obj", ".toml"})
    std::remove((testing::TempDir() + stem + ext).c_str());
}

TEST(CheckCommandTest, AGlWallsModelIsLoadedAndCounted) {
  const std::string stem = "wallsync_check_model_ok_" + std::to_string(getpid());
  const Outcome run = wallsync("check '" + model_wall(stem, "127.0.0.1", "1 0 0") + "'");
  EXPECT_EQ(run.status, 0) << run.err;
  EXPECT_EQ(run.err, "");
  EXPECT_NE(run.out.find("\nscene     " + testing::TempDir() + stem +
                         ".obj: 1 object, 1 triangle, 1 light, 0 mirrors\n\n"),
            std::string::npos)
      << run.out;
  scene_files_remove(stem);
}

TEST(CheckCommandTest, ABadMaterialIsOneErrorLineWithFileAndLineAndExitTwo) {
  // It used to pass check and fail only at node start.
  const std::string stem = "wallsync_check_model_bad_" + std::to_string(getpid());
  const Outcome run = wallsync("check '" + model_wall(stem, "127.0.0.1", "-1 0 0") + "'");
  EXPECT_EQ(run.status, 2);
  EXPECT_EQ(run.out, "");  // no "ok" above the error
  EXPECT_EQ(run.err, testing::TempDir() + stem +
                         ".mtl:2: error: Kd value '-1' is not a number in [0, 1000]\n");
  scene_files_remove(stem);
}

TEST(CheckCommandTest, AModelThatDoesNotLoadHereIsAWarningWhenTheNodesAreRemote) {
  const std::string stem = "wallsync_check_model_remote_" + std::to_string(getpid());
  const Outcome run = wallsync("check '" + model_wall(stem, "render-1", "-1 0 0") + "'");
  EXPECT_EQ(run.status, 0) << run.err;
  // One warning line, holding the error a node here would meet.
  EXPECT_EQ(run.err,
            testing::TempDir() + stem +
                ".toml: warning: the scene does not load on this machine (" + testing::TempDir() +
                stem +
                ".mtl:2: error: Kd value '-1' is not a number in [0, 1000]); it must on every "
                "node host\n");
  EXPECT_NE(run.out.find(": ok\n"), std::string::npos) << run.out;
  scene_files_remove(stem);
}

TEST(CheckCommandTest, AGlConfigFromAPipeIsCheckedButNotItsScene) {
  // wallsync-node reads the config again, and a pipe's text is gone by then:
  // a valid config came out as "the file is empty".
  const std::string stem = "wallsync_check_model_pipe_" + std::to_string(getpid());
  const std::string config = model_wall(stem, "127.0.0.1", "1 0 0");
  std::string text;
  {
    std::ifstream in(config);
    std::ostringstream all;
    all << in.rdbuf();
    text = all.str();
  }
  const std::string obj = testing::TempDir() + stem + ".obj";
  const std::string absolute = testing::TempDir() + stem + "_abs.toml";
  std::ofstream(absolute) << text.replace(text.find(stem + ".obj"), stem.size() + 4, obj);
  const std::string err = testing::TempDir() + stem + "_err.txt";
  const int raw = std::system(("cat '" + absolute + "' | '" + WALLSYNC_EXE +
                               "' check /dev/stdin >/dev/null 2>'" + err + "'")
                                  .c_str());
  EXPECT_EQ(WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, 0);
  EXPECT_EQ(slurp(err),
            "/dev/stdin: warning: the scene is not checked: the config is not a regular file that "
            "wallsync-node can read again\n");
  for (const std::string& f : {absolute, err}) std::remove(f.c_str());
  scene_files_remove(stem);
}

// Launch hands the config's path to every node: from a pipe the first reader
// took the text, and the nodes said the config was empty.
TEST(CheckCommandTest, LaunchRefusesAConfigThatIsNotAFileInOneLine) {
  const std::string err =
      testing::TempDir() + "wallsync_launch_pipe_" + std::to_string(getpid()) + ".txt";
  const int raw = std::system(("cat '" + example("local-2x2.toml") + "' | '" + WALLSYNC_EXE +
                               "' launch /dev/stdin --frames 5 >/dev/null 2>'" + err + "'")
                                  .c_str());
  EXPECT_EQ(WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, 2);
  EXPECT_EQ(slurp(err),
            "/dev/stdin: error: not a regular file (a pipe?): every node reads the config from its "
            "path, expected a config file\n");
  std::remove(err.c_str());
  const Outcome device = wallsync("launch /dev/null --frames 5");
  EXPECT_EQ(device.status, 2);
  EXPECT_EQ(device.err.rfind("/dev/null: error: not a regular file", 0), 0u) << device.err;
}

TEST(CheckCommandTest, MissingFileIsOneErrorLineAndExitTwo) {
  const Outcome run = wallsync("check /nonexistent/wall.toml");
  EXPECT_EQ(run.status, 2);
  EXPECT_EQ(run.err,
            "/nonexistent/wall.toml: error: cannot open config: No such file or directory, "
            "expected a readable TOML file\n");
}

TEST(CheckCommandTest, HelpExitsZero) {
  const Outcome top = wallsync("--help");
  EXPECT_EQ(top.status, 0);
  EXPECT_NE(top.out.find("check"), std::string::npos) << top.out;
  const Outcome sub = wallsync("check --help");
  EXPECT_EQ(sub.status, 0);
  EXPECT_NE(sub.out.find("CONFIG"), std::string::npos) << sub.out;
}

TEST(CheckCommandTest, BadUsageIsOneLineAndExitTwo) {
  for (const char* args : {"", "check", "check a.toml b.toml", "--frobnicate"}) {
    const Outcome run = wallsync(args);
    EXPECT_EQ(run.status, 2) << args;
    EXPECT_EQ(count_lines(run.err), 1u) << args << ": " << run.err;
    EXPECT_EQ(run.err.rfind("wallsync: error: ", 0), 0u) << args << ": " << run.err;
  }
}

TEST(CheckCommandTest, OutOfRangeOptionValuesOfEveryCommandAreOneLineAndExitTwo) {
  const std::string wall = example("local-2x2.toml");
  // Each was once taken: NaN passes a range check, a size_t wraps -1 (a fan-out
  // of SIZE_MAX looped forever), huge counts overflowed the time limit, "" meant the default.
  for (const std::string& args : std::vector<std::string>
       {"launch " + wall + " --seconds nan", "master " + wall + " --seconds nan",
        "launch " + wall + " --out ''", "simulate " + wall + " --fanout -1",
        "simulate " + wall + " --topology tree --fanout 18446744073709551615",
        "simulate " + wall + " --frames 9223372036854775807", "simulate " + wall + " --seconds 1e12",
        "simulate " + wall + " --seconds nan", "simulate " + wall + " --seed -1",
        "simulate " + wall + " --seed 18446744073709551616",
        "simulate " + wall + " --seed 9223372036854775808", "simulate " + wall + " --nodes 0",
        "simulate " + wall + " --out ''"}) {
    const Outcome run = wallsync(args);
    EXPECT_EQ(run.status, 2) << args << ": " << run.err;
    EXPECT_EQ(count_lines(run.err), 1u) << args << ": " << run.err;
    EXPECT_EQ(run.err.rfind("wallsync", 0), 0u) << args << ": " << run.err;
  }
}

// --out naming a file (or a path under one) is a wrong argument: exit 2, not
// the 1 of a failed write.
TEST(CheckCommandTest, AnOutFolderThatIsAFileIsBadInputForEveryRunningCommand) {
  const std::string wall = example("local-2x2.toml");
  const std::string file = testing::TempDir() + "wallsync_out_file_" + std::to_string(getpid());
  std::ofstream(file) << "not a folder\n";
  for (const std::string command : {"launch", "master", "simulate"}) {
    for (const std::string& out : {file, file + "/run"}) {
      const Outcome run = wallsync(command + " " + wall + " --frames 5 --out '" + out + "'");
      EXPECT_EQ(run.status, 2) << command << " " << out << ": " << run.err;
      EXPECT_EQ(count_lines(run.err), 1u) << run.err;
      EXPECT_NE(run.err.find(file + " is not a folder, expected a folder or a new name"),
                std::string::npos)
          << run.err;
    }
  }
  std::remove(file.c_str());
}

// The late policy `stop` ending a run fails it under master and launch (1);
// simulate said 0.
TEST(CheckCommandTest, SimulateExitsOneWhenTheStopPolicyEndsTheRun) {
  const std::string base = testing::TempDir() + "wallsync_sim_stop_" + std::to_string(getpid());
  std::ofstream(base + ".toml") << "[cluster]\nname = \"s\"\n[display]\nrefresh_hz = 60.0\n"
                                   "resolution = [64, 36]\n[wall]\nrows = 1\ncolumns = 2\n"
                                   "[sync]\nlate_policy = \"stop\"\nbarrier_timeout_ms = 50\n"
                                   "[[node]]\nname = \"a\"\ntiles = [\"r0c0\"]\n"
                                   "[[node]]\nname = \"b\"\ntiles = [\"r0c1\"]\n"
                                   "[[simulation.fault]]\nkind = \"stall\"\nnode = \"b\"\n"
                                   "at_s = 3.0\nduration_s = 0.4\n";
  const Outcome run = wallsync("simulate '" + base + ".toml' --seconds 6 --out '" + base + "_out'");
  EXPECT_EQ(run.status, 1) << run.out << run.err;
  EXPECT_NE(run.out.find("stopped"), std::string::npos) << run.out;
  std::filesystem::remove_all(base + "_out");
  std::remove((base + ".toml").c_str());
}

std::string two_tiles_at(int b_x) {
  return "[cluster]\nname = \"t\"\n[display]\nrefresh_hz = 60.0\nresolution = [100, 100]\n[wall]\n"
         "[[wall.tile]]\nname = \"A\"\nlower_left = [-1.0, 0.0, -1.0]\nlower_right = [0.0, 0.0, "
         "-1.0]\n"
         "upper_left = [-1.0, 1.0, -1.0]\ncanvas_px = [0, 0]\n"
         "[[wall.tile]]\nname = \"B\"\nlower_left = [0.0, 0.0, -1.0]\nlower_right = [1.0, 0.0, "
         "-1.0]\n"
         "upper_left = [0.0, 1.0, -1.0]\ncanvas_px = [" +
         std::to_string(b_x) +
         ", 0]\n"
         "[viewer]\neye_m = [0.0, 0.5, 1.0]\n[[node]]\nname = \"a\"\ntiles = [\"A\", \"B\"]\n";
}

// Overlapping explicit tiles are valid, but a typo in canvas_px looks just like
// it and the stitched image paints one over the other: check says so.
TEST(CheckCommandTest, ExplicitTilesThatOverlapOnTheCanvasGetAWarning) {
  const std::string path =
      testing::TempDir() + "wallsync_overlap_" + std::to_string(getpid()) + ".toml";
  std::ofstream(path) << two_tiles_at(50);
  const Outcome overlapping = wallsync("check '" + path + "'");
  EXPECT_EQ(overlapping.status, 0) << overlapping.err;
  EXPECT_EQ(overlapping.err,
            path +
                ": warning: tiles 'A' and 'B' overlap on the canvas (50 x 100 px at "
                "50, 0): a stitched wall.png shows one over the other\n");
  std::ofstream(path) << two_tiles_at(100);
  const Outcome side_by_side = wallsync("check '" + path + "'");
  EXPECT_EQ(side_by_side.status, 0) << side_by_side.err;
  EXPECT_EQ(side_by_side.err, "");
  std::remove(path.c_str());
}

TEST(CheckCommandTest, MisspeltCommandGetsASuggestion) {
  const Outcome run = wallsync("chek x.toml");
  EXPECT_EQ(run.status, 2);
  EXPECT_EQ(run.err.rfind("wallsync: error: unknown command 'chek' (did you mean 'check'?)", 0), 0u)
      << run.err;
}

}  // namespace
