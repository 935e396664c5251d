#include "render/gpu_timer.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

namespace wallsync::render {

GpuTimer::~GpuTimer() {
  if (!pool_.empty()) glDeleteQueries(static_cast<GLsizei>(pool_.size()), pool_.data());
}

GLuint GpuTimer::query(std::size_t index) {
  while (pool_.size() <= index) {
    GLuint q = 0;
    glGenQueries(1, &q);
    pool_.push_back(q);
  }
  return pool_[index];
}

void GpuTimer::begin(const std::string& pass, const std::string& view, int eye) {
  if (open_) {
    std::fprintf(stderr, "wallsync: bug: nested GPU timer for pass %s\n", pass.c_str());
    std::abort();
  }
  pending_.push_back({pass, view, eye, 0.0});
  open_ = true;
  if (serialize_) {
    glFinish();  // the previous bracket's work is not counted here
    cpu_begin_ = std::chrono::steady_clock::now();
    return;
  }
  glQueryCounter(query(2 * pending_.size() - 2), GL_TIMESTAMP);
}

void GpuTimer::end() {
  open_ = false;
  if (serialize_) {
    glFinish();
    pending_.back().ms_gpu =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - cpu_begin_).count();
    return;
  }
  glQueryCounter(query(2 * pending_.size() - 1), GL_TIMESTAMP);
}

std::vector<GpuTime> GpuTimer::collect() {
  for (std::size_t i = 0; i < pending_.size() && !serialize_; ++i) {
    GLuint64 t0 = 0, t1 = 0;
    glGetQueryObjectui64v(pool_[2 * i], GL_QUERY_RESULT, &t0);
    glGetQueryObjectui64v(pool_[2 * i + 1], GL_QUERY_RESULT, &t1);
    pending_[i].ms_gpu = t1 > t0 ? static_cast<double>(t1 - t0) * 1e-6 : 0.0;
  }
  std::vector<GpuTime> out;
  out.swap(pending_);
  return out;
}

}  // namespace wallsync::render
