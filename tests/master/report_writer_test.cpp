#include "master/report_writer.h"

#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace wallsync::master {
namespace {

namespace fs = std::filesystem;
using config::NodeId;
using sync::FrameNumber;

const std::vector<std::string> kNames = {"left", "right"};

sync::NodeFrameRecord frame_record(std::uint32_t node, std::int64_t frame, double vsync_wait_ms) {
  sync::NodeFrameRecord r;
  r.node = NodeId{node};
  r.frame = FrameNumber{frame};
  r.retrace = 2 * frame;
  r.t_present_ns = 33'333'333 * frame + node;
  r.t_present_true_ns = 33'333'333 * frame + 1000 * node;
  r.ms_render = 22.0;
  r.ms_gpu = 0.0;
  r.ms_barrier_wait = 0.5 + node;
  r.ms_vsync_wait = vsync_wait_ms;
  r.ms_between_presents = frame == 1 ? std::numeric_limits<double>::quiet_NaN() : 33.333333;
  r.ms_until_displayed = 33.25;
  r.missed_retraces = frame == 3 ? 1 : 0;
  r.wake_error_us = 12.5;
  r.t_swap_received_true_ns = 33'333'333 * frame - 11'000'000;
  return r;
}

sync::ClusterFrameRecord cluster_record(std::int64_t frame, bool split, double latency_us) {
  sync::ClusterFrameRecord c;
  c.frame = FrameNumber{frame};
  c.swap_skew_us = 1.0 * static_cast<double>(frame);
  c.split = split;
  c.barrier_latency_us = latency_us;
  c.nodes_in_barrier = 2;
  c.nodes_presented = 2;
  if (split) c.late_nodes = {NodeId{0}, NodeId{1}};
  return c;
}

// A small run: two nodes, three frames, one second of timing, two events.
void write_run(ReportWriter& w) {
  for (std::int64_t f = 1; f <= 3; ++f) {
    for (std::uint32_t n = 0; n < 2; ++n) w.append(frame_record(n, f, 11.0 + static_cast<double>(f)));
    w.append(cluster_record(f, f == 2, 100.0 * static_cast<double>(f)));
  }
  w.append(sync::TimingRecord{NodeId{0}, 1.0, 0.25, -3.125, sync::GenlockState::kLocked});
  w.append(sync::TimingRecord{NodeId{1}, 1.0, -0.5, 40.0, sync::GenlockState::kLocking});
  w.append(sync::Event{FrameNumber{2}, NodeId{1}, "late", "missed the barrier, by 3 ms"});
  w.append(sync::Event{FrameNumber{3}, std::nullopt, "stopped", "frame limit"});
  w.set_status(NodeId{1}, "dropped");
}

// A folder of this process's own, removed when the test program ends.
fs::path fresh_dir(const std::string& name) {
  static std::vector<fs::path> made;
  static const bool once = [] {
    std::atexit([] {
      std::error_code ec;
      for (const auto& d : made) fs::remove_all(d, ec);
    });
    return true;
  }();
  (void)once;
  fs::path dir = fs::path(testing::TempDir()) / ("wallsync_report_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  made.push_back(dir);
  return dir;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string line; std::getline(ss, line);) out.push_back(line);
  return out;
}

std::size_t field_count(const std::string& line) {
  std::size_t n = 1;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    if (c == ',' && !quoted) ++n;
  }
  return n;
}

