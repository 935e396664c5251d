#include "render/window_context.h"

#include <cstdlib>
#include <cstring>
#include <limits>
#include <optional>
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
  if (!d.fullscreen) {
    GLFWwindow* w = glfwCreateWindow(d.width, d.height, d.title.c_str(), nullptr, share);
    if (w != nullptr) glfwSetWindowPos(w, d.x, d.y);
    return w;
  }
  // Asking for the monitor's current mode keeps GLFW from switching modes.
  int count = 0;
  GLFWmonitor* monitor = glfwGetMonitors(&count)[d.monitor];
  const GLFWvidmode* mode = glfwGetVideoMode(monitor);
  if (mode == nullptr) return nullptr;
  glfwWindowHint(GLFW_RED_BITS, mode->redBits);
  glfwWindowHint(GLFW_GREEN_BITS, mode->greenBits);
  glfwWindowHint(GLFW_BLUE_BITS, mode->blueBits);
  glfwWindowHint(GLFW_REFRESH_RATE, mode->refreshRate);
  return glfwCreateWindow(mode->width, mode->height, d.title.c_str(), monitor, share);
}

// The first fullscreen window whose monitor does not exist, as an error.
std::optional<Error> check_monitors(const std::vector<WindowDesc>& windows) {
  int count = 0;
  glfwGetMonitors(&count);
  for (const WindowDesc& d : windows) {
    if (!d.fullscreen || (d.monitor >= 0 && d.monitor < count)) continue;
    const std::string have = count == 0   ? "no monitors"
                             : count == 1 ? "1 monitor (index 0)"
                                          : std::to_string(count) + " monitors (indices 0-" +
                                                std::to_string(count - 1) + ")";
    return make_error(ErrorCode::kInvalidInput,
                      "GLFW window context: window '" + d.title + "' is fullscreen on monitor " +
                          std::to_string(d.monitor) + ", but the display has " + have);
  }
  return std::nullopt;
}

// A config position as a screen coordinate, if it fits one.
std::optional<int> screen_coordinate(std::int64_t v) {
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) {
    return std::nullopt;
  }
  return static_cast<int>(v);
}

}  // namespace

Result<std::vector<WindowDesc>> window_descs(const config::Config& config,
                                             const std::vector<config::TileId>& tiles) {
  const config::RenderConfig& r = config.render;
  std::vector<WindowDesc> descs;
  for (const config::TileId id : tiles) {
    const config::TileConfig& t = config.tile(id);
    const std::int64_t x = t.has_window_px ? t.window_x_px : r.window_origin_x_px + t.canvas_x_px;
    const std::int64_t y = t.has_window_px ? t.window_y_px : r.window_origin_y_px + t.canvas_y_px;
    const std::optional<int> sx = screen_coordinate(x);
    const std::optional<int> sy = screen_coordinate(y);
    if (!sx || !sy) {
      return make_error(ErrorCode::kInvalidInput,
                        "tile '" + t.name + "' window position (" + std::to_string(x) + ", " +
                            std::to_string(y) + ") does not fit a screen coordinate",
                        t.where);
    }
    descs.push_back({"wallsync " + t.name, static_cast<int>(config.display.width_px),
                     static_cast<int>(config.display.height_px), *sx, *sy,
                     t.monitor >= 0 ? t.monitor : r.monitor, r.fullscreen});
  }
  return descs;
}

Result<std::unique_ptr<WindowContext>> WindowContext::create(const std::vector<WindowDesc>& windows) {
  glfwSetErrorCallback(on_glfw_error);
  if (windows.empty()) return make_error(ErrorCode::kInvalidInput, "window context with no windows");
  const char* display = std::getenv("DISPLAY");
  if (glfwInit() != GLFW_TRUE) {
    return make_error(ErrorCode::kUnavailable,
                      "GLFW window context: cannot initialise (" + g_last_glfw_error + "; DISPLAY=" +
                          (display ? display : "unset") + ")");
  }
  if (std::optional<Error> bad = check_monitors(windows)) {
    glfwTerminate();
    return *bad;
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

ScreenRect WindowContext::window_rect(std::size_t index) const {
  GLFWwindow* w = windows_.at(index).handle;
  ScreenRect rect;
  glfwGetWindowPos(w, &rect.x, &rect.y);
  glfwGetWindowSize(w, &rect.width, &rect.height);
  return rect;
}

std::vector<ScreenRect> WindowContext::monitors() const {
  int count = 0;
  GLFWmonitor** list = glfwGetMonitors(&count);
  std::vector<ScreenRect> out;
  for (int i = 0; i < count; ++i) {
    ScreenRect rect;
    glfwGetMonitorPos(list[i], &rect.x, &rect.y);
    if (const GLFWvidmode* mode = glfwGetVideoMode(list[i])) {
      rect.width = mode->width;
      rect.height = mode->height;
    }
    out.push_back(rect);
  }
  return out;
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
    make_opaque(img);  // the blit copies the texture's alpha when the window has one
    *readback = std::move(img);
  }
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  glfwSwapBuffers(w.handle);
  glfwPollEvents();
  make_current();
}

}  // namespace wallsync::render
