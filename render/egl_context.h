// Headless OpenGL through EGL, without any window system.
//
// Platform choice, first that works: the EGL device platform
// (EGL_EXT_platform_device, e.g. NVIDIA), Mesa's surfaceless platform
// (EGL_MESA_platform_surfaceless, e.g. llvmpipe), then the default display.
// The context has no default framebuffer: render into Framebuffer objects.
// Thread safety: see GlContext.
#pragma once

#include <memory>
#include <string>

#include <epoxy/egl.h>

#include "config/result.h"
#include "render/gl_context.h"

namespace wallsync::render {

class EglContext final : public GlContext {
 public:
  // Creates a context and makes it current on the calling thread.
  static Result<std::unique_ptr<EglContext>> create();
  ~EglContext() override;
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  void make_current() override;
  std::string description() const override { return description_; }
  GlVersion version() const override { return version_; }

 private:
  EglContext() = default;
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
  std::string description_;
  GlVersion version_;
};

}  // namespace wallsync::render