TEST(ReportWriterTest, CsvFilesHaveTheContractColumnsAndFramesEndsWithWakeError) {
  const auto dir = fresh_dir("columns");
  {
    auto w = ReportWriter::open(dir, kNames);
    ASSERT_TRUE(w.ok()) << w.error().message;
    write_run(*w);
    ASSERT_TRUE(w->flush().ok());
  }
  const std::pair<const char*, const char*> expected[] = {
      {"frames.csv",
       "node,frame,retrace,t_present_ns,ms_render,ms_gpu,ms_barrier_wait,ms_vsync_wait,"
       "ms_between_presents,ms_until_displayed,missed_retraces,wake_error_us"},
      {"cluster.csv", "frame,swap_skew_us,split,barrier_latency_us,nodes_in_barrier,late_nodes"},
      {"timing.csv", "node,t_s,clock_offset_error_us,genlock_phase_error_us,genlock_state"},
      {"events.csv", "frame,node,kind,detail"},
  };
  const std::size_t rows[] = {6, 3, 2, 2};
  for (std::size_t i = 0; i < 4; ++i) {
    SCOPED_TRACE(expected[i].first);
    const auto lines = lines_of(read_text(dir / expected[i].first));
    ASSERT_EQ(lines.size(), rows[i] + 1);
    EXPECT_EQ(lines[0], expected[i].second);
    for (const auto& line : lines) EXPECT_EQ(field_count(line), field_count(lines[0])) << line;
  }
}

TEST(ReportWriterTest, RowsUseFixedNumberFormats) {
  EXPECT_EQ(frames_csv_row(frame_record(0, 2, 11.333333), kNames),
            "left,2,4,66666666,22.0000,0.0000,0.5000,11.3333,33.3333,33.2500,0,12.500\n");
  EXPECT_EQ(cluster_csv_row(cluster_record(2, true, 87.6543), kNames), "2,2.000,1,87.654,2,left;right\n");
  EXPECT_EQ(timing_csv_row(sync::TimingRecord{NodeId{1}, 12.0, -0.0001, 3.14159,
                                              sync::GenlockState::kUnlocked},
                           kNames),
            "right,12.000,0.000,3.142,UNLOCKED\n");
}

TEST(ReportWriterTest, MetricThatDoesNotApplyIsAnEmptyCell) {
  const auto row = frames_csv_row(frame_record(1, 1, 5.0), kNames);
  EXPECT_EQ(row, "right,1,2,33333334,22.0000,0.0000,1.5000,5.0000,,33.2500,0,12.500\n");
  auto no_wake = frame_record(1, 2, 5.0);
  no_wake.wake_error_us = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(frames_csv_row(no_wake, kNames),
            "right,2,4,66666667,22.0000,0.0000,1.5000,5.0000,33.3333,33.2500,0,\n");
  auto c = cluster_record(4, false, 0.0);
  c.barrier_latency_us.reset();
  EXPECT_EQ(cluster_csv_row(c, kNames), "4,4.000,0,,2,\n");
}

TEST(ReportWriterTest, TextWithSeparatorsIsQuoted) {
  const auto row = events_csv_row(sync::Event{FrameNumber{7}, NodeId{0}, "late", "said \"hi\", then slept"}, kNames);
  EXPECT_EQ(row, "7,left,late,\"said \"\"hi\"\", then slept\"\n");
  EXPECT_EQ(events_csv_row(sync::Event{FrameNumber{8}, std::nullopt, "stopped", ""}, kNames), "8,,stopped,\n");
}

TEST(ReportWriterTest, UnknownNodeIdIsNamedByNumberAndNotCounted) {
  EXPECT_EQ(frames_csv_row(frame_record(7, 2, 1.0), kNames).rfind("node7,", 0), 0u);
  RunStats stats(kNames);
  stats.add(frame_record(7, 2, 1.0));
  const auto s = stats.summary();
  EXPECT_EQ(s.nodes[0].frames_presented + s.nodes[1].frames_presented, 0u);
}

