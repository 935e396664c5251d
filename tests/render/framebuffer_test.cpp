#include "render/framebuffer.h"

#include <gtest/gtest.h>

#include "render/egl_context.h"

namespace wallsync::render {
namespace {

class GlFramebuffer : public ::testing::Test {
 protected:
  void SetUp() override {
    Result<std::unique_ptr<EglContext>> c = EglContext::create();
    ASSERT_TRUE(c.ok()) << c.error().to_string();
    ctx_ = std::move(c).value();
  }
  std::unique_ptr<EglContext> ctx_;
};

void clear_to(const Framebuffer& fb, float r, float g, float b) {
  fb.bind();
  glDisable(GL_SCISSOR_TEST);
  const GLfloat c[4] = {r, g, b, 1.0f};
  glClearBufferfv(GL_COLOR, 0, c);
}

TEST_F(GlFramebuffer, ReadBackPutsTheTopRowFirst) {
  Framebuffer fb({8, 4, false});
  clear_to(fb, 0, 0, 1);
  // GL's y axis points up: the scissor (0, 2, 8, 2) is the top half.
  glEnable(GL_SCISSOR_TEST);
  glScissor(0, 2, 8, 2);
  const GLfloat red[4] = {1, 0, 0, 1};
  glClearBufferfv(GL_COLOR, 0, red);
  glDisable(GL_SCISSOR_TEST);
  const Image img = fb.read_color();
  ASSERT_EQ(img.width, 8);
  ASSERT_EQ(img.height, 4);
  EXPECT_EQ(img.at(3, 0), (Rgba8{255, 0, 0, 255}));
  EXPECT_EQ(img.at(3, 3), (Rgba8{0, 0, 255, 255}));
}

TEST_F(GlFramebuffer, IdAttachmentReadsBackWhatWasCleared) {
  Framebuffer fb({4, 4, true});
  fb.bind();
  const GLuint id[4] = {77, 0, 0, 0};
  glClearBufferuiv(GL_COLOR, 1, id);
  const std::vector<std::uint32_t> ids = fb.read_ids();
  ASSERT_EQ(ids.size(), 16u);
  for (std::uint32_t v : ids) EXPECT_EQ(v, 77u);
}

TEST_F(GlFramebuffer, SwapChainExchangesFrontAndBackPerEye) {
  SwapChain chain({4, 4, false}, true);
  ASSERT_EQ(chain.eye_count(), 2);
  clear_to(chain.back(0), 1, 0, 0);
  clear_to(chain.back(1), 0, 1, 0);
  clear_to(const_cast<Framebuffer&>(chain.front(0)), 0, 0, 0);
  clear_to(const_cast<Framebuffer&>(chain.front(1)), 0, 0, 0);
  chain.swap();
  EXPECT_EQ(chain.front(0).read_color().at(0, 0), (Rgba8{255, 0, 0, 255}));
  EXPECT_EQ(chain.front(1).read_color().at(0, 0), (Rgba8{0, 255, 0, 255}));
  EXPECT_EQ(chain.back(0).read_color().at(0, 0), (Rgba8{0, 0, 0, 255}));
}

}  // namespace
}  // namespace wallsync::render
