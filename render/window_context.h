// GLFW windows, one per tile, for nodes that drive real displays.
//
// Window 0's context is the render context (make_current); the other
// windows share objects with it. Rendering still goes to Framebuffer
// objects: present() blits a colour texture into one window's default
// framebuffer and calls glfwSwapBuffers, as the swap of a frame. Swap
// interval is 0: the node's frame loop, not the driver, decides when to swap.
// A window is placed at (x, y), or with `fullscreen` covers monitor
// `monitor` (GLFW's index) in that monitor's current video mode; the tile
// image is then scaled to the monitor by the blit. A monitor index that does
// not exist is an Error (kInvalidInput) naming it and the monitor count.
// Creation needs an X display; without one it fails with an Error
// (kUnavailable) saying so. Only one WindowContext may exist at a time
// (GLFW is process-global).
// Thread safety: the thread that created it must make every call (GLFW).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <epoxy/gl.h>

#include "config/config.h"
#include "config/result.h"
#include "render/gl_context.h"
#include "render/image.h"

struct GLFWwindow;

namespace wallsync::render {

struct WindowDesc {
  std::string title;
  int width = 0;
  int height = 0;
  int x = 0;  // screen position of the window's top-left (windowed only)
  int y = 0;
  int monitor = 0;  // GLFW monitor index (fullscreen only)
  bool fullscreen = false;
};

// A rectangle in screen coordinates.
struct ScreenRect {
  int x = 0;
  int y = 0;
  int width = 0;
  int height = 0;
};

// The windows of `tiles` as the config places them: windowed at
// render.window_origin_px + the tile's canvas position, or at its window_px;
// fullscreen on the tile's monitor, else render.monitor. Fails (kInvalidInput)
// when a position does not fit a screen coordinate.
Result<std::vector<WindowDesc>> window_descs(const config::Config& config,
                                             const std::vector<config::TileId>& tiles);

class WindowContext final : public GlContext {
 public:
  static Result<std::unique_ptr<WindowContext>> create(const std::vector<WindowDesc>& windows);
  ~WindowContext() override;
  WindowContext(const WindowContext&) = delete;
  WindowContext& operator=(const WindowContext&) = delete;

  void make_current() override;
  std::string description() const override { return description_; }
  GlVersion version() const override { return version_; }
  std::size_t window_count() const { return windows_.size(); }
  // Where window `index` is now, as the window system reports it (a window
  // manager may have moved it), and its size in screen coordinates.
  ScreenRect window_rect(std::size_t index) const;
  // Each connected monitor: its position and current video mode size.
  std::vector<ScreenRect> monitors() const;

  // Blits `color_texture` (width × height, made by the render context) into
  // window `index` and swaps that window's buffers. With `readback`, the
  // window's framebuffer is read back (top row first, opaque) just before the swap.
  // Leaves the render context current.
  void present(std::size_t index, GLuint color_texture, int width, int height,
               Image* readback = nullptr);

 private:
  WindowContext() = default;
  struct Window {
    GLFWwindow* handle = nullptr;
    GLuint read_fbo = 0;  // belongs to this window's own context
  };
  std::vector<Window> windows_;
  std::string description_;
  GlVersion version_;
};

}  // namespace wallsync::render
