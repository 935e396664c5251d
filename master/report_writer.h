// A run's report files, written from records (DESIGN.md, "Report contract").
//
// ReportWriter::open creates the output folder and the files frames.csv (the
// contract's columns, then wake_error_us), cluster.csv, timing.csv (exactly
// the contract's columns) and events.csv (frame,node,kind,detail), each with
// its header line, replacing old ones; an earlier run's summary.json and
// report.html there are removed (launch removes its stitched wall.png), so
// the report files never mix two runs.
// append_* adds a row to a memory buffer and feeds the run's statistics;
// flush() writes the buffers out (the owner calls it at least once a second,
// so a crash loses at most the unflushed rows); a buffer past
// kAutoFlushBytes is written at once, so a long simulated run that appends
// faster than it flushes stays in bounded memory. write_summary() writes
// summary.json (schema "wallsync.summary/1", with "true_time_source" saying
// which clock the true present times behind swap_skew_us, split and retrace
// are on, and "complete": false while the run goes on, when cluster.events
// holds only the first kInterimSummaryEvents of cluster.events_total). Nodes are named in the files
// by their config name (node_names[NodeId]). Number formatting is fixed and locale-independent
// (std::to_chars): `ms_` columns with 4 decimals, `_us` with 3, t_s with 3; a NaN metric ("does not
// apply") is an empty cell. Identical records give byte-identical files.
// RunStats and the functions below are pure: a summary is a function of the
// records alone, so the simulator, the master and the tests share them.
// Thread safety: none; one owner (the master's event loop).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "config/result.h"
#include "sync/frame_record.h"
#include "sync/percentiles.h"

namespace wallsync::master {

// Which clock a run's "true" times (t_present_true_ns, so swap_skew_us, split
// and the retrace column) are on.
// Each node maps its present time through its machine's CLOCK_MONOTONIC and its
// known simulated clock: one shared clock only when every node runs on the
// master's machine. On other hosts the machines' clocks are unrelated, so swap
// skew, split swaps and retraces compare different clocks. kSharedLocalClock
// is the default and also holds for `simulate`, whose virtual true time is
// exact.
enum class TrueTimeSource { kSharedLocalClock, kNodeMachineClocks };
// The summary.json value: "shared local clock" or a phrase naming the caveat.
const char* to_string(TrueTimeSource source);
// kNodeMachineClocks when any node's host is not local (is_local_host, the
// launcher's rule).
TrueTimeSource true_time_source(const config::Config& config);

// Per-node totals and distributions of the per-frame metrics of frames.csv.
struct NodeSummary {
  std::string name;
  std::string status = "ok";  // "ok", "dropped", "crashed", "stopped", ... (latest word)
  std::uint64_t frames_presented = 0;
  std::int64_t missed_retraces = 0;
  sync::StatsSummary ms_render, ms_gpu, ms_barrier_wait, ms_vsync_wait, ms_between_presents,
      ms_until_displayed, wake_error_us;
};

struct ClusterSummary {
  std::uint64_t frames = 0;
  sync::StatsSummary swap_skew_us, barrier_latency_us;
  std::uint64_t split_swaps = 0;
  std::vector<sync::Event> events;  // all of them, or the first ones (events_total says)
  std::uint64_t events_total = 0;
};

struct RunSummary {
  std::vector<NodeSummary> nodes;  // in NodeId order
  ClusterSummary cluster;
  TrueTimeSource true_time_source = TrueTimeSource::kSharedLocalClock;
};

// Accumulates records into a RunSummary with bounded memory (events are kept).
class RunStats {
 public:
  // The summary holds at most this many events, the first ones (events.csv
  // has every one): a node late every other frame for a month makes millions.
  static constexpr std::size_t kMaxSummaryEvents = 10000;

  explicit RunStats(std::vector<std::string> node_names);

  void add(const sync::NodeFrameRecord& record);
  void add(const sync::ClusterFrameRecord& record);
  void add(const sync::Event& event);
  void set_status(config::NodeId node, std::string status);
  void set_true_time_source(TrueTimeSource source) { true_time_source_ = source; }

  const std::vector<std::string>& node_names() const { return names_; }
  // `max_events`: how many of the kept events to copy (the first ones).
  RunSummary summary(std::size_t max_events = SIZE_MAX) const;