TEST(ReportWriterTest, SummaryJsonParsesWithTheContractKeys) {
  const auto dir = fresh_dir("summary");
  {
    auto w = ReportWriter::open(dir, kNames);
    ASSERT_TRUE(w.ok()) << w.error().message;
    write_run(*w);
    ASSERT_TRUE(w->write_summary().ok());
  }
  const auto j = nlohmann::json::parse(read_text(dir / "summary.json"));
  EXPECT_EQ(j.at("schema"), "wallsync.summary/1");
  EXPECT_EQ(j.at("true_time_source"), "shared local clock");  // nothing said otherwise
  ASSERT_EQ(j.at("nodes").size(), 2u);
  for (const char* name : {"left", "right"}) {
    SCOPED_TRACE(name);
    const auto& n = j.at("nodes").at(name);
    EXPECT_EQ(n.at("frames_presented"), 3);
    EXPECT_EQ(n.at("missed_retraces"), 1);
    for (const char* metric : {"ms_render", "ms_gpu", "ms_barrier_wait", "ms_vsync_wait",
                               "ms_between_presents", "ms_until_displayed"}) {
      for (const char* key : {"p50", "p95", "p99", "max", "mean"})
        EXPECT_TRUE(n.at(metric).at(key).is_number()) << metric << "." << key;
    }
  }
  EXPECT_EQ(j["nodes"]["left"]["status"], "ok");
  EXPECT_EQ(j["nodes"]["right"]["status"], "dropped");
  // vsync waits 12, 13, 14: nearest-rank p50 is 13, mean 13.
  EXPECT_EQ(j["nodes"]["left"]["ms_vsync_wait"]["p50"], 13.0);
  EXPECT_EQ(j["nodes"]["left"]["ms_vsync_wait"]["max"], 14.0);
  EXPECT_EQ(j["nodes"]["left"]["ms_vsync_wait"]["mean"], 13.0);
  // The first frame's interval does not apply: two values counted.
  EXPECT_EQ(j["nodes"]["left"]["ms_between_presents"]["count"], 2);
  EXPECT_EQ(j["nodes"]["left"]["ms_between_presents"]["p50"], 33.3333);

  const auto& c = j.at("cluster");
  EXPECT_EQ(c.at("split_swaps"), 1);
  EXPECT_EQ(c.at("swap_skew_us").at("max"), 3.0);
  EXPECT_EQ(c.at("swap_skew_us").at("p50"), 2.0);
  EXPECT_EQ(c.at("barrier_latency_us").at("mean"), 200.0);
  for (const char* key : {"p50", "p95", "p99", "max", "mean"}) {
    EXPECT_TRUE(c.at("swap_skew_us").at(key).is_number());
    EXPECT_TRUE(c.at("barrier_latency_us").at(key).is_number());
  }
  ASSERT_EQ(c.at("events").size(), 2u);
  EXPECT_EQ(c["events"][0]["frame"], 2);
  EXPECT_EQ(c["events"][0]["node"], "right");
  EXPECT_EQ(c["events"][0]["kind"], "late");
  EXPECT_TRUE(c["events"][1]["node"].is_null());
  EXPECT_EQ(c["events"][1]["kind"], "stopped");
}

TEST(ReportWriterTest, ASummaryWrittenWhileTheRunGoesOnListsTheFirstEventsOnlyAndSaysSo) {
  // It is written once a second on the master's loop: a run with an event
  // every frame must not copy and serialize all of them each time.
  const auto dir = fresh_dir("interim");
  auto w = ReportWriter::open(dir, kNames);
  ASSERT_TRUE(w.ok()) << w.error().message;
  const std::size_t n = ReportWriter::kInterimSummaryEvents + 44;
  for (std::size_t i = 0; i < n; ++i)
    w->append(sync::Event{sync::FrameNumber{static_cast<std::int64_t>(i)}, config::NodeId{0},
                          "late", ""});
  ASSERT_TRUE(w->write_summary(false).ok());
  auto j = nlohmann::json::parse(read_text(dir / "summary.json"));
  EXPECT_EQ(j.at("complete"), false);
  EXPECT_EQ(j["cluster"]["events"].size(), ReportWriter::kInterimSummaryEvents);
  EXPECT_EQ(j["cluster"]["events_total"], n);
  EXPECT_EQ(j["cluster"]["events"][0]["frame"], 0);
  ASSERT_TRUE(w->write_summary().ok());
  j = nlohmann::json::parse(read_text(dir / "summary.json"));
  EXPECT_EQ(j.at("complete"), true);
  EXPECT_EQ(j["cluster"]["events"].size(), n);
  EXPECT_EQ(j["cluster"]["events_total"], n);
}

