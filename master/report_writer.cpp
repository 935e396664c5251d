#include "master/report_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <system_error>

#include <nlohmann/json.hpp>

#include "master/launcher.h"

namespace wallsync::master {
namespace {

// Fixed-point, locale-independent; NaN (a metric that does not apply) is empty.
void put_fixed(std::string& out, double v, int decimals) {
  if (std::isnan(v)) return;
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
  std::string_view text(buf, static_cast<std::size_t>(res.ptr - buf));
  // "-0.000" reads as a sign where there is none.
  if (text.front() == '-' && text.find_first_not_of("-0.") == std::string_view::npos)
    text.remove_prefix(1);
  out += text;
}

void put_int(std::string& out, std::int64_t v) { out += std::to_string(v); }

// RFC 4180: quote a cell only when it holds a separator, a quote or a line break.
void put_text(std::string& out, std::string_view s) {
  if (s.find_first_of(",\"\r\n") == std::string_view::npos) {
    out += s;
    return;
  }
  out += '"';
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
}

std::string node_name(config::NodeId id, const std::vector<std::string>& names) {
  if (id.value < names.size()) return names[id.value];
  return "node" + std::to_string(id.value);
}

// Four decimals are below every metric's resolution and keep the JSON readable
// and byte-stable.
double rounded(double v) {
  const double r = std::round(v * 1e4) / 1e4;
  return r == 0.0 ? 0.0 : r;
}

// No samples: null, not a 0 that reads as a measurement (a one-frame run's
// interval, an absent node, a run whose every barrier timed out).
nlohmann::ordered_json stats_json(const sync::StatsSummary& s) {
  nlohmann::ordered_json j;
  if (s.count == 0) {
    for (const char* k : {"p50", "p95", "p99", "max", "mean", "min"}) j[k] = nullptr;
    j["count"] = 0;
    return j;
  }
  j["p50"] = rounded(s.p50);
  j["p95"] = rounded(s.p95);
  j["p99"] = rounded(s.p99);
  j["max"] = rounded(s.max);
  j["mean"] = rounded(s.mean);
  j["min"] = rounded(s.min);
  j["count"] = s.count;
  return j;
}

// "p50/p99" of `s` in ms, or "-" when it has no samples, in the table's 17 columns.
std::string p50_p99(const sync::StatsSummary& s) {
  if (s.count == 0) return "        -/-       ";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%8.2f/%-8.2f", s.p50, s.p99);
  return buf;
}

// " p50 A us, p99 B us" or " -" when `s` has no samples.
std::string us_p50_p99(const sync::StatsSummary& s) {
  if (s.count == 0) return " -";
  char buf[64];
  std::snprintf(buf, sizeof buf, " p50 %.1f us, p99 %.1f us", s.p50, s.p99);
  return buf;
}

std::string format_line(const char* fmt, auto... args) {
  char buf[512];
  const int n = std::snprintf(buf, sizeof buf, fmt, args...);
  if (n < 0) return {};
  return std::string(buf, std::min(static_cast<std::size_t>(n), sizeof buf - 1));
}

}  // namespace

const char* to_string(TrueTimeSource source) {
  switch (source) {
    case TrueTimeSource::kSharedLocalClock:
      return "shared local clock";
    case TrueTimeSource::kNodeMachineClocks:
      break;
  }
  return "each node's machine clock (nodes on other hosts: swap skew, split swaps and retraces "
         "compare unrelated clocks)";
}

TrueTimeSource true_time_source(const config::Config& config) {
  for (const auto& n : config.nodes) {
    if (!is_local_host(n.host)) return TrueTimeSource::kNodeMachineClocks;
  }
  return TrueTimeSource::kSharedLocalClock;
}

// ---- RunStats ---------------------------------------------------------------

RunStats::RunStats(std::vector<std::string> node_names)
    : names_(std::move(node_names)), nodes_(names_.size()) {}

void RunStats::add(const sync::NodeFrameRecord& r) {
  if (r.node.value >= nodes_.size()) return;  // unknown node: nothing to attribute it to
  NodeStats& n = nodes_[r.node.value];
  ++n.frames_presented;
  n.missed_retraces += r.missed_retraces;
  n.ms_render.add(r.ms_render);
  n.ms_gpu.add(r.ms_gpu);
  n.ms_barrier_wait.add(r.ms_barrier_wait);
  n.ms_vsync_wait.add(r.ms_vsync_wait);
  n.ms_between_presents.add(r.ms_between_presents);
  n.ms_until_displayed.add(r.ms_until_displayed);
  n.wake_error_us.add(r.wake_error_us);
}

void RunStats::add(const sync::ClusterFrameRecord& r) {
  ++frames_;
  if (r.split) ++split_swaps_;
  swap_skew_us_.add(r.swap_skew_us);
  if (r.barrier_latency_us) barrier_latency_us_.add(*r.barrier_latency_us);
}

void RunStats::add(const sync::Event& e) {
  ++events_total_;
  if (events_.size() < kMaxSummaryEvents) events_.push_back(e);
}

void RunStats::set_status(config::NodeId node, std::string status) {
  if (node.value < nodes_.size()) nodes_[node.value].status = std::move(status);
}

RunSummary RunStats::summary(std::size_t max_events) const {
  RunSummary s;
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    const NodeStats& n = nodes_[i];
    NodeSummary out;
    out.name = names_[i];
    out.status = n.status;
    out.frames_presented = n.frames_presented;
    out.missed_retraces = n.missed_retraces;
    out.ms_render = n.ms_render.summary();
    out.ms_gpu = n.ms_gpu.summary();
    out.ms_barrier_wait = n.ms_barrier_wait.summary();
    out.ms_vsync_wait = n.ms_vsync_wait.summary();
    out.ms_between_presents = n.ms_between_presents.summary();
    out.ms_until_displayed = n.ms_until_displayed.summary();
    out.wake_error_us = n.wake_error_us.summary();
    s.nodes.push_back(std::move(out));
  }
  s.cluster.frames = frames_;
  s.cluster.swap_skew_us = swap_skew_us_.summary();
  s.cluster.barrier_latency_us = barrier_latency_us_.summary();
  s.cluster.split_swaps = split_swaps_;
  s.cluster.events.assign(events_.begin(), events_.begin() + static_cast<std::ptrdiff_t>(std::min(
                                                                 max_events, events_.size())));
  s.cluster.events_total = events_total_;
  s.true_time_source = true_time_source_;
  return s;
}

