#include "master/progress.h"

#include <unistd.h>

#include <cmath>

namespace wallsync::master {

std::string format_progress(const ProgressSnapshot& s) {
  char buf[256];
  std::string out;
  if (s.total) {
    std::snprintf(buf, sizeof buf, "frame %lld/%lld", static_cast<long long>(s.frame),
                  static_cast<long long>(*s.total));
  } else if (s.total_s) {
    std::snprintf(buf, sizeof buf, "frame %lld  %.1f/%.1f s", static_cast<long long>(s.frame),
                  s.elapsed_s, *s.total_s);
  } else {
    std::snprintf(buf, sizeof buf, "frame %lld  %.1f s", static_cast<long long>(s.frame), s.elapsed_s);
  }
  out += buf;
  std::snprintf(buf, sizeof buf, "  %.1f Hz", s.achieved_hz);
  out += buf;
  if (s.worst_skew_us && std::isfinite(*s.worst_skew_us)) {
    std::snprintf(buf, sizeof buf, "  skew max %.0f us", *s.worst_skew_us);
  } else {
    std::snprintf(buf, sizeof buf, "  skew max -");
  }
  out += buf;
  std::snprintf(buf, sizeof buf, "  nodes %u/%u up, %u dropped", s.nodes_up, s.nodes_total,
                s.nodes_dropped);
  out += buf;
  if (s.nodes_joining > 0) {
    std::snprintf(buf, sizeof buf, ", %u joining", s.nodes_joining);
    out += buf;
  }
  if (s.nodes_absent > 0) {
    std::snprintf(buf, sizeof buf, ", %u absent", s.nodes_absent);
    out += buf;
  }
  return out;
}

ProgressLine::ProgressLine(std::FILE* out, bool tty, sync::Duration plain_interval)
    : out_(out), tty_(tty), plain_interval_(plain_interval) {}

bool ProgressLine::stream_is_tty(std::FILE* f) { return isatty(fileno(f)) == 1; }

void ProgressLine::update(const ProgressSnapshot& s, sync::TimePoint now) {
  if (tty_) {
    std::fprintf(out_, "\r%s\x1b[K", format_progress(s).c_str());
    std::fflush(out_);
    drawn_ = true;
    return;
  }
  if (last_print_ && now - *last_print_ < plain_interval_) return;
  last_print_ = now;
  std::fprintf(out_, "%s\n", format_progress(s).c_str());
  std::fflush(out_);
}

void ProgressLine::finish() {
  if (tty_ && drawn_) {
    std::fputc('\n', out_);
    std::fflush(out_);
    drawn_ = false;
  }
}

void ProgressLine::clear() {
  if (tty_ && drawn_) {
    std::fputs("\r\x1b[K", out_);
    std::fflush(out_);
    drawn_ = false;
  }
}

}  // namespace wallsync::master