TEST(ReportWriterTest, IdenticalRecordsGiveByteIdenticalFiles) {
  const auto a = fresh_dir("same_a");
  const auto b = fresh_dir("same_b");
  for (const auto& dir : {a, b}) {
    auto w = ReportWriter::open(dir, kNames);
    ASSERT_TRUE(w.ok());
    write_run(*w);
    ASSERT_TRUE(w->write_summary().ok());
  }
  for (const char* file : {"frames.csv", "cluster.csv", "timing.csv", "events.csv", "summary.json"}) {
    const auto text = read_text(a / file);
    EXPECT_FALSE(text.empty()) << file;
    EXPECT_EQ(text, read_text(b / file)) << file;
  }
}

TEST(ReportWriterTest, RowsReachTheFileOnFlushWhileTheWriterIsOpen) {
  const auto dir = fresh_dir("flush");
  auto w = ReportWriter::open(dir, kNames);
  ASSERT_TRUE(w.ok());
  EXPECT_EQ(lines_of(read_text(dir / "frames.csv")).size(), 1u);  // the header is there at once
  w->append(frame_record(0, 1, 2.0));
  EXPECT_EQ(lines_of(read_text(dir / "frames.csv")).size(), 1u);
  ASSERT_TRUE(w->flush().ok());
  const auto lines = lines_of(read_text(dir / "frames.csv"));
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[1].rfind("left,1,", 0), 0u);
}

TEST(ReportWriterTest, LargeBuffersAreWrittenWithoutWaitingForFlush) {
  const auto dir = fresh_dir("auto_flush");
  auto w = ReportWriter::open(dir, kNames);
  ASSERT_TRUE(w.ok());
  const auto row = frames_csv_row(frame_record(0, 5, 1.0), kNames);
  const std::size_t rows = ReportWriter::kAutoFlushBytes / row.size() + 1;
  for (std::size_t i = 0; i < rows; ++i) w->append(frame_record(0, 5, 1.0));
  // Header and (at least all but the last) rows are out before any flush().
  EXPECT_GE(lines_of(read_text(dir / "frames.csv")).size(), rows);
  EXPECT_TRUE(w->flush().ok());
  EXPECT_EQ(lines_of(read_text(dir / "frames.csv")).size(), rows + 1);
  EXPECT_EQ(w->stats().summary().nodes[0].frames_presented, rows);
}

TEST(ReportWriterTest, OpeningUnderAFileFailsWithAnErrorNamingThePath) {
  const auto dir = fresh_dir("blocked");
  fs::create_directories(dir);
  std::ofstream(dir / "file") << "x";
  auto w = ReportWriter::open(dir / "file" / "run", kNames);
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.error().code, ErrorCode::kInvalidInput);  // a wrong --out, not a failed write
  EXPECT_NE(w.error().message.find((dir / "file" / "run").string()), std::string::npos)
      << w.error().message;
}

// A full disk takes part of a flush; when there is room again the rest goes
// out, and nothing twice (the whole buffer was written again, after the part).
TEST(ReportWriterTest, AFlushCutShortWritesTheRestOnceWhenThereIsRoom) {
  const fs::path dir = fresh_dir("short_write");
  auto w = ReportWriter::open(dir, kNames);
  ASSERT_TRUE(w) << w.error().to_string();
  std::string expected = frames_csv_header();
  for (std::int64_t f = 0; f < 100; ++f) {
    w->append(frame_record(0, f, 11.0));
    expected += frames_csv_row(frame_record(0, f, 11.0), kNames);
  }
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  rlimit small = old;
  small.rlim_cur = 2000;  // the file may grow to 2000 bytes: a few rows of the 100
  const auto previous = std::signal(SIGXFSZ, SIG_IGN);
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  const Status cut = w->flush();
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, previous);
  ASSERT_FALSE(cut);
  EXPECT_NE(cut.error().message.find("frames.csv"), std::string::npos) << cut.error().message;
  ASSERT_LT(fs::file_size(dir / "frames.csv"), expected.size());
  ASSERT_TRUE(w->flush());
  std::ifstream in(dir / "frames.csv", std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), expected);
}