// ---- CSV rows -----------------------------------------------------------------

std::string frames_csv_header() {
  return "node,frame,retrace,t_present_ns,ms_render,ms_gpu,ms_barrier_wait,ms_vsync_wait,"
         "ms_between_presents,ms_until_displayed,missed_retraces,wake_error_us\n";
}
std::string cluster_csv_header() {
  return "frame,swap_skew_us,split,barrier_latency_us,nodes_in_barrier,late_nodes\n";
}
std::string timing_csv_header() {
  return "node,t_s,clock_offset_error_us,genlock_phase_error_us,genlock_state\n";
}
std::string events_csv_header() { return "frame,node,kind,detail\n"; }

std::string frames_csv_row(const sync::NodeFrameRecord& r, const std::vector<std::string>& names) {
  std::string out;
  put_text(out, node_name(r.node, names));
  out += ',';
  put_int(out, r.frame.value);
  out += ',';
  put_int(out, r.retrace);
  out += ',';
  put_int(out, r.t_present_ns);
  for (double ms : {r.ms_render, r.ms_gpu, r.ms_barrier_wait, r.ms_vsync_wait,
                    r.ms_between_presents, r.ms_until_displayed}) {
    out += ',';
    put_fixed(out, ms, 4);
  }
  out += ',';
  put_int(out, r.missed_retraces);
  out += ',';
  put_fixed(out, r.wake_error_us, 3);
  out += '\n';
  return out;
}

std::string cluster_csv_row(const sync::ClusterFrameRecord& r,
                            const std::vector<std::string>& names) {
  std::string out;
  put_int(out, r.frame.value);
  out += ',';
  put_fixed(out, r.swap_skew_us, 3);
  out += r.split ? ",1," : ",0,";
  if (r.barrier_latency_us) put_fixed(out, *r.barrier_latency_us, 3);
  out += ',';
  put_int(out, r.nodes_in_barrier);
  out += ',';
  std::string late;
  for (std::size_t i = 0; i < r.late_nodes.size(); ++i) {
    if (i > 0) late += ';';
    late += node_name(r.late_nodes[i], names);
  }
  put_text(out, late);
  out += '\n';
  return out;
}