 private:
  struct NodeStats {
    std::string status = "ok";
    std::uint64_t frames_presented = 0;
    std::int64_t missed_retraces = 0;
    sync::StreamingStats ms_render, ms_gpu, ms_barrier_wait, ms_vsync_wait, ms_between_presents,
        ms_until_displayed, wake_error_us;
  };
  std::vector<std::string> names_;
  std::vector<NodeStats> nodes_;
  std::uint64_t frames_ = 0;
  std::uint64_t split_swaps_ = 0;
  sync::StreamingStats swap_skew_us_, barrier_latency_us_;
  std::vector<sync::Event> events_;  // the first kMaxSummaryEvents
  std::uint64_t events_total_ = 0;
  TrueTimeSource true_time_source_ = TrueTimeSource::kSharedLocalClock;
};

// The header line and one row of each CSV file, each ending in '\n'. A node id
// without a name prints as "node<id>"; RunStats ignores such records.
std::string frames_csv_header();
std::string cluster_csv_header();
std::string timing_csv_header();
std::string events_csv_header();
std::string frames_csv_row(const sync::NodeFrameRecord& r, const std::vector<std::string>& names);
std::string cluster_csv_row(const sync::ClusterFrameRecord& r,
                            const std::vector<std::string>& names);
std::string timing_csv_row(const sync::TimingRecord& r, const std::vector<std::string>& names);
std::string events_csv_row(const sync::Event& e, const std::vector<std::string>& names);

// summary.json text (2-space indented, ends with '\n'). `complete`: false for
// the summary of a run still going, rewritten as it goes so a crash leaves one.
std::string summary_json(const RunSummary& summary, bool complete = true);
// The end-of-run terminal table: per node frames presented, missed retraces,
// p50/p99 of frame interval, barrier wait and vsync wait; cluster swap skew
// p50/p99/max (with a note when it is not on one shared clock), split swaps,
// barrier latency, events.
std::string format_summary_table(const RunSummary& summary);

class ReportWriter {
 public:
  // A wrong --out, as bad input (kInvalidInput): the folder, or a folder
  // above it, exists and is not a folder.
  static Status check_folder(const std::filesystem::path& out_dir);
  // Errors (kIo) name the path that could not be created or opened;
  // check_folder's are kInvalidInput.
  static Result<ReportWriter> open(const std::filesystem::path& out_dir,
                                   std::vector<std::string> node_names);

  ReportWriter(ReportWriter&&) noexcept = default;
  ReportWriter& operator=(ReportWriter&&) noexcept = default;
  ~ReportWriter();  // flushes

  void append(const sync::NodeFrameRecord& record);
  void append(const sync::ClusterFrameRecord& record);
  void append(const sync::TimingRecord& record);
  void append(const sync::Event& event);
  void set_status(config::NodeId node, std::string status) { stats_.set_status(node, std::move(status)); }
  // Which clock the summary says the true times are on: a run of real
  // processes passes true_time_source(config) right after open; unset, it is
  // kSharedLocalClock.
  void set_true_time_source(TrueTimeSource source) { stats_.set_true_time_source(source); }

  static constexpr std::size_t kAutoFlushBytes = 1 << 20;
  // Events in a summary written while the run goes on (write_summary(false)).
  static constexpr std::size_t kInterimSummaryEvents = 256;

  // Writes buffered rows to the files; an error names the file. An error of an
  // automatic write during append is reported here.
  Status flush();
  // Flushes, then writes summary.json (replacing it) from everything appended.
  Status write_summary(bool complete = true);

  const RunStats& stats() const { return stats_; }
  const std::filesystem::path& out_dir() const { return out_dir_; }

 private:
  // A file descriptor, closed with its owner. Rows go out with write(2),
  // whose counts are exact: stdio took bytes it then lost on a full disk.
  struct Fd {
    int fd = -1;
    Fd() = default;
    explicit Fd(int f) : fd(f) {}
    Fd(Fd&& other) noexcept : fd(other.fd) { other.fd = -1; }
    Fd& operator=(Fd&& other) noexcept;
    ~Fd();
  };
  struct File {
    std::filesystem::path path;
    Fd fd;
    std::string pending;  // not yet written
  };
  ReportWriter(std::filesystem::path out_dir, std::vector<std::string> node_names);
  static Status flush_file(File& file);
  void append_row(File& file, const std::string& row);

  std::filesystem::path out_dir_;
  RunStats stats_;
  File frames_, cluster_, timing_, events_;
  Status deferred_;  // first failure of an automatic write
};

}  // namespace wallsync::master