TEST(ReportWriterTest, SummaryTableNamesEveryNodeAndTheClusterFigures) {
  RunStats stats(kNames);
  for (std::int64_t f = 1; f <= 3; ++f) {
    stats.add(frame_record(0, f, 11.3));
    stats.add(frame_record(1, f, 11.3));
    stats.add(cluster_record(f, f == 2, 50.0));
  }
  stats.add(sync::Event{FrameNumber{2}, NodeId{1}, "dropped", "barrier timeout"});
  stats.set_status(NodeId{1}, "dropped");
  const auto table = format_summary_table(stats.summary());
  EXPECT_NE(table.find("left"), std::string::npos);
  EXPECT_NE(table.find("dropped"), std::string::npos) << table;
  EXPECT_NE(table.find("11.30/11.30"), std::string::npos) << table;
  EXPECT_NE(table.find("split swaps 1"), std::string::npos) << table;
  EXPECT_NE(table.find("frame 2 right dropped: barrier timeout"), std::string::npos) << table;
}

// Events are kept up to kMaxSummaryEvents (all of them were: a node late every
// other frame for a month is millions, held and serialized at the end).
TEST(ReportWriterTest, TheSummaryKeepsTheFirstEventsAndCountsEveryOne) {
  RunStats stats(kNames);
  const std::size_t total = RunStats::kMaxSummaryEvents + 5;
  for (std::size_t i = 0; i < total; ++i)
    stats.add(sync::Event{FrameNumber{static_cast<std::int64_t>(i)}, NodeId{1}, "late", ""});
  const auto s = stats.summary();
  ASSERT_EQ(s.cluster.events.size(), RunStats::kMaxSummaryEvents);
  EXPECT_EQ(s.cluster.events.front().frame, FrameNumber{0});
  EXPECT_EQ(s.cluster.events_total, total);
  const auto table = format_summary_table(s);
  EXPECT_NE(table.find("events: " + std::to_string(total) + "\n"), std::string::npos) << table;
  EXPECT_NE(table.find("... " + std::to_string(total - 20) + " more in events.csv"),
            std::string::npos);
}

TEST(ReportWriterTest, SummaryTableColumnsStayAlignedWithALongStatus) {
  RunStats stats(kNames);
  stats.add(frame_record(0, 1, 11.3));
  stats.add(frame_record(1, 1, 11.3));
  stats.set_status(NodeId{1}, "disconnected");
  const auto table = format_summary_table(stats.summary());
  // Every row's frame count ends where the header's "frames" does.
  std::vector<std::string> lines;
  for (std::size_t at = 0, nl; (nl = table.find('\n', at)) != std::string::npos; at = nl + 1)
    lines.push_back(table.substr(at, nl - at));
  ASSERT_GE(lines.size(), 3u) << table;
  const std::size_t end = lines[0].find("frames") + std::string("frames").size();
  for (int i = 1; i <= 2; ++i) {
    ASSERT_GE(lines[i].size(), end) << table;
    EXPECT_EQ(lines[i][end - 1], '1') << table;
    EXPECT_EQ(lines[i][end], ' ') << table;
  }
}

config::Config config_with_hosts(std::initializer_list<const char*> hosts) {
  config::Config c;
  for (const char* host : hosts) {
    c.nodes.emplace_back();
    c.nodes.back().name = "n" + std::to_string(c.nodes.size() - 1);
    c.nodes.back().host = host;
  }
  return c;
}

TEST(ReportWriterTest, TrueTimesAreOnOneClockOnlyWhenEveryNodeIsLocal) {
  EXPECT_EQ(true_time_source(config_with_hosts({"127.0.0.1", "localhost", "::1", ""})),
            TrueTimeSource::kSharedLocalClock);
  EXPECT_EQ(true_time_source(config_with_hosts({"127.0.0.1", "wall-2", "127.0.0.1"})),
            TrueTimeSource::kNodeMachineClocks);
  EXPECT_EQ(true_time_source(config_with_hosts({"10.0.0.7"})), TrueTimeSource::kNodeMachineClocks);
}

