// Readers for the non-spatial sections: cluster, display, sync, nodes,
// render, report, simulation (the wall, viewer and scene are in
// section_readers_space.cpp).
#include <limits>

#include "config/section_readers.h"

namespace wallsync::config {

namespace {

bool is_host_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
         c == '-' || c == '_' || c == ':' || c == '%';
}

// A host name or address: it is substituted into shell commands, so no spaces
// or shell metacharacters.
void check_host(TableReader& t, std::string_view key, const std::string& host) {
  bool ok = !host.empty() && host.size() <= 253;
  for (char c : host) ok = ok && is_host_char(c);
  if (!ok) {
    t.fail(key, t.key_path(key) + " = \"" + host +
                    "\" is not a host name or address, expected letters, digits and . - _ : %");
  }
}

// Only {host}, {command}, {quoted_command} and {node} are substituted, and one
// of the two command forms must appear.
void check_launch_command(TableReader& t, const std::string& command) {
  bool has_command = false;
  for (std::size_t i = command.find('{'); i != std::string::npos; i = command.find('{', i + 1)) {
    const std::size_t end = command.find('}', i);
    const std::string field =
        end == std::string::npos ? command.substr(i) : command.substr(i, end - i + 1);
    if (field == "{command}" || field == "{quoted_command}") {
      has_command = true;
    } else if (field != "{host}" && field != "{node}") {
      t.fail("launch_command",
             "cluster.launch_command has unknown placeholder '" + field +
                 "', expected only {host}, {command}, {quoted_command} and {node}");
      return;
    }
  }
  if (!has_command) {
    t.fail("launch_command",
           "cluster.launch_command has no {command}, expected a template that runs {command} "
           "or {quoted_command}");
  }
}

}  // namespace

bool is_valid_name(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '.' || c == '-';
    if (!ok) return false;
  }
  return true;
}

void read_cluster(TableReader& root, ClusterConfig& cluster) {
  const toml::table* table = root.table("cluster", Need::kRequired);
  if (!table) return;
  TableReader t(
      *table, "cluster", root.diag(),
      {"name", "master_host", "master_port", "token", "launch_command", "handshake_timeout_ms"});
  if (t.read_string("name", cluster.name, Need::kRequired) && !is_valid_name(cluster.name)) {
    t.fail("name", "cluster.name = \"" + cluster.name +
                       "\" is not a valid name, expected 1-64 of letters, digits, _ . -");
  }
  if (t.read_string("master_host", cluster.master_host)) {
    check_host(t, "master_host", cluster.master_host);
  }
  t.read_int_as("master_port", cluster.master_port, 1, 65535);
  t.read_string("token", cluster.token, Need::kOptional, /*allow_empty=*/true);
  if (t.read_string("launch_command", cluster.launch_command)) {
    check_launch_command(t, cluster.launch_command);
  }
  t.read_int("handshake_timeout_ms", cluster.handshake_timeout_ms, 1, 600000, "ms");
}

void read_display(TableReader& root, DisplayConfig& display) {
  const toml::table* table = root.table("display", Need::kRequired);
  if (!table) return;
  TableReader t(*table, "display", root.diag(),
                {"refresh_hz", "resolution", "stereo", "eye_separation_m"});
  t.read_double("refresh_hz", display.refresh_hz, Range{0.1, 1000.0, false, false, "Hz"},
                Need::kRequired);
  std::int64_t w = 0, h = 0;
  if (t.read_int_pair("resolution", w, h, 1, 16384, "px", Need::kRequired)) {
    display.width_px = static_cast<std::uint32_t>(w);
    display.height_px = static_cast<std::uint32_t>(h);
  }
  t.read_choice("stereo", display.stereo,
                {{"mono", StereoMode::kMono}, {"quad", StereoMode::kQuad}});
  t.read_double("eye_separation_m", display.eye_separation_m, Range{0.0, 1.0, false, false, "m"});
}

void read_sync(TableReader& root, SyncConfig& sync) {
  const toml::table* table = root.table("sync");
  if (!table) return;
  TableReader t(*table, "sync", root.diag(),
                {"swaplock", "genlock", "barrier_timeout_ms", "late_policy", "swap_margin_us",
                 "clock_sync_interval_ms", "genlock_max_slew_ppm", "swap_poll_us",
                 "keep_cpus_awake"});
  t.read_bool("swaplock", sync.swaplock);
  t.read_bool("genlock", sync.genlock);
  t.read_int("barrier_timeout_ms", sync.barrier_timeout_ms, 1, 60000, "ms");
  t.read_choice(
      "late_policy", sync.late_policy,
      {{"drop", LatePolicy::kDrop}, {"wait", LatePolicy::kWait}, {"stop", LatePolicy::kStop}});
  t.read_int("swap_margin_us", sync.swap_margin_us, 0, 1000000, "us");
  t.read_int("clock_sync_interval_ms", sync.clock_sync_interval_ms, 1, 60000, "ms");
  t.read_int("swap_poll_us", sync.swap_poll_us, 0, 5000, "us");
  t.read_bool("keep_cpus_awake", sync.keep_cpus_awake);
  t.read_double("genlock_max_slew_ppm", sync.genlock_max_slew_ppm,
                Range{0.0, 100000.0, true, false, "ppm"});
}

