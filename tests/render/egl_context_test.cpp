#include "render/egl_context.h"

#include <gtest/gtest.h>

#include <epoxy/gl.h>

namespace wallsync::render {
namespace {

TEST(GlEglContext, CreatesACoreContextAndSaysWhichOne) {
  Result<std::unique_ptr<EglContext>> ctx = EglContext::create();
  ASSERT_TRUE(ctx.ok()) << ctx.error().to_string();
  const GlVersion v = (*ctx)->version();
  EXPECT_TRUE((v.major == 4 && v.minor == 5) || (v.major == 3 && v.minor == 3));
  EXPECT_NE((*ctx)->description().find("core"), std::string::npos);
  GLint major = 0, profile = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_CONTEXT_PROFILE_MASK, &profile);
  EXPECT_GE(major, v.major);
  EXPECT_TRUE(profile & GL_CONTEXT_CORE_PROFILE_BIT);
}

TEST(GlEglContext, TwoContextsCoexist) {
  Result<std::unique_ptr<EglContext>> a = EglContext::create();
  Result<std::unique_ptr<EglContext>> b = EglContext::create();
  ASSERT_TRUE(a.ok() && b.ok());
  (*a)->make_current();
  EXPECT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
}

}  // namespace
}  // namespace wallsync::render