std::string timing_csv_row(const sync::TimingRecord& r, const std::vector<std::string>& names) {
  std::string out;
  put_text(out, node_name(r.node, names));
  out += ',';
  put_fixed(out, r.t_s, 3);
  out += ',';
  put_fixed(out, r.clock_offset_error_us, 3);
  out += ',';
  put_fixed(out, r.genlock_phase_error_us, 3);
  out += ',';
  out += sync::to_string(r.genlock_state);
  out += '\n';
  return out;
}

std::string events_csv_row(const sync::Event& e, const std::vector<std::string>& names) {
  std::string out;
  put_int(out, e.frame.value);
  out += ',';
  if (e.node) put_text(out, node_name(*e.node, names));
  out += ',';
  put_text(out, e.kind);
  out += ',';
  put_text(out, e.detail);
  out += '\n';
  return out;
}

// ---- summary ------------------------------------------------------------------

std::string summary_json(const RunSummary& summary, bool complete) {
  std::vector<std::string> names;
  for (const auto& n : summary.nodes) names.push_back(n.name);

  nlohmann::ordered_json j;
  j["schema"] = "wallsync.summary/1";
  j["true_time_source"] = to_string(summary.true_time_source);
  j["complete"] = complete;
  nlohmann::ordered_json nodes = nlohmann::ordered_json::object();
  for (const auto& n : summary.nodes) {
    nlohmann::ordered_json o;
    o["status"] = n.status;
    o["frames_presented"] = n.frames_presented;
    o["missed_retraces"] = n.missed_retraces;
    o["ms_render"] = stats_json(n.ms_render);
    o["ms_gpu"] = stats_json(n.ms_gpu);
    o["ms_barrier_wait"] = stats_json(n.ms_barrier_wait);
    o["ms_vsync_wait"] = stats_json(n.ms_vsync_wait);
    o["ms_between_presents"] = stats_json(n.ms_between_presents);
    o["ms_until_displayed"] = stats_json(n.ms_until_displayed);
    o["wake_error_us"] = stats_json(n.wake_error_us);
    nodes[n.name] = std::move(o);
  }
  j["nodes"] = std::move(nodes);

  const ClusterSummary& c = summary.cluster;
  nlohmann::ordered_json cluster;
  cluster["frames"] = c.frames;
  cluster["swap_skew_us"] = stats_json(c.swap_skew_us);
  cluster["barrier_latency_us"] = stats_json(c.barrier_latency_us);
  cluster["split_swaps"] = c.split_swaps;
  nlohmann::ordered_json events = nlohmann::ordered_json::array();
  for (const auto& e : c.events) {
    nlohmann::ordered_json o;
    o["frame"] = e.frame.value;
    o["node"] = e.node ? nlohmann::ordered_json(node_name(*e.node, names)) : nullptr;
    o["kind"] = e.kind;
    o["detail"] = e.detail;
    events.push_back(std::move(o));
  }
  cluster["events"] = std::move(events);
  cluster["events_total"] = c.events_total;
  j["cluster"] = std::move(cluster);
  // Replace invalid UTF-8 (names come from files and peers) instead of throwing.
  return j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

std::string format_summary_table(const RunSummary& summary) {
  std::string out;
  // Columns as wide as the longest name and status ("disconnected"), so rows stay aligned.
  int name_w = 16, status_w = 8;
  for (const auto& n : summary.nodes) {
    name_w = std::max(name_w, static_cast<int>(std::min<std::size_t>(n.name.size(), 64)));
    status_w = std::max(status_w, static_cast<int>(std::min<std::size_t>(n.status.size(), 32)));
  }
  out += format_line("%-*s %-*s %8s %7s %17s %17s %17s\n", name_w, "node", status_w, "status", "frames",
                     "missed", "interval p50/p99", "barrier p50/p99", "vsync p50/p99");
  for (const auto& n : summary.nodes) {
    out += format_line("%-*s %-*s %8llu %7lld %s %s %s\n", name_w, n.name.c_str(), status_w,
                       n.status.c_str(), static_cast<unsigned long long>(n.frames_presented),
                       static_cast<long long>(n.missed_retraces),
                       p50_p99(n.ms_between_presents).c_str(), p50_p99(n.ms_barrier_wait).c_str(),
                       p50_p99(n.ms_vsync_wait).c_str());
  }
  out += "(times in ms)\n";
  const ClusterSummary& c = summary.cluster;
  out += format_line(
      "cluster: %llu frames, swap skew%s%s\n", static_cast<unsigned long long>(c.frames),
      us_p50_p99(c.swap_skew_us).c_str(),
      c.swap_skew_us.count == 0 ? "" : format_line(", max %.1f us", c.swap_skew_us.max).c_str());
  if (summary.true_time_source != TrueTimeSource::kSharedLocalClock)
    out += "         (nodes on other hosts: swap skew and split swaps compare their unrelated "
           "machine clocks)\n";
  out += format_line("         split swaps %llu, barrier latency%s\n",
                     static_cast<unsigned long long>(c.split_swaps),
                     us_p50_p99(c.barrier_latency_us).c_str());
  constexpr std::size_t kShownEvents = 20;
  out += format_line("events: %llu\n", static_cast<unsigned long long>(c.events_total));
  std::vector<std::string> names;
  for (const auto& n : summary.nodes) names.push_back(n.name);
  for (std::size_t i = 0; i < c.events.size() && i < kShownEvents; ++i) {
    const auto& e = c.events[i];
    out += format_line("  frame %lld %s %s%s%s\n", static_cast<long long>(e.frame.value),
                       e.node ? node_name(*e.node, names).c_str() : "-", e.kind.c_str(),
                       e.detail.empty() ? "" : ": ", e.detail.c_str());
  }
  const std::uint64_t shown = std::min<std::uint64_t>(c.events.size(), kShownEvents);
  if (c.events_total > shown)
    out += format_line("  ... %llu more in events.csv\n",
                       static_cast<unsigned long long>(c.events_total - shown));
  return out;
}

// ---- ReportWriter -----------------------------------------------------------

ReportWriter::ReportWriter(std::filesystem::path out_dir, std::vector<std::string> node_names)
    : out_dir_(std::move(out_dir)), stats_(std::move(node_names)) {}

ReportWriter::~ReportWriter() { (void)flush(); }

Status ReportWriter::check_folder(const std::filesystem::path& out_dir) {
  std::error_code ec;
  for (std::filesystem::path p = out_dir; !p.empty(); p = p.parent_path()) {
    const auto type = std::filesystem::status(p, ec).type();
    if (type == std::filesystem::file_type::directory) break;
    if (!ec && type != std::filesystem::file_type::not_found)
      return make_error(ErrorCode::kInvalidInput,
                        "report folder " + out_dir.string() + ": " + p.string() +
                            " is not a folder, expected a folder or a new name");
    if (p == p.parent_path()) break;
  }
  return {};
}

Result<ReportWriter> ReportWriter::open(const std::filesystem::path& out_dir,
                                        std::vector<std::string> node_names) {
  if (Status s = check_folder(out_dir); !s) return s.error();
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec)
    return make_error(ErrorCode::kIo, "cannot create report folder " + out_dir.string() + ": " +
                                          ec.message());
  // Every file opens before any is cut or removed: a run that cannot start
  // (a CSV's name taken by a folder) leaves an earlier run's records whole.
  ReportWriter w(out_dir, std::move(node_names));
  const std::pair<File*, std::string> files[] = {{&w.frames_, frames_csv_header()},
                                                 {&w.cluster_, cluster_csv_header()},
                                                 {&w.timing_, timing_csv_header()},
                                                 {&w.events_, events_csv_header()}};
  const char* names[] = {"frames.csv", "cluster.csv", "timing.csv", "events.csv"};
  for (std::size_t i = 0; i < 4; ++i) {
    File& f = *files[i].first;
    f.path = out_dir / names[i];
    f.fd = Fd(::open(f.path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644));
    if (f.fd.fd < 0)
      return make_error(ErrorCode::kIo,
                        "cannot open " + f.path.string() + " for writing: " +
                            std::error_code(errno, std::generic_category()).message());
  }
  // What an earlier run left here would read as this run's (a run that fails
  // before its end writes no summary).
  for (const char* stale : {"summary.json", "summary.json.tmp", "report.html"}) {
    std::filesystem::remove(out_dir / stale, ec);
    if (ec)
      return make_error(ErrorCode::kIo,
                        "cannot remove " + (out_dir / stale).string() + ": " + ec.message());
  }
  for (const auto& [f, header] : files) {
    if (ftruncate(f->fd.fd, 0) != 0)
      return make_error(ErrorCode::kIo,
                        "cannot empty " + f->path.string() + ": " +
                            std::error_code(errno, std::generic_category()).message());
    f->pending = header;  // only now: the writer's destructor flushes what is pending
  }
  if (Status s = w.flush(); !s) return s.error();
  return w;
}

