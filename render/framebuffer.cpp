#include "render/framebuffer.h"

#include <algorithm>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <utility>

namespace wallsync::render {
namespace {

GLuint make_texture(GLenum internal, int w, int h) {
  GLuint tex = 0;
  glGenTextures(1, &tex);
  glBindTexture(GL_TEXTURE_2D, tex);
  glTexStorage2D(GL_TEXTURE_2D, 1, internal, w, h);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glBindTexture(GL_TEXTURE_2D, 0);
  return tex;
}

template <typename T>
void flip_rows(std::vector<T>& data, int row_elems, int rows) {
  std::vector<T> tmp(row_elems);
  for (int y = 0; y < rows / 2; ++y) {
    T* a = data.data() + std::size_t(y) * row_elems;
    T* b = data.data() + std::size_t(rows - 1 - y) * row_elems;
    std::memcpy(tmp.data(), a, sizeof(T) * row_elems);
    std::memcpy(a, b, sizeof(T) * row_elems);
    std::memcpy(b, tmp.data(), sizeof(T) * row_elems);
  }
}

}  // namespace

int max_framebuffer_size() {
  GLint texture = 0, renderbuffer = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &texture);
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &renderbuffer);
  return static_cast<int>(std::min(texture, renderbuffer));
}

Framebuffer::Framebuffer(const FramebufferDesc& desc) : desc_(desc) {
  if (desc.width <= 0 || desc.height <= 0) {
    std::fprintf(stderr, "wallsync: bug: Framebuffer of size %dx%d\n", desc.width, desc.height);
    std::abort();
  }
  color_ = make_texture(GL_RGBA8, desc.width, desc.height);
  if (desc.with_ids) ids_ = make_texture(GL_R32UI, desc.width, desc.height);
  glGenRenderbuffers(1, &depth_stencil_);
  glBindRenderbuffer(GL_RENDERBUFFER, depth_stencil_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH24_STENCIL8, desc.width, desc.height);
  glBindRenderbuffer(GL_RENDERBUFFER, 0);
  glGenFramebuffers(1, &fbo_);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, color_, 0);
  if (ids_ != 0)
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_TEXTURE_2D, ids_, 0);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER,
                            depth_stencil_);
  const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  if (status != GL_FRAMEBUFFER_COMPLETE) {
    // Every attachment format here is required by GL 3.3; failure is a driver bug.
    std::fprintf(stderr, "wallsync: bug: framebuffer incomplete (0x%x)\n", status);
    std::abort();
  }
}

Framebuffer::~Framebuffer() { release(); }

Framebuffer::Framebuffer(Framebuffer&& other) noexcept
    : desc_(other.desc_),
      fbo_(std::exchange(other.fbo_, 0)),
      color_(std::exchange(other.color_, 0)),
      ids_(std::exchange(other.ids_, 0)),
      depth_stencil_(std::exchange(other.depth_stencil_, 0)) {}

Framebuffer& Framebuffer::operator=(Framebuffer&& other) noexcept {
  if (this != &other) {
    release();
    desc_ = other.desc_;
    fbo_ = std::exchange(other.fbo_, 0);
    color_ = std::exchange(other.color_, 0);
    ids_ = std::exchange(other.ids_, 0);
    depth_stencil_ = std::exchange(other.depth_stencil_, 0);
  }
  return *this;
}

void Framebuffer::release() {
  if (fbo_ != 0) glDeleteFramebuffers(1, &fbo_);
  if (color_ != 0) glDeleteTextures(1, &color_);
  if (ids_ != 0) glDeleteTextures(1, &ids_);
  if (depth_stencil_ != 0) glDeleteRenderbuffers(1, &depth_stencil_);
  fbo_ = color_ = ids_ = depth_stencil_ = 0;
}

void Framebuffer::bind() const {
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  const GLenum buffers[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
  glDrawBuffers(ids_ != 0 ? 2 : 1, buffers);
  glViewport(0, 0, desc_.width, desc_.height);
}

Image Framebuffer::read_color() const {
  Image out;
  out.width = desc_.width;
  out.height = desc_.height;
  out.rgba.resize(4 * std::size_t(desc_.width) * desc_.height);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, desc_.width, desc_.height, GL_RGBA, GL_UNSIGNED_BYTE, out.rgba.data());
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  flip_rows(out.rgba, 4 * desc_.width, desc_.height);
  make_opaque(out);
  return out;
}

std::vector<std::uint32_t> Framebuffer::read_ids() const {
  if (ids_ == 0) {
    std::fprintf(stderr, "wallsync: bug: read_ids() on a framebuffer without ids\n");
    std::abort();
  }
  std::vector<std::uint32_t> out(std::size_t(desc_.width) * desc_.height);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo_);
  glReadBuffer(GL_COLOR_ATTACHMENT1);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadPixels(0, 0, desc_.width, desc_.height, GL_RED_INTEGER, GL_UNSIGNED_INT, out.data());
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  flip_rows(out, desc_.width, desc_.height);
  return out;
}

SwapChain::SwapChain(const FramebufferDesc& desc, bool stereo) {
  const int eyes = stereo ? 2 : 1;
  eyes_.reserve(eyes);
  for (int e = 0; e < eyes; ++e)
    eyes_.push_back(std::array<Framebuffer, 2>{Framebuffer(desc), Framebuffer(desc)});
}

}  // namespace wallsync::render
