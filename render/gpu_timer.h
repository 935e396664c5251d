// GPU timestamps (glQueryCounter, GL_TIMESTAMP) around passes.
//
// begin()/end() bracket one pass; collect() waits for every bracket of the
// frame and returns them in order, then recycles the query objects. Waiting
// at the end of the frame is a deliberate simplicity: render() already ends
// in a GPU sync before the node reports Ready.
// Timestamps, not GL_TIME_ELAPSED: Mesa's llvmpipe reports a bogus elapsed
// time for a bracket that holds only a clear (its deferred rasteriser never
// starts the query). llvmpipe also bins commands and rasterises them later,
// so without `serialize` a pass's time there is its binning, and the
// rasterisation lands in whichever bracket is open at the flush. With
// `serialize` each bracket starts and ends with glFinish and its time is the
// steady-clock time between the two: every pass's real GPU time on any
// driver, llvmpipe included (at the cost of overlap between passes).
// Requires: a current GL context. Thread safety: none.
#pragma once

#include <chrono>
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

  void set_serialize(bool serialize) { serialize_ = serialize; }
  void begin(const std::string& pass, const std::string& view, int eye);
  void end();
  std::vector<GpuTime> collect();

 private:
  GLuint query(std::size_t index);
  std::vector<GLuint> pool_;
  std::vector<GpuTime> pending_;
  bool open_ = false;
  bool serialize_ = false;
  std::chrono::steady_clock::time_point cpu_begin_;
};

}  // namespace wallsync::render