void read_nodes(TableReader& root, std::vector<NodeConfig>& nodes, NameRefs& refs) {
  const auto tables = root.table_array("node", Need::kRequired);
  for (std::size_t i = 0; i < tables.size(); ++i) {
    const std::string path = "node[" + std::to_string(i) + "]";
    TableReader t(*tables[i], path, root.diag(),
                  {"name", "host", "tiles", "clock_offset_ms", "clock_drift_ppm",
                   "display_drift_ppm", "display_phase_ms", "render_ms", "render_jitter_ms"});
    NodeConfig node;
    node.where = t.where();
    if (t.read_string("name", node.name, Need::kRequired)) {
      node.where = t.where("name");
      if (!is_valid_name(node.name)) {
        t.fail("name", path + ".name = \"" + node.name +
                           "\" is not a valid name, expected 1-64 of letters, digits, _ . -");
      }
    }
    if (t.read_string("host", node.host)) check_host(t, "host", node.host);
    std::vector<LocatedString> tiles;
    if (t.read_string_list("tiles", tiles, Need::kRequired) && tiles.empty()) {
      t.fail("tiles", path + ".tiles is empty, expected at least one tile name");
    }
    t.read_double("clock_offset_ms", node.clock_offset_ms,
                  Range{-86400000.0, 86400000.0, false, false, "ms"});
    t.read_double("clock_drift_ppm", node.clock_drift_ppm,
                  Range{-1000.0, 1000.0, false, false, "ppm"});
    t.read_double("display_drift_ppm", node.display_drift_ppm,
                  Range{-1000.0, 1000.0, false, false, "ppm"});
    t.read_double("display_phase_ms", node.display_phase_ms,
                  Range{-1000.0, 1000.0, false, false, "ms"});
    t.read_double("render_ms", node.render_ms, Range{0.0, 10000.0, false, false, "ms"});
    t.read_double("render_jitter_ms", node.render_jitter_ms,
                  Range{0.0, 10000.0, false, false, "ms"});
    nodes.push_back(std::move(node));
    refs.node_tiles.push_back(std::move(tiles));
  }
  if (tables.empty() && root.has("node")) {
    root.fail("node", "node is an empty array, expected at least one [[node]]");
  }
}

void read_render(TableReader& root, RenderConfig& render) {
  const toml::table* table = root.table("render");
  if (!table) return;
  TableReader t(*table, "render", root.diag(),
                {"backend", "context", "save_every_frames", "fullscreen", "monitor",
                 "window_origin_px"});
  t.read_choice("backend", render.backend,
                {{"null", RenderBackend::kNull}, {"gl", RenderBackend::kGl}});
  t.read_choice("context", render.context,
                {{"headless", ContextKind::kHeadless}, {"window", ContextKind::kWindow}});
  t.read_int_as("save_every_frames", render.save_every_frames, 0, 1000000, "frames");
  t.read_bool("fullscreen", render.fullscreen);
  t.read_int_as("monitor", render.monitor, 0, kMaxMonitor);
  t.read_int_pair("window_origin_px", render.window_origin_x_px, render.window_origin_y_px,
                  -kMaxScreenPx, kMaxScreenPx, "px");
}

void read_report(TableReader& root, ReportConfig& report) {
  const toml::table* table = root.table("report");
  if (!table) return;
  TableReader t(*table, "report", root.diag(), {"out_dir", "flush_interval_ms"});
  t.read_string("out_dir", report.out_dir);
  // DESIGN.md: records reach the disk at least once a second.
  t.read_int("flush_interval_ms", report.flush_interval_ms, 1, 1000, "ms");
}

void read_simulation(TableReader& root, SimulationConfig& simulation, NameRefs& refs) {
  const toml::table* table = root.table("simulation");
  if (!table) return;
  TableReader t(
      *table, "simulation", root.diag(),
      {"link_latency_us", "link_jitter_us", "spike_probability", "spike_ms", "seed", "fault"});
  t.read_double("link_latency_us", simulation.link_latency_us, Range{0.0, 1e7, false, false, "us"});
  t.read_double("link_jitter_us", simulation.link_jitter_us, Range{0.0, 1e7, false, false, "us"});
  t.read_double("spike_probability", simulation.spike_probability, Range{0.0, 1.0});
  t.read_double("spike_ms", simulation.spike_ms, Range{0.0, 1e5, false, false, "ms"});
  t.read_int_as("seed", simulation.seed, 0, std::numeric_limits<std::int64_t>::max());
  const auto faults = t.table_array("fault");
  for (std::size_t i = 0; i < faults.size(); ++i) {
    const std::string path = "simulation.fault[" + std::to_string(i) + "]";
    TableReader f(*faults[i], path, root.diag(), {"kind", "node", "at_s", "duration_s", "step_ms"});
    FaultConfig fault;
    f.read_choice("kind", fault.kind,
                  {{"crash", FaultKind::kCrash},
                   {"stall", FaultKind::kStall},
                   {"restart", FaultKind::kRestart},
                   {"clock_step", FaultKind::kClockStep}},
                  Need::kRequired);
    LocatedString node;
    if (f.read_string("node", node.text, Need::kRequired)) node.where = f.where("node");
    f.read_double("at_s", fault.at_s, Range{0.0, 1e7, false, false, "s"}, Need::kRequired);
    const bool timed = fault.kind == FaultKind::kStall || fault.kind == FaultKind::kRestart;
    f.read_double("duration_s", fault.duration_s,
                  timed ? Range{0.0, 1e7, true, false, "s"} : Range{0.0, 1e7, false, false, "s"},
                  timed ? Need::kRequired : Need::kOptional);
    const bool step = fault.kind == FaultKind::kClockStep;
    if (f.read_double("step_ms", fault.step_ms, Range{-1e7, 1e7, false, false, "ms"},
                      step ? Need::kRequired : Need::kOptional) &&
        step && fault.step_ms == 0.0) {
      f.fail("step_ms", path + ".step_ms = 0 does nothing, expected a non-zero clock step");
    }
    simulation.faults.push_back(fault);
    refs.fault_nodes.push_back(std::move(node));
  }
}

}  // namespace wallsync::config
