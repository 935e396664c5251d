// GL timer queries (GL_TIME_ELAPSED) around passes.
//
// begin()/end() bracket one pass (no nesting: GL allows one elapsed-time
// query at a time); collect() waits for every bracket of the frame and
// returns them in order, then recycles the query objects. Waiting at the end
// of the frame is a deliberate simplicity: render() already ends in a GPU
// sync before the node reports Ready.
// Requires: a current GL context. Thread safety: none.
#pragma once

#include <string>
#include <vector>

#include <epoxy/gl.h>

namespace wallsync::render {

struct GpuTime {
  std::string pass;
  std::string view;
  int eye = 0;
  double ms_gpu = 0.0;
};

class GpuTimer {
 public:
  GpuTimer() = default;
  ~GpuTimer();
  GpuTimer(const GpuTimer&) = delete;
  GpuTimer& operator=(const GpuTimer&) = delete;

  void begin(const std::string& pass, const std::string& view, int eye);
  void end();
  std::vector<GpuTime> collect();

 private:
  std::vector<GLuint> pool_;
  std::vector<GpuTime> pending_;
  bool open_ = false;
};

}  // namespace wallsync::render