TEST(ReportWriterTest, SummaryOfARunWithRemoteNodesSaysSkewIsNotOnOneClock) {
  const auto local_dir = fresh_dir("all_local");
  const auto remote_dir = fresh_dir("remote");
  const std::pair<fs::path, config::Config> runs[] = {
      {local_dir, config_with_hosts({"127.0.0.1", "localhost"})},
      {remote_dir, config_with_hosts({"127.0.0.1", "wall-2"})}};
  for (const auto& [dir, config] : runs) {
    auto w = ReportWriter::open(dir, kNames);
    ASSERT_TRUE(w.ok()) << w.error().message;
    w->set_true_time_source(true_time_source(config));
    write_run(*w);
    ASSERT_TRUE(w->write_summary().ok());
  }
  const auto local = nlohmann::json::parse(read_text(local_dir / "summary.json"));
  const auto remote = nlohmann::json::parse(read_text(remote_dir / "summary.json"));
  EXPECT_EQ(local.at("true_time_source"), "shared local clock");
  const std::string source = remote.at("true_time_source");
  EXPECT_NE(source.find("other hosts"), std::string::npos) << source;
  EXPECT_NE(source.find("skew"), std::string::npos) << source;
  // The records and every other figure stay the same.
  EXPECT_EQ(remote.at("cluster"), local.at("cluster"));
  EXPECT_EQ(read_text(remote_dir / "frames.csv"), read_text(local_dir / "frames.csv"));
}

TEST(ReportWriterTest, SummaryTableNotesRemoteNodesOnce) {
  RunStats stats(kNames);
  stats.add(cluster_record(1, false, 50.0));
  const std::string note = "nodes on other hosts";
  EXPECT_EQ(format_summary_table(stats.summary()).find(note), std::string::npos);
  stats.set_true_time_source(TrueTimeSource::kNodeMachineClocks);
  const auto table = format_summary_table(stats.summary());
  const std::size_t at = table.find(note);
  ASSERT_NE(at, std::string::npos) << table;
  EXPECT_EQ(table.find(note, at + 1), std::string::npos) << table;
  EXPECT_LT(table.find("swap skew"), at) << table;  // right below the skew it is about
}

TEST(ReportWriterTest, SummaryOfAnEmptyRunStillHasEveryKey) {
  RunStats stats(kNames);
  const auto j = nlohmann::json::parse(summary_json(stats.summary()));
  EXPECT_EQ(j["nodes"]["left"]["frames_presented"], 0);
  // No samples: null, not a 0 that reads as a measurement.
  EXPECT_TRUE(j["nodes"]["left"]["ms_render"]["p99"].is_null());
  EXPECT_EQ(j["nodes"]["left"]["ms_render"]["count"], 0);
  EXPECT_TRUE(j["cluster"]["barrier_latency_us"]["max"].is_null());
  EXPECT_EQ(j["cluster"]["split_swaps"], 0);
  EXPECT_TRUE(j["cluster"]["events"].is_array());
}

// A one-frame run has no frame interval; a wall whose every barrier timed out
// has no barrier latency: the table says "-", not 0.00.
TEST(ReportWriterTest, TheSummaryTableShowsADashForAFigureWithoutSamples) {
  RunStats stats(kNames);
  stats.add(frame_record(0, 1, 11.3));
  sync::ClusterFrameRecord c;
  c.frame = FrameNumber{1};
  c.nodes_presented = 1;
  stats.add(c);  // no barrier latency
  const auto table = format_summary_table(stats.summary());
  EXPECT_NE(table.find("barrier latency -\n"), std::string::npos) << table;
  EXPECT_NE(table.find("       -/-       "), std::string::npos) << table;  // right: nothing at all
  EXPECT_NE(table.find("11.30/11.30"), std::string::npos) << table;        // left's vsync wait
}

}  // namespace
}  // namespace wallsync::master
