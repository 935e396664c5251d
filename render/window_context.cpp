#include "render/window_context.h"

#include <cstdlib>
#include <cstring>
#include <utility>

#include <GLFW/glfw3.h>
#include <spdlog/spdlog.h>

namespace wallsync::render {
namespace {

std::string g_last_glfw_error;  // GLFW reports errors through a C callback

void on_glfw_error(int code, const char* text) {
  g_last_glfw_error = std::string(text ? text : "unknown") + " (GLFW error " + std::to_string(code) + ")";
}

GLFWwindow* open_window(const WindowDesc& d, GLFWwindow* share, GlVersion v) {
  glfwDefaultWindowHints();
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, v.major);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, v.minor);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_RESIZABLE, GLFW_FALSE);
  glfwWindowHint(GLFW_DEPTH_BITS, 0);
  glfwWindowHint(GLFW_STENCIL_BITS, 0);
  GLFWwindow* w = glfwCreateWindow(d.width, d.height, d.title.c_str(), nullptr, share);
  if (w != nullptr) glfwSetWindowPos(w, d.x, d.y);
  return w;
}

}  // namespace

Result<std::unique_ptr<WindowContext>> WindowContext::create(const std::vector<WindowDesc>& windows) {
  glfwSetErrorCallback(on_glfw_error);
  if (windows.empty()) return make_error(ErrorCode::kInvalidInput, "window context with no windows");
  const char* display = std::getenv("DISPLAY");
  if (glfwInit() != GLFW_TRUE) {
    return make_error(ErrorCode::kUnavailable,
                      "GLFW window context: cannot initialise (" + g_last_glfw_error + "; DISPLAY=" +
                          (display ? display : "unset") + ")");
  }
  std::unique_ptr<WindowContext> out(new WindowContext());
  const GlVersion wanted[] = {{4, 5}, {3, 3}};
  GLFWwindow* first = nullptr;
  for (const GlVersion v : wanted) {
    first = open_window(windows[0], nullptr, v);
    if (first != nullptr) {
      out->version_ = v;
      break;
    }
  }
  if (first == nullptr) {
    glfwTerminate();
    return make_error(ErrorCode::kUnavailable,
                      "GLFW window context: no OpenGL 4.5 or 3.3 core window could be created (" +
                          g_last_glfw_error + ")");
  }
  out->windows_.push_back({first, 0});
  for (std::size_t i = 1; i < windows.size(); ++i) {
    GLFWwindow* w = open_window(windows[i], first, out->version_);
    if (w == nullptr) {
      return make_error(ErrorCode::kUnavailable, "GLFW window context: cannot open window '" +
                                                     windows[i].title + "' (" + g_last_glfw_error + ")");
    }
    out->windows_.push_back({w, 0});
  }
  for (Window& w : out->windows_) {
    glfwMakeContextCurrent(w.handle);
    glfwSwapInterval(0);
    glGenFramebuffers(1, &w.read_fbo);
  }
  glfwMakeContextCurrent(first);
  const char* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  out->description_ = "GLFW window (" + std::string(renderer ? renderer : "unknown renderer") +
                      "), OpenGL " + std::to_string(out->version_.major) + "." +
                      std::to_string(out->version_.minor) + " core, " +
                      std::to_string(windows.size()) + " window(s)";
  spdlog::info("GL context: {}", out->description_);
  return Result<std::unique_ptr<WindowContext>>(std::move(out));
}

WindowContext::~WindowContext() {
  for (Window& w : windows_) {
    glfwMakeContextCurrent(w.handle);
    if (w.read_fbo != 0) glDeleteFramebuffers(1, &w.read_fbo);
  }
  glfwMakeContextCurrent(nullptr);
  for (auto it = windows_.rbegin(); it != windows_.rend(); ++it) glfwDestroyWindow(it->handle);
  glfwTerminate();
}

void WindowContext::make_current() { glfwMakeContextCurrent(windows_.front().handle); }

void WindowContext::present(std::size_t index, GLuint color_texture, int width, int height,
                            Image* readback) {
  // The texture was drawn by the render context; make that work visible to the sharing context.
  make_current();
  glFlush();
  Window& w = windows_.at(index);
  glfwMakeContextCurrent(w.handle);
  int fb_w = 0, fb_h = 0;
  glfwGetFramebufferSize(w.handle, &fb_w, &fb_h);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, w.read_fbo);
  glFramebufferTexture2D(GL_READ_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, color_texture, 0);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  glDrawBuffer(GL_BACK);
  glDisable(GL_SCISSOR_TEST);
  glBlitFramebuffer(0, 0, width, height, 0, 0, fb_w, fb_h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  if (readback != nullptr) {
    Image img(fb_w, fb_h);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    glReadBuffer(GL_BACK);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, fb_w, fb_h, GL_RGBA, GL_UNSIGNED_BYTE, img.rgba.data());
    for (int y = 0; y < fb_h / 2; ++y) {  // GL rows are bottom-up
      std::swap_ranges(img.rgba.begin() + 4 * std::ptrdiff_t(y) * fb_w,
                       img.rgba.begin() + 4 * std::ptrdiff_t(y + 1) * fb_w,
                       img.rgba.begin() + 4 * std::ptrdiff_t(fb_h - 1 - y) * fb_w);
    }
    *readback = std::move(img);
  }
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  glfwSwapBuffers(w.handle);
  glfwPollEvents();
  make_current();
}

}  // namespace wallsync::render
