// `wallsync report DIR` as a user runs it: a simulated run turned into a
// standalone report.html, and every kind of bad input answered with one line
// and the right exit status.
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace {

namespace fs = std::filesystem;

struct Outcome {
  int status = -1;
  std::string out;
  std::string err;
};

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void write(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

fs::path scratch() {
  static const fs::path root =
      fs::path(testing::TempDir()) / ("wallsync_report_test_" + std::to_string(::getpid()));
  return root;
}

std::string quoted(const fs::path& p) {
  return "'" + p.string() + "'";
}

// Runs `ENV wallsync ARGS` through the shell; ENV and ARGS are trusted test strings.
Outcome wallsync(const std::string& args, const std::string& env = "") {
  const fs::path out = scratch() / "stdout.txt";
  const fs::path err = scratch() / "stderr.txt";
  const std::string command =
      env + " '" + WALLSYNC_EXE + "' " + args + " >" + quoted(out) + " 2>" + quoted(err);
  Outcome run;
  const int raw = std::system(command.c_str());
  run.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  run.out = slurp(out);
  run.err = slurp(err);
  return run;
}

std::size_t count_lines(const std::string& text) {
  std::size_t n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// Length of the base64 data URI of <img id="plot-ID" ...>, 0 when there is none.
// (Searched by hand: std::regex recurses per character and overflows on long URIs.)
std::size_t embedded_png_chars(const std::string& html, const std::string& id) {
  const std::size_t img = html.find("<img id=\"plot-" + id + "\"");
  if (img == std::string::npos) return 0;
  const std::string prefix = "src=\"data:image/png;base64,";
  const std::size_t src = html.find(prefix, img);
  if (src == std::string::npos || src > html.find('>', img)) return 0;
  const std::size_t begin = src + prefix.size();
  const std::size_t end = html.find_first_not_of(
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/=", begin);
  if (end == std::string::npos || html[end] != '"') return 0;
  return end - begin;
}

const char* const kPlots[] = {"frame_interval",     "barrier_wait",        "vsync_wait",
                              "wake_error",         "swap_skew",           "barrier_latency",
                              "clock_offset_error", "genlock_phase_error", "genlock_state"};

class ReportCommandTest : public testing::Test {
 protected:
  // One simulated run's records, shared; each test reports on its own copy.
  // (CTest runs each test in its own process, so this stays cheap: the
  // simulation takes milliseconds, the plotting is what costs.)
  static void SetUpTestSuite() {
    fs::remove_all(scratch());
    fs::create_directories(scratch());
    const Outcome sim = wallsync("simulate '" WALLSYNC_SOURCE_DIR
                                 "/config/examples/local-2x2.toml' --frames 120 --out " +
                                 quoted(records_dir()));
    ASSERT_EQ(sim.status, 0) << sim.err;
  }
  static void TearDownTestSuite() { fs::remove_all(scratch()); }

  static fs::path records_dir() { return scratch() / "records"; }

  // A fresh copy of the simulated run's records, to damage.
  static fs::path copy_of_records(const std::string& name) {
    const fs::path dir = scratch() / name;
    fs::remove_all(dir);
    fs::copy(records_dir(), dir, fs::copy_options::recursive);
    return dir;
  }
};

TEST_F(ReportCommandTest, SimulatedRunGivesStandaloneHtmlWithEveryPlotAndNode) {
  const fs::path run_dir = copy_of_records("run");
  const Outcome report = wallsync("report " + quoted(run_dir));
  ASSERT_EQ(report.status, 0) << report.err;
  EXPECT_EQ(report.err, "");
  EXPECT_NE(report.out.find("report.html (9 plots, 4 nodes, 120 frames)"), std::string::npos)
      << report.out;
  const std::string html = slurp(run_dir / "report.html");
  ASSERT_FALSE(html.empty());
  for (const char* plot : kPlots) {
    EXPECT_GT(embedded_png_chars(html, plot), 1000u) << plot;
    EXPECT_TRUE(fs::file_size(run_dir / "plots" / (std::string(plot) + ".png")) > 1000) << plot;
  }
  EXPECT_EQ(count(html, "<img "), std::size(kPlots));
  EXPECT_EQ(html.find("not drawn"), std::string::npos);
  // Each node has a row in the node table and in each metric table.
  for (const char* node : {"n0", "n1", "n2", "n3"}) {
    EXPECT_GE(count(html, std::string("<tr><td>") + node + "</td>"), 4u) << node;
  }
  EXPECT_NE(html.find("120 frames released"), std::string::npos);
  EXPECT_NE(html.find("0 split swaps"), std::string::npos);
  EXPECT_NE(html.find("<p>True present times (swap skew) are on: shared local clock.</p>"),
            std::string::npos);
  // Nothing outside the file: no external images, scripts or style sheets.
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
}

void replace_once(std::string& text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
}

TEST_F(ReportCommandTest, RunWithoutGenlockReportsItsSplitSwapsAndTheDroppedNode) {
  // Free-running displays that drift apart split frames across retraces; a
  // node slower than the barrier timeout is dropped and rejoins, again and again.
  std::string config = slurp(WALLSYNC_SOURCE_DIR "/config/examples/local-2x2.toml");
  replace_once(config, "genlock = true", "genlock = false");
  replace_once(config, "display_drift_ppm = 35.0", "display_drift_ppm = 1000.0");
  replace_once(config, "render_ms = 6.0", "render_ms = 130.0");
  const fs::path config_path = scratch() / "no-genlock.toml";
  write(config_path, config);
  const fs::path dir = scratch() / "no-genlock-run";
  const Outcome sim =
      wallsync("simulate " + quoted(config_path) + " --frames 120 --out " + quoted(dir));
  ASSERT_EQ(sim.status, 0) << sim.err;
  const Outcome run = wallsync("report " + quoted(dir));
  ASSERT_EQ(run.status, 0) << run.err;

  const std::string cluster = slurp(dir / "cluster.csv");
  std::size_t splits = 0;
  std::istringstream rows(cluster);
  std::string row;
  std::getline(rows, row);  // header
  while (std::getline(rows, row)) {
    const std::size_t second = row.find(',', row.find(',') + 1);
    splits += row.compare(second + 1, 2, "1,") == 0;
  }
  ASSERT_GT(splits, 0u);
  const std::string html = slurp(dir / "report.html");
  EXPECT_NE(html.find(", " + std::to_string(splits) + " split swaps,"), std::string::npos);
  // n3, in the wall or dropped at the end as its renders fall, has fewer frames than the others.
  EXPECT_NE(html.find("<tr><td>n0</td><td>ok</td><td class=\"num\">120<"), std::string::npos);
  const std::size_t n3_row = html.find("<tr><td>n3</td>");
  ASSERT_NE(n3_row, std::string::npos);
  const std::string num = "<td class=\"num\">";
  const std::size_t n3 = html.find(num, n3_row) + num.size();
  const std::string n3_frames = html.substr(n3, html.find('<', n3) - n3);
  EXPECT_LT(std::stoi(n3_frames), 120) << n3_frames;
  EXPECT_NE(html.find("<td>late policy drop</td>"), std::string::npos);
  EXPECT_GT(embedded_png_chars(html, "swap_skew"), 1000u);
}

TEST_F(ReportCommandTest, FramesWithoutTheLaterWakeErrorColumnStillGiveAReport) {
  const fs::path dir = copy_of_records("no-wake-error");
  std::istringstream in(slurp(dir / "frames.csv"));
  std::string older;
  for (std::string line; std::getline(in, line);) older += line.substr(0, line.rfind(',')) + "\n";
  ASSERT_EQ(older.substr(0, older.find('\n')).find("wake_error_us"), std::string::npos);
  write(dir / "frames.csv", older);
  const Outcome run = wallsync("report " + quoted(dir));
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_NE(run.out.find("(8 plots, 4 nodes, 120 frames)"), std::string::npos) << run.out;
  const std::string html = slurp(dir / "report.html");
  EXPECT_NE(html.find("Wake-up error distribution: not drawn, no wake_error_us values"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "plots" / "wake_error.png"));
}

TEST_F(ReportCommandTest, RunWithRemoteNodesIsMarkedAsNotOnOneClock) {
  const fs::path dir = copy_of_records("remote-nodes");
  std::string summary = slurp(dir / "summary.json");
  replace_once(summary, "\"shared local clock\"", "\"each machine's own clock\"");
  write(dir / "summary.json", summary);
  const Outcome run = wallsync("report " + quoted(dir));
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_NE(slurp(dir / "report.html")
                .find("<p class=\"bad\">True present times (swap skew) are on: each "
                      "machine&#x27;s own clock.</p>"),
            std::string::npos);
}

TEST_F(ReportCommandTest, MissingFolderExitsTwoNamingIt) {
  const Outcome run = wallsync("report " + quoted(scratch() / "no-such-run"));
  EXPECT_EQ(run.status, 2);
  EXPECT_EQ(count_lines(run.err), 1u) << run.err;
  EXPECT_NE(run.err.find("no-such-run: no such folder"), std::string::npos) << run.err;
  // A newline in the name stays escaped in the one line.
  const Outcome odd = wallsync("report " + quoted(scratch() / "no\nsuch"));
  EXPECT_EQ(odd.status, 2);
  EXPECT_EQ(count_lines(odd.err), 1u) << odd.err;
  EXPECT_NE(odd.err.find("no\\x0asuch: no such folder"), std::string::npos) << odd.err;
}

TEST_F(ReportCommandTest, FolderWithoutFilesExitsTwoNamingTheMissingFile) {
  const fs::path dir = scratch() / "empty-folder";
  fs::create_directories(dir);
  const Outcome run = wallsync("report " + quoted(dir));
  EXPECT_EQ(run.status, 2);
  EXPECT_EQ(count_lines(run.err), 1u) << run.err;
  EXPECT_NE(run.err.find((dir / "frames.csv").string() + ": error: missing"), std::string::npos)
      << run.err;
  EXPECT_FALSE(fs::exists(dir / "report.html"));
}

TEST_F(ReportCommandTest, AnEmptyFramesCsvNamesEveryColumnOfItsHeader) {
  const fs::path dir = copy_of_records("empty-frames");
  write(dir / "frames.csv", "");
  const Outcome run = wallsync("report " + quoted(dir));
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.err.find("frames.csv:1: error: empty file, expected the header line node,frame,"),
            std::string::npos)
      << run.err;
  EXPECT_NE(run.err.find(",missed_retraces,wake_error_us\n"), std::string::npos) << run.err;
}

TEST_F(ReportCommandTest, OneMissingFileIsNamed) {
  const fs::path dir = copy_of_records("no-timing");
  fs::remove(dir / "timing.csv");
  const Outcome run = wallsync("report " + quoted(dir));
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.err.find("timing.csv: error: missing"), std::string::npos) << run.err;
}

TEST_F(ReportCommandTest, MalformedFramesRowExitsTwoNamingFileAndLine) {
  const fs::path dir = copy_of_records("bad-frames-row");
  std::string frames = slurp(dir / "frames.csv");
  // Line 5 is the fourth record: make its frame number unreadable.
  std::size_t at = 0;
  for (int line = 1; line < 5; ++line) at = frames.find('\n', at) + 1;
  const std::size_t comma = frames.find(',', at);
  frames.replace(comma + 1, frames.find(',', comma + 1) - comma - 1, "x7");
  write(dir / "frames.csv", frames);
  const Outcome run = wallsync("report " + quoted(dir));
  EXPECT_EQ(run.status, 2);
  EXPECT_EQ(count_lines(run.err), 1u) << run.err;
  EXPECT_NE(run.err.find((dir / "frames.csv").string() + ":5: error: column frame"),
            std::string::npos)
      << run.err;
  EXPECT_FALSE(fs::exists(dir / "report.html"));
}

TEST_F(ReportCommandTest, ShortRowAndBrokenJsonAreNamedWithTheirLine) {
  const fs::path dir = copy_of_records("short-row");
  write(dir / "cluster.csv", slurp(dir / "cluster.csv") + "120,1.0,0\n");
  Outcome run = wallsync("report " + quoted(dir));
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.err.find("cluster.csv:122: error: 3 cells, expected 6"), std::string::npos)
      << run.err;

  const fs::path json_dir = copy_of_records("broken-json");
  write(json_dir / "summary.json", "{\n  \"schema\": \"wallsync.summary/1\",\n  \"nodes\": {\n");
  run = wallsync("report " + quoted(json_dir));
  EXPECT_EQ(run.status, 2);
  EXPECT_EQ(count_lines(run.err), 1u) << run.err;
  EXPECT_TRUE(
      std::regex_search(run.err, std::regex("summary\\.json:4:[0-9]+: error: not valid JSON")))
      << run.err;
}

TEST_F(ReportCommandTest, HeaderOnlyRunStillGivesReportSayingItIsEmpty) {
  const fs::path dir = scratch() / "header-only";
  fs::create_directories(dir);
  for (const char* name : {"frames.csv", "cluster.csv", "timing.csv", "events.csv"}) {
    const std::string text = slurp(records_dir() / name);
    write(dir / name, text.substr(0, text.find('\n') + 1));
  }
  const std::string none = R"({"p50": null, "p95": null, "p99": null, "max": null, "mean": null})";
  write(dir / "summary.json", R"({"schema": "wallsync.summary/1", "nodes": {}, "cluster": {)"
                              R"("frames": 0, "swap_skew_us": )" +
                                  none + R"(, "barrier_latency_us": )" + none +
                                  R"(, "split_swaps": 0, "events": []}})");
  const Outcome run = wallsync("report " + quoted(dir));
  ASSERT_EQ(run.status, 0) << run.err;
  const std::string html = slurp(dir / "report.html");
  EXPECT_NE(html.find("This run is empty"), std::string::npos);
  EXPECT_EQ(count(html, "<img "), 0u);
  EXPECT_NE(html.find("Frame interval: not drawn"), std::string::npos);
}

TEST_F(ReportCommandTest, MissingInterpreterExitsOneWithOneLine) {
  const Outcome run =
      wallsync("report " + quoted(records_dir()), "WALLSYNC_PYTHON=/nonexistent/python3");
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(count_lines(run.err), 1u) << run.err;
  EXPECT_NE(run.err.find("/nonexistent/python3 is missing"), std::string::npos) << run.err;
}

TEST_F(ReportCommandTest, AnInterpreterThatFailsSilentlyOrWithATracebackEndsInOneLine) {
  // Exit 1 with nothing said used to end the command without a word.
  const Outcome silent = wallsync("report " + quoted(records_dir()), "WALLSYNC_PYTHON=/bin/false");
  EXPECT_EQ(silent.status, 1);
  EXPECT_EQ(count_lines(silent.err), 1u) << silent.err;
  EXPECT_NE(silent.err.find("/bin/false plot_report.py exited with status 1 and said nothing"),
            std::string::npos)
      << silent.err;
  const fs::path tb = scratch() / "traceback.sh";
  write(tb,
        "#!/bin/sh\necho 'Traceback (most recent call last):' >&2\necho '  File x' >&2\n"
        "echo 'ValueError: boom' >&2\nexit 1\n");
  fs::permissions(tb, fs::perms::owner_all);
  const Outcome traced =
      wallsync("report " + quoted(records_dir()), "WALLSYNC_PYTHON=" + quoted(tb));
  EXPECT_EQ(traced.status, 1);
  EXPECT_EQ(traced.err, "wallsync report: error: plot_report.py failed: ValueError: boom\n");
  // Status 0 but no report written is no success either.
  const fs::path quiet = scratch() / "quiet.sh";
  write(quiet, "#!/bin/sh\necho 'ValueError: boom' >&2\nexit 0\n");
  fs::permissions(quiet, fs::perms::owner_all);
  const fs::path dir = copy_of_records("no-html");
  const Outcome none = wallsync("report " + quoted(dir), "WALLSYNC_PYTHON=" + quoted(quiet));
  EXPECT_EQ(none.status, 1);
  EXPECT_EQ(none.err, "wallsync report: error: plot_report.py ended without writing " +
                          (dir / "report.html").string() + " (ValueError: boom)\n");
}

TEST_F(ReportCommandTest, MissingMatplotlibExitsOneWithOneLine) {
  // A matplotlib package that fails to import, found first on the path.
  const fs::path shadow = scratch() / "no-matplotlib" / "matplotlib";
  fs::create_directories(shadow);
  write(shadow / "__init__.py", "raise ImportError('No module named matplotlib')\n");
  const fs::path dir = copy_of_records("no-matplotlib-run");
  const Outcome run =
      wallsync("report " + quoted(dir), "PYTHONPATH=" + quoted(shadow.parent_path()));
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(count_lines(run.err), 1u) << run.err;
  EXPECT_NE(run.err.find("python3-matplotlib"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir / "report.html"));
}

// Each bad input below must end at once with exit 2 and one line naming the
// file; `timeout` turns a hang into a failure instead of a stuck test.
constexpr const char* kNoHang = "timeout 60";

TEST_F(ReportCommandTest, FifoAsInputIsRefusedWithoutBlocking) {
  for (const char* name : {"summary.json", "frames.csv"}) {
    const fs::path dir = copy_of_records(std::string("fifo-") + name);
    fs::remove(dir / name);
    ASSERT_EQ(::mkfifo((dir / name).c_str(), 0600), 0);
    const Outcome run = wallsync("report " + quoted(dir), kNoHang);
    EXPECT_EQ(run.status, 2) << name;
    EXPECT_EQ(count_lines(run.err), 1u) << run.err;
    EXPECT_NE(run.err.find((dir / name).string() + ": error: is not a regular file (a FIFO)"),
              std::string::npos)
        << run.err;
  }
}

TEST_F(ReportCommandTest, DeviceAsInputIsRefusedNotRead) {
  // /dev/zero never ends: reading it whole would exhaust memory.
  for (const char* name : {"summary.json", "frames.csv"}) {
    const fs::path dir = copy_of_records(std::string("dev-zero-") + name);
    fs::remove(dir / name);
    fs::create_symlink("/dev/zero", dir / name);
    const Outcome run = wallsync("report " + quoted(dir), kNoHang);
    EXPECT_EQ(run.status, 2) << name;
    EXPECT_EQ(count_lines(run.err), 1u) << run.err;
    EXPECT_NE(
        run.err.find((dir / name).string() + ": error: is not a regular file (a character device)"),
        std::string::npos)
        << run.err;
  }
}

TEST_F(ReportCommandTest, OversizedInputIsRefusedNamingTheCap) {
  // Sparse files: the size is refused before a byte is read.
  const struct {
    const char* name;
    std::uintmax_t size;
    const char* cap;
  } cases[] = {{"summary.json", (64u << 20) + 1, "64 MiB"},
               {"frames.csv", (std::uintmax_t{2} << 30) + 1, "2 GiB"}};
  for (const auto& c : cases) {
    const fs::path dir = copy_of_records(std::string("huge-") + c.name);
    fs::resize_file(dir / c.name, c.size);
    const Outcome run = wallsync("report " + quoted(dir), kNoHang);
    EXPECT_EQ(run.status, 2) << c.name;
    EXPECT_EQ(count_lines(run.err), 1u) << run.err;
    EXPECT_NE(run.err.find((dir / c.name).string() + ": error: is " + std::to_string(c.size) +
                           " bytes, over the report's cap of " + c.cap),
              std::string::npos)
        << run.err;
    fs::remove_all(dir);
  }
}

TEST_F(ReportCommandTest, OverlongCsvRecordIsRefusedWithItsLine) {
  const fs::path dir = copy_of_records("overlong-record");
  std::string frames = slurp(dir / "frames.csv");
  frames.insert(frames.find('\n') + 1, std::string(2u << 20, ',') + "\n");
  write(dir / "frames.csv", frames);
  const Outcome run = wallsync("report " + quoted(dir), kNoHang);
  EXPECT_EQ(run.status, 2);
  EXPECT_EQ(count_lines(run.err), 1u) << run.err;
  EXPECT_NE(run.err.find((dir / "frames.csv").string() + ":2: error: record longer than 1 MiB"),
            std::string::npos)
      << run.err;
}

TEST_F(ReportCommandTest, CsvOverTheRowCapIsRefusedNamingTheCap) {
  // The real cap is millions of rows; report_records takes a smaller one.
  const fs::path out = scratch() / "row-cap.txt";
  const std::string command =
      "/usr/bin/python3 -c 'import sys; sys.path.insert(0, sys.argv[1]); import report_records "
      "as r\ntry: r.read_run(sys.argv[2], r.Limits(csv_rows=100))\nexcept r.InputError as e: "
      "print(e)' '" WALLSYNC_SOURCE_DIR "/scripts' " +
      quoted(records_dir()) + " >" + quoted(out) + " 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0);
  EXPECT_EQ(slurp(out), (records_dir() / "frames.csv").string() +
                            ":102: error: more than 100 rows, the most the report reads (its "
                            "plots need every value in memory)\n");
}

TEST_F(ReportCommandTest, DeeplyNestedSummaryExitsTwoNamingTheFile) {
  const fs::path dir = copy_of_records("nested-json");
  write(dir / "summary.json", std::string(100000, '['));
  const Outcome run = wallsync("report " + quoted(dir), kNoHang);
  EXPECT_EQ(run.status, 2);
  EXPECT_EQ(count_lines(run.err), 1u) << run.err;
  EXPECT_NE(run.err.find((dir / "summary.json").string() +
                         ": error: arrays or objects nested too deeply"),
            std::string::npos)
      << run.err;
}

std::vector<std::string> split_cells(const std::string& row) {
  std::vector<std::string> cells;
  std::istringstream in(row);
  for (std::string cell; std::getline(in, cell, ',');) cells.push_back(cell);
  if (!row.empty() && row.back() == ',') cells.emplace_back();
  return cells;
}

// Replaces the cell of `column` on line `line` (1 = the header) of a CSV file
// whose cells hold no commas.
void set_cell(const fs::path& path, int line, const std::string& column, const std::string& to) {
  std::istringstream in(slurp(path));
  std::string header;
  std::getline(in, header);
  const std::vector<std::string> names = split_cells(header);
  const auto index = std::find(names.begin(), names.end(), column) - names.begin();
  ASSERT_LT(index, static_cast<std::ptrdiff_t>(names.size())) << column;
  std::string text = header + "\n";
  int at_line = 1;
  for (std::string row; std::getline(in, row);) {
    if (++at_line == line) {
      std::vector<std::string> cells = split_cells(row);
      ASSERT_EQ(cells.size(), names.size()) << row;
      cells[static_cast<std::size_t>(index)] = to;
      row = cells[0];
      for (std::size_t i = 1; i < cells.size(); ++i) row += "," + cells[i];
    }
    text += row + "\n";
  }
  ASSERT_GE(at_line, line);
  write(path, text);
}

TEST_F(ReportCommandTest, NumberTooLargeForADoubleIsRejectedWithFileAndLine) {
  const struct {
    const char* file;
    const char* column;
    const char* value;
  } cases[] = {{"frames.csv", "ms_render", "1e999"},
               {"frames.csv", "wake_error_us", "-1e999"},
               {"cluster.csv", "swap_skew_us", "1e400"},
               {"timing.csv", "t_s", "1e999"},
               {"timing.csv", "genlock_phase_error_us", "2e308"}};
  for (const auto& c : cases) {
    const fs::path dir = copy_of_records(std::string("huge-number-") + c.file + c.column);
    set_cell(dir / c.file, 3, c.column, c.value);
    const Outcome run = wallsync("report " + quoted(dir));
    EXPECT_EQ(run.status, 2) << c.column;
    EXPECT_EQ(count_lines(run.err), 1u) << run.err;
    EXPECT_NE(run.err.find((dir / c.file).string() + ":3: error: column " + c.column + ": '" +
                           c.value + "' is out of range (not a finite number)"),
              std::string::npos)
        << run.err;
  }
}

TEST_F(ReportCommandTest, FailedWriteExitsOneAndLeavesNoTemporaryBehind) {
  const fs::path dir = copy_of_records("write-fails");
  ASSERT_EQ(wallsync("report " + quoted(dir)).status, 0);
  const std::string old_png = slurp(dir / "plots" / "frame_interval.png");
  // A file size limit of a few blocks: the first PNG cannot be written (EFBIG,
  // as good as a full disk; python3 ignores SIGXFSZ).
  const Outcome run = wallsync("report " + quoted(dir), "ulimit -f 2;");
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(count_lines(run.err), 1u) << run.err;
  EXPECT_NE(run.err.find("cannot write " + (dir / "plots" / "frame_interval.png").string()),
            std::string::npos)
      << run.err;
  for (const auto& entry : fs::recursive_directory_iterator(dir))
    EXPECT_NE(entry.path().extension(), ".tmp") << entry.path();
  EXPECT_EQ(slurp(dir / "plots" / "frame_interval.png"), old_png);
}

TEST_F(ReportCommandTest, FileGivenAsFolderIsSaidToBeNoFolder) {
  const fs::path file = records_dir() / "summary.json";
  const Outcome run = wallsync("report " + quoted(file));
  EXPECT_EQ(run.status, 2);
  EXPECT_EQ(count_lines(run.err), 1u) << run.err;
  EXPECT_NE(run.err.find(file.string() + ": is not a folder (a regular file)"), std::string::npos)
      << run.err;
  EXPECT_EQ(run.err.find("no such folder"), std::string::npos) << run.err;
}

}  // namespace
