#include "render/gpu_timer.h"

#include <cstdio>
#include <cstdlib>

namespace wallsync::render {

GpuTimer::~GpuTimer() {
  if (!pool_.empty()) glDeleteQueries(static_cast<GLsizei>(pool_.size()), pool_.data());
}

void GpuTimer::begin(const std::string& pass, const std::string& view, int eye) {
  if (open_) {
    std::fprintf(stderr, "wallsync: bug: nested GPU timer for pass %s\n", pass.c_str());
    std::abort();
  }
  if (pending_.size() == pool_.size()) {
    GLuint q = 0;
    glGenQueries(1, &q);
    pool_.push_back(q);
  }
  glBeginQuery(GL_TIME_ELAPSED, pool_[pending_.size()]);
  pending_.push_back({pass, view, eye, 0.0});
  open_ = true;
}

void GpuTimer::end() {
  glEndQuery(GL_TIME_ELAPSED);
  open_ = false;
}

std::vector<GpuTime> GpuTimer::collect() {
  for (std::size_t i = 0; i < pending_.size(); ++i) {
    GLuint64 ns = 0;
    glGetQueryObjectui64v(pool_[i], GL_QUERY_RESULT, &ns);
    pending_[i].ms_gpu = static_cast<double>(ns) * 1e-6;
  }
  std::vector<GpuTime> out;
  out.swap(pending_);
  return out;
}

}  // namespace wallsync::render
