// Offscreen render targets: one FBO with an RGBA8 colour texture, a
// DEPTH24_STENCIL8 renderbuffer and, optionally, an R32UI primitive-ID texture.
//
// Colour attachment 0 is the colour texture (a texture, not a renderbuffer,
// so window contexts sharing objects with the render context can blit it);
// attachment 1, when present, holds primitive ids (0 = cleared, see mesh.h).
// SwapChain holds front and back Framebuffers per eye (quad-buffered stereo =
// 2 eyes × front/back, each with its own depth and stencil). swap() exchanges
// front and back: the front is what the display scans out, the back is drawn.
// Requires: a current GL context for every call, the same one that created it.
// Thread safety: none (GL objects belong to one context).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <epoxy/gl.h>

#include "render/image.h"

namespace wallsync::render {

struct FramebufferDesc {
  int width = 0;
  int height = 0;
  bool with_ids = false;  // add the R32UI primitive-ID attachment
};

// The largest width or height the current context can give a Framebuffer
// (the smaller of its texture and renderbuffer limits). Requires: a current context.
int max_framebuffer_size();

class Framebuffer {
 public:
  explicit Framebuffer(const FramebufferDesc& desc);
  ~Framebuffer();
  Framebuffer(Framebuffer&& other) noexcept;
  Framebuffer& operator=(Framebuffer&& other) noexcept;
  Framebuffer(const Framebuffer&) = delete;
  Framebuffer& operator=(const Framebuffer&) = delete;

  int width() const { return desc_.width; }
  int height() const { return desc_.height; }
  bool has_ids() const { return desc_.with_ids; }
  GLuint fbo() const { return fbo_; }
  GLuint color_texture() const { return color_; }

  // Binds for drawing with the full viewport, draw buffers 0 (and 1 with ids).
  void bind() const;
  // Reads colour back (waits for the GPU), top row first, opaque (make_opaque).
  Image read_color() const;
  // Reads primitive ids back, top row first. Requires: has_ids().
  std::vector<std::uint32_t> read_ids() const;

 private:
  void release();
  FramebufferDesc desc_;
  GLuint fbo_ = 0;
  GLuint color_ = 0;
  GLuint ids_ = 0;
  GLuint depth_stencil_ = 0;
};

enum class EyeIndex : int { kLeft = 0, kRight = 1 };

class SwapChain {
 public:
  // `stereo`: two eyes (quad buffering); otherwise one (index kLeft).
  SwapChain(const FramebufferDesc& desc, bool stereo);
  int eye_count() const { return static_cast<int>(eyes_.size()); }
  Framebuffer& back(int eye) { return eyes_.at(eye)[back_]; }
  const Framebuffer& front(int eye) const { return eyes_.at(eye)[1 - back_]; }
  void swap() { back_ = 1 - back_; }

 private:
  std::vector<std::array<Framebuffer, 2>> eyes_;
  int back_ = 0;
};

}  // namespace wallsync::render
