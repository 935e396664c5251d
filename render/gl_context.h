// A current-able OpenGL context, headless (EglContext) or windowed (WindowContext).
//
// Every GL call in render/ runs with one of these current on the calling
// thread. Contexts are created with OpenGL 4.5 core, falling back to 3.3 core;
// `version()` says which one was obtained. Creation failures are an Error
// (code kUnavailable) naming everything that was tried.
// Thread safety: a context is current on at most one thread; the owner calls
// make_current() before issuing GL commands from a new thread.
#pragma once

#include <string>

namespace wallsync::render {

struct GlVersion {
  int major = 0;
  int minor = 0;
};

class GlContext {
 public:
  virtual ~GlContext() = default;
  virtual void make_current() = 0;
  // e.g. "EGL surfaceless (Mesa llvmpipe), OpenGL 4.5 core".
  virtual std::string description() const = 0;
  virtual GlVersion version() const = 0;
};

}  // namespace wallsync::render