void ReportWriter::append_row(File& file, const std::string& row) {
  file.pending += row;
  if (file.pending.size() < kAutoFlushBytes) return;
  if (Status s = flush_file(file); !s && deferred_) deferred_ = s;
}

void ReportWriter::append(const sync::NodeFrameRecord& record) {
  append_row(frames_, frames_csv_row(record, stats_.node_names()));
  stats_.add(record);
}
void ReportWriter::append(const sync::ClusterFrameRecord& record) {
  append_row(cluster_, cluster_csv_row(record, stats_.node_names()));
  stats_.add(record);
}
void ReportWriter::append(const sync::TimingRecord& record) {
  append_row(timing_, timing_csv_row(record, stats_.node_names()));
}
void ReportWriter::append(const sync::Event& event) {
  append_row(events_, events_csv_row(event, stats_.node_names()));
  stats_.add(event);
}

ReportWriter::Fd& ReportWriter::Fd::operator=(Fd&& other) noexcept {
  if (this != &other) {
    if (fd >= 0) ::close(fd);
    fd = other.fd;
    other.fd = -1;
  }
  return *this;
}

ReportWriter::Fd::~Fd() {
  if (fd >= 0) ::close(fd);
}

Status ReportWriter::flush_file(File& file) {
  if (file.fd.fd < 0) return {};  // moved from
  // What was written leaves `pending` even when the rest could not be: a
  // retry must not write those bytes twice (a full disk, then room again).
  std::size_t written = 0;
  int error = 0;
  while (written < file.pending.size()) {
    const ssize_t n =
        ::write(file.fd.fd, file.pending.data() + written, file.pending.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      error = n < 0 ? errno : EIO;
      break;
    }
    written += static_cast<std::size_t>(n);
  }
  file.pending.erase(0, written);
  if (error != 0)
    return make_error(ErrorCode::kIo,
                      "cannot write " + file.path.string() + ": " +
                          std::error_code(error, std::generic_category()).message());
  return {};
}

Status ReportWriter::flush() {
  Status first = deferred_;
  deferred_ = Status();
  for (File* f : {&frames_, &cluster_, &timing_, &events_}) {
    Status s = flush_file(*f);
    if (!s && first) first = s;
  }
  return first;
}

Status ReportWriter::write_summary(bool complete) {
  if (Status s = flush(); !s) return s;
  const std::filesystem::path path = out_dir_ / "summary.json";
  const std::filesystem::path tmp = out_dir_ / "summary.json.tmp";
  // While the run goes on, the first events only: this runs on the master's
  // loop once a second, and events.csv holds every one.
  const std::string text =
      summary_json(complete ? stats_.summary() : stats_.summary(kInterimSummaryEvents), complete);
  File f{tmp, Fd(::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644)), text};
  if (f.fd.fd < 0)
    return make_error(ErrorCode::kIo,
                      "cannot open " + tmp.string() + " for writing: " +
                          std::error_code(errno, std::generic_category()).message());
  if (Status s = flush_file(f); !s) return s;
  f.fd = Fd();
  // Rename so a reader never sees half a summary.
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return make_error(ErrorCode::kIo, "cannot write " + path.string() + ": " + ec.message());
  return {};
}

}  // namespace wallsync::master
