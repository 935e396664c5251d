#include "render/egl_context.h"

#include <cstring>
#include <utility>
#include <vector>

#include <epoxy/gl.h>
#include <spdlog/spdlog.h>

namespace wallsync::render {
namespace {

bool has_extension(const char* list, const char* name) {
  if (list == nullptr) return false;
  const std::size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n) {
    const bool starts = p == list || p[-1] == ' ';
    const bool ends = p[n] == '\0' || p[n] == ' ';
    if (starts && ends) return true;
  }
  return false;
}

struct Candidate {
  std::string name;
  EGLDisplay display = EGL_NO_DISPLAY;
};

// Displays in order of preference; a platform is tried only if the client
// extensions announce it.
std::vector<Candidate> candidate_displays(std::string& tried) {
  std::vector<Candidate> out;
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (has_extension(client, "EGL_EXT_platform_device") &&
      has_extension(client, "EGL_EXT_device_enumeration")) {
    EGLDeviceEXT devices[8];
    EGLint count = 0;
    if (eglQueryDevicesEXT(8, devices, &count) == EGL_TRUE) {
      for (EGLint i = 0; i < count; ++i) {
        // Mesa exposes a software device too; the surfaceless path covers it.
        const char* dev_ext = eglQueryDeviceStringEXT(devices[i], EGL_EXTENSIONS);
        if (has_extension(dev_ext, "EGL_MESA_device_software")) continue;
        EGLDisplay d = eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
        if (d != EGL_NO_DISPLAY) out.push_back({"EGL device " + std::to_string(i), d});
      }
    }
    tried += "device platform; ";
  }
  if (has_extension(client, "EGL_MESA_platform_surfaceless")) {
    EGLDisplay d = eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY,
                                            nullptr);
    if (d != EGL_NO_DISPLAY) out.push_back({"EGL surfaceless", d});
    tried += "surfaceless platform; ";
  }
  EGLDisplay d = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  if (d != EGL_NO_DISPLAY) out.push_back({"EGL default display", d});
  tried += "default display";
  return out;
}

EGLContext create_core_context(EGLDisplay display, int major, int minor) {
  const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION, major,
                            EGL_CONTEXT_MINOR_VERSION, minor,
                            EGL_CONTEXT_OPENGL_PROFILE_MASK,
                            EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                            EGL_NONE};
  return eglCreateContext(display, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attribs);
}

}  // namespace

Result<std::unique_ptr<EglContext>> EglContext::create() {
  std::string tried;
  std::vector<Candidate> candidates = candidate_displays(tried);
  for (Candidate& c : candidates) {
    EGLint egl_major = 0, egl_minor = 0;
    if (eglInitialize(c.display, &egl_major, &egl_minor) != EGL_TRUE) continue;
    const char* ext = eglQueryString(c.display, EGL_EXTENSIONS);
    // Without these the context could not be current without a surface.
    if (!has_extension(ext, "EGL_KHR_surfaceless_context") ||
        !has_extension(ext, "EGL_KHR_no_config_context") ||
        eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
      eglTerminate(c.display);
      continue;
    }
    const GlVersion wanted[] = {{4, 5}, {3, 3}};
    for (const GlVersion v : wanted) {
      EGLContext ctx = create_core_context(c.display, v.major, v.minor);
      if (ctx == EGL_NO_CONTEXT) continue;
      if (eglMakeCurrent(c.display, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx) != EGL_TRUE) {
        eglDestroyContext(c.display, ctx);
        continue;
      }
      std::unique_ptr<EglContext> out(new EglContext());
      out->display_ = c.display;
      out->context_ = ctx;
      out->version_ = v;
      const char* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
      out->description_ = c.name + " (" + (renderer ? renderer : "unknown renderer") +
                          "), OpenGL " + std::to_string(v.major) + "." +
                          std::to_string(v.minor) + " core";
      spdlog::info("GL context: {}", out->description_);
      return Result<std::unique_ptr<EglContext>>(std::move(out));
    }
    eglTerminate(c.display);
  }
  return make_error(ErrorCode::kUnavailable,
                    "no headless OpenGL 4.5 or 3.3 core context could be created (tried EGL " +
                        tried + ")");
}

EglContext::~EglContext() {
  if (display_ == EGL_NO_DISPLAY) return;
  eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  if (context_ != EGL_NO_CONTEXT) eglDestroyContext(display_, context_);
  // The display is shared process-wide by EGL; terminating it would break
  // other live contexts on the same display, so it is left initialised.
}

void EglContext::make_current() {
  eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_);
}

}  // namespace wallsync::render
