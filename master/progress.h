// The live progress line of a running master.
//
// On a terminal one status line is redrawn in place ("\r" + erase to end of
// line); otherwise (a log file, a pipe) a plain line is printed at most once
// per `plain_interval`. The text itself is a pure function of a snapshot, so
// it is tested without a terminal.
// Thread safety: one thread.
#pragma once

#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>

#include "sync/time.h"

namespace wallsync::master {

struct ProgressSnapshot {
  std::int64_t frame = 0;                // frames released so far
  std::optional<std::int64_t> total;     // empty when the run is open-ended or timed
  double elapsed_s = 0.0;
  std::optional<double> total_s;         // for --seconds runs
  double achieved_hz = 0.0;              // frames per second over the last second
  std::optional<double> worst_skew_us;   // worst swap skew over the last second
  std::uint32_t nodes_up = 0;
  std::uint32_t nodes_total = 0;
  std::uint32_t nodes_dropped = 0;       // dropped from the barrier, not yet back
  std::uint32_t nodes_joining = 0;       // connected, not yet in the wall (clock sync, genlock)
  std::uint32_t nodes_absent = 0;        // never in the wall and not connected
};

// "frame 120/600  59.9 Hz  skew max 35 us  nodes 4/4 up, 0 dropped" (", 2 joining", ", 1 absent" when any)
std::string format_progress(const ProgressSnapshot& s);

class ProgressLine {
 public:
  // `tty` decides the style; see stream_is_tty.
  ProgressLine(std::FILE* out, bool tty, sync::Duration plain_interval = std::chrono::seconds(1));

  // Redraws (TTY) or prints when the interval has passed since the last line.
  void update(const ProgressSnapshot& s, sync::TimePoint now);
  // Ends the line on a TTY so what follows starts on a fresh one.
  void finish();
  // Erases the drawn line (TTY) so a log line can be printed; the next update redraws.
  void clear();

  static bool stream_is_tty(std::FILE* f);

 private:
  std::FILE* out_;
  bool tty_;
  sync::Duration plain_interval_;
  std::optional<sync::TimePoint> last_print_;
  bool drawn_ = false;
};

}  // namespace wallsync::master
