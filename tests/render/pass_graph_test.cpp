#include "render/pass_graph.h"

#include <gtest/gtest.h>

#include "render/builtin_scene.h"
#include "render/egl_context.h"
#include "render/shading_pass.h"

namespace wallsync::render {
namespace {

class GlPassGraph : public ::testing::Test {
 protected:
  void SetUp() override {
    Result<std::unique_ptr<EglContext>> c = EglContext::create();
    ASSERT_TRUE(c.ok()) << c.error().to_string();
    ctx_ = std::move(c).value();
    scene_ = std::move(make_builtin_scene("empty")).value();
    frame_ = make_frame_state(scene_, 0.0);
    target_ = std::make_unique<Framebuffer>(FramebufferDesc{4, 4, false});
  }
  std::vector<std::string> names(const PassGraph& g) {
    const ViewState view = make_view_state(frame_, ViewSetup{});
    const PassContext pc{frame_, view, *target_, gpu_};
    std::vector<std::string> out;
    for (const PassDecl* p : g.plan(pc)) out.push_back(p->name);
    return out;
  }
  std::unique_ptr<EglContext> ctx_;
  Scene scene_;
  FrameState frame_;
  SceneGpu gpu_;
  std::unique_ptr<Framebuffer> target_;
};

void nothing(const PassContext&) {}

TEST_F(GlPassGraph, DropsAPassWhoseOutputNothingReads) {
  PassGraph g;
  g.add({"clear", 0, kColor | kDepth | kStencil, {}, nothing});
  g.add({"stencil_only", kDepth, kStencil, {}, nothing});  // nothing after it reads stencil
  g.add({"shade", kDepth, kColor, {}, nothing});
  EXPECT_EQ(names(g), (std::vector<std::string>{"clear", "shade"}));
}

TEST_F(GlPassGraph, KeepsAPassWhoseOutputALaterPassReads) {
  PassGraph g;
  g.add({"clear", 0, kColor | kDepth | kStencil, {}, nothing});
  g.add({"volumes", kDepth, kStencil, {}, nothing});
  g.add({"lit", kDepth | kStencil, kColor, {}, nothing});
  EXPECT_EQ(names(g), (std::vector<std::string>{"clear", "volumes", "lit"}));
}

TEST_F(GlPassGraph, DropsAPassThatIsNotNeededAndWhatOnlyItNeeded) {
  PassGraph g;
  g.add({"clear", 0, kColor | kDepth | kStencil, {}, nothing});
  g.add({"volumes", kDepth, kStencil, {}, nothing});
  g.add({"lit", kDepth | kStencil, kColor, [](const PassContext&) { return false; }, nothing});
  g.add({"shade", kDepth, kColor, {}, nothing});
  EXPECT_EQ(names(g), (std::vector<std::string>{"clear", "shade"}));
}

TEST_F(GlPassGraph, TheDefaultGraphSkipsTheMirrorPassWithoutAMirrorInView) {
  EXPECT_EQ(names(make_default_pass_graph()), (std::vector<std::string>{"clear", "surface"}));
}

}  // namespace
}  // namespace wallsync::render
